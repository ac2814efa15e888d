"""Solid spheres of a scene (DEM bodies) and the coupling parameters, read alike by every DEM backend
and by the fluid side, so no geometry is written twice."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from sphdem.scene import SceneError

CALIBRATION_FILE = Path(__file__).resolve().parents[4] / "studies" / "calibration" / "coupling.json"
# Used when no calibration has been run yet for a drag law: the paper's values (section 3) for its own law;
# for the default law, the Stokes and Kozeny-Carman terms as they stand (no correction).
UNCALIBRATED = {
    "kozeny_carman": {"viscous_multiplier": 1.0, "kozeny_carman_multiplier": 1.0, "darcy_constant": 0.0},
    "paper": {"viscous_multiplier": 3.08, "kozeny_carman_multiplier": 0.0, "darcy_constant": 8.07e-7},
}
COUPLING_KEYS = ("viscous_multiplier", "kozeny_carman_multiplier", "darcy_constant")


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
    """The drag law and its constants, resolving 'calibrated' from the drag law's section of the
    calibration file (or UNCALIBRATED when there is none); the result says where each value came from."""
    law = scene["coupling"]["drag_law"]
    calibrated = UNCALIBRATED[law] | {"source": f"uncalibrated defaults ({law} law: no calibration file section)"}
    if calibration_file.exists():
        section = json.loads(calibration_file.read_text()).get(law)
        if section:
            calibrated = {**UNCALIBRATED[law], **{k: section[k] for k in COUPLING_KEYS if k in section},
                          "source": f"{calibration_file} [{law}]"}
    model = scene["coupling"].get("sphere_model") or ("point" if law == "paper" else "finite_volume")
    out = {"drag_law": law, "sphere_model": model}
    for key in COUPLING_KEYS:
        value = scene["coupling"][key]
        out[key] = calibrated[key] if value == "calibrated" else value
        out[key + "_source"] = calibrated["source"] if value == "calibrated" else "scene"
        if not math.isfinite(out[key]) or out[key] < 0:
            raise SceneError(f"coupling.{key} = {out[key]} from {out[key + '_source']}: must be a finite number >= 0")
    return out
