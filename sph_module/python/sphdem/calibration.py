"""Calibration of the coupling constants from the paper's two benchmarks, written where scenes pick
them up (studies/calibration/coupling.json, read for every `"calibrated"` coupling value).

- viscous_multiplier (k_visc): the settling sphere of section 3.1 must reach the Stokes velocity
  (eq 26). The settling speed is close to inversely proportional to k_visc, so a secant-like update
  k <- k V / V_target converges in two or three runs.
- darcy_constant (C of eq 19, m^2): the U-tube of section 3.2 must show the permeability of a target
  eq-29 constant. The paper's own C = 8.07e-7 cannot be a target: read in eq 29 it gives a decay
  time of ~64,000 s for this tube, and read in eq 19 (m^2) lambda - 1 ~ 3e-5, i.e. no effect. The
  default target is Kozeny-Carman, k = r^2 (1 - phi)^3 / (45 phi^2), i.e. C = 1/45, the measured
  permeability of random sphere packings. The fitted eq-29 C falls roughly as C_19^-1.3, so a
  log-secant on C_19 converges in three or four U-tube runs. C_19 depends on the liquid resolution
  (the drag scales about as nu/h^2): calibrate at the spacing the production scenes use.

  /usr/bin/python3 -m sphdem calibrate                      # both, reduced cases (a few minutes)
  /usr/bin/python3 -m sphdem calibrate --only viscous       # settling sphere only
  /usr/bin/python3 -m sphdem calibrate --full               # paper-size settling box (long)
"""
from __future__ import annotations

import json
import math
import tempfile
import time
from pathlib import Path

from sphdem import scene as scene_mod
from sphdem.analysis import settling
from sphdem.cli import overrides_from
from sphdem.coupled_run import run_coupled_scene
from sphdem.solids import CALIBRATION_FILE, PAPER_VALUES

STUDIES = Path(__file__).resolve().parents[3] / "studies"


def settling_speed(scene_file: Path, k_visc: float, workdir: Path, sets: list[str] = ()) -> dict:
    out = workdir / f"settling_k{k_visc:.4f}.h5"
    sets = [*sets, f"coupling.viscous_multiplier={k_visc}"]
    code = run_coupled_scene(scene_file, out, sets, timeout_s=3600)
    if code != 0:
        raise RuntimeError(f"settling run with k_visc = {k_visc} failed (exit {code})")
    scene = scene_mod.load(scene_file, overrides_from(sets))
    return settling.report(out, scene)


def calibrate_viscous_multiplier(full: bool = False, tolerance: float = 0.01, max_runs: int = 5,
                                 start: float = PAPER_VALUES["viscous_multiplier"]) -> dict:
    scene_file = STUDIES / "settling_sphere" / ("scene_full.json" if full else "scene.json")
    history, curves = [], {}
    k = start
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(max_runs):
            r = settling_speed(scene_file, k, Path(tmp))
            curves[f"k_visc = {k:.3f}: V = {r['terminal_velocity']:.4f} m/s"] = r
            history.append({"viscous_multiplier": k, "terminal_velocity": r["terminal_velocity"],
                            "relative_error": r["relative_error"], "spread": r["spread"]})
            print(f"[calibrate] k_visc = {k:.4f}: V = {r['terminal_velocity']:.4f} m/s, Stokes {r['stokes_velocity']:.4f} "
                  f"({100 * r['relative_error']:+.2f} %)", flush=True)
            if abs(r["relative_error"]) <= tolerance:
                break
            # V ~ k^s: s = -1 for a drag set by the coupling alone; from the second run on, s is
            # measured (the liquid's own viscosity makes |s| < 1).
            slope = -1.0
            if len(history) >= 2:
                a, b = history[-2], history[-1]
                slope = math.log(b["terminal_velocity"] / a["terminal_velocity"]) / math.log(b["viscous_multiplier"] / a["viscous_multiplier"])
            k = k * (r["stokes_velocity"] / r["terminal_velocity"]) ** (1.0 / slope)
    best = min(history, key=lambda h: abs(h["relative_error"]))
    plot_path = STUDIES.parent / "docs" / "validation" / "settling_sphere.png"
    settling.plot(curves, r["stokes_velocity"], plot_path)
    return {"viscous_multiplier": best["viscous_multiplier"], "plot": str(plot_path.relative_to(STUDIES.parent)), "case": str(scene_file.relative_to(STUDIES.parent)),
            "target": "Stokes velocity, eq 26 (unbounded liquid)", "stokes_velocity": r["stokes_velocity"],
            "wall_factor_haberman_sayre": r.get("wall_factor"), "runs": history}


