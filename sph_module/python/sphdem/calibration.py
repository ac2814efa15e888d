"""Calibration of the coupling constants from the paper's two benchmarks, written where scenes pick
them up (studies/calibration/coupling.json, read for every `"calibrated"` coupling value).

- viscous_multiplier (k_visc): the settling sphere of section 3.1 must reach the Stokes velocity
  (eq 26). The settling speed is close to inversely proportional to k_visc, so a secant-like update
  k <- k V / V_target converges in two or three runs.
- darcy_constant (C of eq 19): the U-tube of section 3.2 (see `calibrate_darcy`, when available).

  /usr/bin/python3 -m sphdem calibrate            # reduced settling box (about a minute)
  /usr/bin/python3 -m sphdem calibrate --full     # the paper's 20 m x 30 m cylinder (long)
"""
from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

from sphdem import scene as scene_mod
from sphdem.analysis import settling
from sphdem.coupled_run import run_coupled_scene
from sphdem.solids import CALIBRATION_FILE, PAPER_VALUES

STUDIES = Path(__file__).resolve().parents[3] / "studies"


def settling_speed(scene_file: Path, k_visc: float, workdir: Path, sets: list[str] = ()) -> dict:
    out = workdir / f"settling_k{k_visc:.4f}.h5"
    sets = [*sets, f"coupling.viscous_multiplier={k_visc}"]
    code = run_coupled_scene(scene_file, out, sets, timeout_s=3600)
    if code != 0:
        raise RuntimeError(f"settling run with k_visc = {k_visc} failed (exit {code})")
    scene = scene_mod.load(scene_file, {s.split("=")[0]: json.loads(s.split("=", 1)[1]) for s in sets})
    return settling.report(out, scene)


def calibrate_viscous_multiplier(full: bool = False, tolerance: float = 0.01, max_runs: int = 5,
                                 start: float = PAPER_VALUES["viscous_multiplier"]) -> dict:
    scene_file = STUDIES / "settling_sphere" / ("scene_full.json" if full else "scene.json")
    history = []
    k = start
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(max_runs):
            r = settling_speed(scene_file, k, Path(tmp))
            history.append({"viscous_multiplier": k, "terminal_velocity": r["terminal_velocity"],
                            "relative_error": r["relative_error"], "spread": r["spread"]})
            print(f"[calibrate] k_visc = {k:.4f}: V = {r['terminal_velocity']:.4f} m/s, Stokes {r['stokes_velocity']:.4f} "
                  f"({100 * r['relative_error']:+.2f} %)", flush=True)
            if abs(r["relative_error"]) <= tolerance:
                break
            k = k * r["terminal_velocity"] / r["stokes_velocity"]
    best = min(history, key=lambda h: abs(h["relative_error"]))
    return {"viscous_multiplier": best["viscous_multiplier"], "case": str(scene_file.relative_to(STUDIES.parent)),
            "target": "Stokes velocity, eq 26 (unbounded liquid)", "stokes_velocity": r["stokes_velocity"],
            "wall_factor_haberman_sayre": r.get("wall_factor"), "runs": history}


def write(values: dict, path: Path = CALIBRATION_FILE) -> Path:
    current = json.loads(path.read_text()) if path.exists() else {}
    current.update(values)
    current["written"] = time.strftime("%Y-%m-%d %H:%M")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(current, indent=1))
    return path


def main(full: bool = False) -> int:
    # Start from the last calibration when there is one: a re-run after a small change then needs
    # one or two runs instead of four.
    previous = json.loads(CALIBRATION_FILE.read_text()).get("viscous_multiplier") if CALIBRATION_FILE.exists() else None
    visc = calibrate_viscous_multiplier(full, start=previous or PAPER_VALUES["viscous_multiplier"])
    path = write({"viscous_multiplier": visc["viscous_multiplier"], "viscous_multiplier_calibration": visc})
    print(f"[calibrate] viscous_multiplier = {visc['viscous_multiplier']:.4f} written to {path}")
    return 0
