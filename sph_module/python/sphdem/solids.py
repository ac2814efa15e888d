"""Solid spheres of a scene (DEM bodies) and the coupling parameters, read alike by every DEM backend
and by the fluid side, so no geometry is written twice."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from sphdem.scene import SceneError

CALIBRATION_FILE = Path(__file__).resolve().parents[3] / "studies" / "calibration" / "coupling.json"
# The paper's values (section 3): used when no calibration has been run yet.
PAPER_VALUES = {"viscous_multiplier": 3.08, "darcy_constant": 8.07e-7}


def sphere_list(scene: dict) -> tuple[np.ndarray, np.ndarray]:
    """(centres (n, 3) [m], radii (n,) [m]) of every solid sphere of the scene, in a fixed order."""
    centres, radii = [], []
    if scene["solids"]["packing_file"]:
        with np.load(scene["solids"]["packing_file"]) as bed:
            centres.extend(bed["centres"].tolist())
            radii.extend(bed["radii"].tolist())
    for sphere in scene["solids"]["spheres"]:
        centres.append(sphere["center"])
        radii.append(sphere["radius"])
    for lat in scene["solids"]["lattices"]:
        axes = [np.arange(lo + 0.5 * lat["spacing"], hi - 0.5 * lat["spacing"] * (1 - 1e-9), lat["spacing"])
                for lo, hi in zip(lat["lo"], lat["hi"])]
        grid = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
        centres.extend(grid.tolist())
        radii.extend([lat["radius"]] * len(grid))
    return np.array(centres, float).reshape(-1, 3), np.array(radii, float)


def coupling_values(scene: dict, calibration_file: Path = CALIBRATION_FILE) -> dict:
    """viscous_multiplier and darcy_constant, resolving 'calibrated' from the calibration file (or the
    paper's values when it does not exist yet); the result says where each value came from."""
    calibrated = PAPER_VALUES | {"source": "paper (no calibration file)"}
    if calibration_file.exists():
        data = json.loads(calibration_file.read_text())
        calibrated = {**PAPER_VALUES, **{k: data[k] for k in PAPER_VALUES if k in data},
                      "source": str(calibration_file)}
    out = {}
    for key in PAPER_VALUES:
        value = scene["coupling"][key]
        out[key] = calibrated[key] if value == "calibrated" else value
        out[key + "_source"] = calibrated["source"] if value == "calibrated" else "scene"
        if not math.isfinite(out[key]) or out[key] < 0:
            raise SceneError(f"coupling.{key} = {out[key]} from {out[key + '_source']}: must be a finite number >= 0")
    return out