KOZENY_CARMAN_C = 1.0 / 45.0


def calibrate_darcy_constant(target_c29: float = KOZENY_CARMAN_C, tolerance: float = 0.1, max_runs: int = 5,
                             start: float = 150.0, viscous_multiplier: float | None = None) -> dict:
    import math

    from sphdem import verification

    history = []
    c19 = start
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(max_runs):
            sets = [f"coupling.darcy_constant={c19}"]
            if viscous_multiplier is not None:
                sets.append(f"coupling.viscous_multiplier={viscous_multiplier}")
            r = verification.u_tube(Path(tmp), "scene_short.json", sets, plot=False, timeout_s=1800)
            c29 = r.get("C_eq29")
            history.append({"darcy_constant": c19, "C_eq29": c29, "regime": r.get("regime"), "r2": r.get("r2")})
            print(f"[calibrate] C_19 = {c19:.4g} m^2: {r.get('regime')}, fitted eq-29 C = {c29} (target {target_c29:.4g}), "
                  f"R^2 = {r.get('r2')}", flush=True)
            if not c29 or not math.isfinite(c29) or c29 <= 0:
                # Oscillating: too little damping for eq 27 to apply; more C_19 gives more damping.
                history.pop()
                print(f"[calibrate] C_19 = {c19:.4g} m^2: no exponential decay ({r.get('regime')}); trying 1.5x", flush=True)
                c19 *= 1.5
                continue
            if abs(c29 / target_c29 - 1) <= tolerance:
                break
            if len(history) >= 2 and history[-2]["C_eq29"] != c29:
                a, b = history[-2], history[-1]
                slope = math.log(b["C_eq29"] / a["C_eq29"]) / math.log(b["darcy_constant"] / a["darcy_constant"])
            else:
                slope = -1.3  # measured between C_19 = 150 and 500 m^2
            c19 = c19 * (target_c29 / c29) ** (1.0 / slope)
    best = min(history, key=lambda h: abs(math.log(h["C_eq29"] / target_c29)))
    return {"darcy_constant": best["darcy_constant"], "case": "studies/u_tube/scene_short.json",
            "target_C_eq29": target_c29, "runs": history}


def write(values: dict, path: Path = CALIBRATION_FILE) -> Path:
    current = json.loads(path.read_text()) if path.exists() else {}
    current.update(values)
    current["written"] = time.strftime("%Y-%m-%d %H:%M")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(current, indent=1))
    return path


def main(full: bool = False, only: str | None = None, darcy_target: float = KOZENY_CARMAN_C) -> int:
    """The paper's order: the settling sphere fixes k_visc with lambda ~ 1 (its scene keeps the paper's
    negligible C), then the U-tube fixes C with that k_visc. The constants do interact - with the
    calibrated C, lambda(Phi ~ 0.1) next to a lone sphere is several times 1 and slows it (measured:
    -24 %) - and a joint fit did not converge (the settling speed then hardly depends on k_visc), so
    the sequential fit is kept and the interaction reported."""
    if only in (None, "viscous"):
        previous = json.loads(CALIBRATION_FILE.read_text()) if CALIBRATION_FILE.exists() else {}
        visc = calibrate_viscous_multiplier(full, start=previous.get("viscous_multiplier")
                                            or PAPER_VALUES["viscous_multiplier"])
        path = write({"viscous_multiplier": visc["viscous_multiplier"], "viscous_multiplier_calibration": visc})
        print(f"[calibrate] viscous_multiplier = {visc['viscous_multiplier']:.4f} written to {path}", flush=True)
    if only in (None, "darcy"):
        current = json.loads(CALIBRATION_FILE.read_text()) if CALIBRATION_FILE.exists() else {}
        start = current.get("darcy_constant") if current.get("darcy_constant", 0) > 1 else 150.0
        darcy = calibrate_darcy_constant(darcy_target, start=start, viscous_multiplier=current.get("viscous_multiplier"))
        path = write({"darcy_constant": darcy["darcy_constant"], "darcy_constant_calibration": darcy})
        print(f"[calibrate] darcy_constant = {darcy['darcy_constant']:.4g} m^2 written to {path}", flush=True)
    return 0
