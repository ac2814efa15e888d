"""Calibration of the coupling constants, written where scenes pick them up (studies/calibration/coupling.json,
one section per drag law, read for every `"calibrated"` coupling value).

Default drag law ("kozeny_carman", docs/coupling.md): one joint fit of its two dimensionless constants.
- k_visc, the lone sphere's Stokes term: a sphere settling through a periodic box of liquid
  (sphdem/analysis/periodic_settling.py: the paper's Table 1 sphere, no walls, so the liquid is at rest)
  must settle at Stokes' velocity with Hasimoto's periodic-array correction, within 1 %.
- c_KC, the Kozeny-Carman term: fixed body-centred cubic beds at Phi = 0.35, 0.5 and 0.65, each at
  dx = R, 1.5 R and 2 R (sphdem/analysis/permeability.py), must have Kozeny-Carman's permeability in
  the geometric mean, within 3 %. One bed would do for the constant, but the beds scatter by +-15 % with
  how the liquid lattice falls in the pores (Phi = 0.5: 0.83, 1.00, 0.84 at dx = R, 1.5 R, 2 R), so one
  bed would set the others' error by where it happens to fall in that scatter.
Each constant mostly sets its own target (the settling sphere's Phi_s is ~0.1, where F_hat is half each
term; the bed's is 0.5, where the Stokes term is 5 % of F_hat), so alternating secant updates converge
in two or three rounds of one settling run (~4 s) and nine beds (~90 s, two processes at a time).

Paper law ("paper", `--law paper`): the paper's sequential procedure, k_visc on the settling sphere in
its cylinder through YADE (eq 26 with the Haberman-Sayre wall factor), then C of eq 19 (m^2) on the
U-tube (eq 27-29) against Kozeny-Carman's eq-29 C = 1/45. C_19 depends on the liquid resolution there
(the drag scales about as nu / h^2): it is only valid at the spacing it was fitted at.

  /usr/bin/python3 -m sphdem calibrate                      # the default law, jointly (~5 min)
  /usr/bin/python3 -m sphdem calibrate --law paper          # the paper's law, through YADE (minutes)
"""
from __future__ import annotations

import json
import math
import tempfile
import time
from pathlib import Path

from sphdem import scene as scene_mod
from sphdem.analysis import settling
from sphdem.yade.coupled_run import run_coupled_scene
from sphdem.scene.solids import CALIBRATION_FILE, UNCALIBRATED

PAPER_VALUES = UNCALIBRATED["paper"]

STUDIES = Path(__file__).resolve().parents[3] / "studies"


def settling_speed(scene_file: Path, k_visc: float, workdir: Path, overrides: dict | None = None) -> dict:
    out = workdir / f"settling_k{k_visc:.4f}.h5"
    overrides = {**(overrides or {}), "coupling.viscous_multiplier": k_visc}
    code = run_coupled_scene(scene_file, out, overrides, timeout_s=3600)
    if code != 0:
        raise RuntimeError(f"settling run with k_visc = {k_visc} failed (exit {code})")
    scene = scene_mod.load(scene_file, overrides)
    return settling.report(out, scene)


def calibrate_viscous_multiplier(full: bool = False, tolerance: float = 0.01, max_runs: int = 5,
                                 start: float = PAPER_VALUES["viscous_multiplier"], overrides: dict | None = None) -> dict:
    scene_file = STUDIES / "settling_sphere" / ("scene_full.json" if full else "scene.json")
    history, curves = [], {}
    k = start
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(max_runs):
            r = settling_speed(scene_file, k, Path(tmp), overrides)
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
                             start: float = 150.0, viscous_multiplier: float | None = None, overrides: dict | None = None) -> dict:
    import math

    from sphdem import verification

    history = []
    c19 = start
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(max_runs):
            run = {**(overrides or {}), "coupling.darcy_constant": c19}
            if viscous_multiplier is not None:
                run["coupling.viscous_multiplier"] = viscous_multiplier
            r = verification.u_tube(Path(tmp), "scene_short.json", run, plot=False, timeout_s=1800)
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


# Targets of the joint fit and the bed it is fitted on.
SETTLING_TOLERANCE = 0.01
BED_TOLERANCE = 0.03
BEDS = [{"phi": phi, "radius": 0.5, "spacing_over_radius": dx, "lattice": "bcc"}
        for phi in (0.35, 0.5, 0.65) for dx in (1.0, 1.5, 2.0)]


def settling_error(k_visc: float, c_kc: float) -> dict:
    from sphdem.analysis import periodic_settling
    r = periodic_settling.measure(coupling={"viscous_multiplier": k_visc, "kozeny_carman_multiplier": c_kc})
    return {key: r[key] for key in ("terminal_velocity", "reference_velocity", "relative_error", "spread", "wall_s")}


def bed_ratio(k_visc: float, c_kc: float) -> dict:
    """k / k_KC of the BEDS, and their geometric mean as 'k_over_kc'."""
    from sphdem.analysis import permeability
    points = [dict(bed, viscous_multiplier=k_visc, kozeny_carman_multiplier=c_kc,
                   overrides={"coupling.drag_law": "kozeny_carman"}) for bed in BEDS]
    beds = [{key: r[key] for key in ("phi", "dx_over_r", "k_over_kc", "phi_i_mean", "steady", "wall_s")}
            for r in permeability.measure_many(points)]
    mean = math.exp(sum(math.log(b["k_over_kc"]) for b in beds) / len(beds))
    return {"k_over_kc": mean, "spread": [min(b["k_over_kc"] for b in beds), max(b["k_over_kc"] for b in beds)],
            "beds": beds}


def calibrate_joint(max_rounds: int = 6, k_visc: float = 1.0, c_kc: float = 1.0) -> dict:
    """Alternating updates: the settling speed goes as 1 / (drag) and about half of the lone sphere's drag is
    the Stokes term, so k_visc <- k_visc (1 + 2 e) with e the relative speed error, then a secant on k_visc
    from the second round on; the bed's permeability goes as 1 / (c_KC x KC share + Stokes share), so
    c_KC <- c_KC (k / k_KC) every round."""
    history = []
    for _ in range(max_rounds):
        settle = settling_error(k_visc, c_kc)
        bed = bed_ratio(k_visc, c_kc)
        history.append({"viscous_multiplier": k_visc, "kozeny_carman_multiplier": c_kc, "settling": settle, "bed": bed})
        print(f"[calibrate] k_visc = {k_visc:.4f}, c_KC = {c_kc:.4f}: settling {100 * settle['relative_error']:+.2f} %, "
              f"beds k/k_KC = {bed['k_over_kc']:.4f} (geometric mean; {bed['spread'][0]:.3f}-{bed['spread'][1]:.3f})",
              flush=True)
        if abs(settle["relative_error"]) <= SETTLING_TOLERANCE and abs(bed["k_over_kc"] - 1) <= BED_TOLERANCE:
            break
        if len(history) >= 2:
            a, b = history[-2], history[-1]
            dk = b["viscous_multiplier"] - a["viscous_multiplier"]
            de = b["settling"]["relative_error"] - a["settling"]["relative_error"]
            k_visc = k_visc - settle["relative_error"] * dk / de if dk and de else k_visc * (1 + settle["relative_error"])
        else:
            # V ~ 1 / drag and about 1/2 of the lone sphere's drag is the Stokes term (measured: k_visc 1 -> 1.15
            # moves V by -6 %): a relative change e of V needs 2 e of k_visc.
            k_visc = k_visc * (1 + 2 * settle["relative_error"])
        c_kc = c_kc * bed["k_over_kc"]
    best = history[-1]
    return {"viscous_multiplier": best["viscous_multiplier"], "kozeny_carman_multiplier": best["kozeny_carman_multiplier"],
            "settling_case": "sphdem/analysis/periodic_settling.py (Table 1 sphere, periodic box, Hasimoto)",
            "settling_target": f"Stokes x Hasimoto within {SETTLING_TOLERANCE:.0%}",
            "bed_case": f"sphdem/analysis/permeability.py, BCC beds {[(b['phi'], b['spacing_over_radius']) for b in BEDS]}",
            "bed_target": f"Kozeny-Carman in the geometric mean within {BED_TOLERANCE:.0%}",
            "runs": history}


def write(values: dict, law: str = "kozeny_carman", path: Path = CALIBRATION_FILE) -> Path:
    """Updates the drag law's section of the calibration file."""
    current = json.loads(path.read_text()) if path.exists() else {}
    section = current.get(law, {})
    section.update(values)
    section["written"] = time.strftime("%Y-%m-%d %H:%M")
    current[law] = section
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(current, indent=1))
    return path


def main(full: bool = False, only: str | None = None, darcy_target: float = KOZENY_CARMAN_C,
         law: str = "kozeny_carman") -> int:
    """The default law: the joint fit. The paper's law, in the paper's order: the settling sphere fixes k_visc
    with lambda ~ 1 (its scene keeps the paper's negligible C), then the U-tube fixes C with that k_visc.
    The constants do interact - with the calibrated C, lambda(Phi ~ 0.1) next to a lone sphere is several
    times 1 and slows it (measured: -24 %) - and a joint fit did not converge (the settling speed then
    hardly depends on k_visc), so the sequential fit is kept and the interaction reported."""
    if law == "kozeny_carman":
        joint = calibrate_joint()
        path = write({"viscous_multiplier": joint["viscous_multiplier"],
                      "kozeny_carman_multiplier": joint["kozeny_carman_multiplier"], "calibration": joint})
        print(f"[calibrate] k_visc = {joint['viscous_multiplier']:.4f}, c_KC = {joint['kozeny_carman_multiplier']:.4f} "
              f"written to {path}", flush=True)
        return 0
    paper_law = {"coupling.drag_law": "paper"}
    if only in (None, "viscous"):
        previous = json.loads(CALIBRATION_FILE.read_text()).get("paper", {}) if CALIBRATION_FILE.exists() else {}
        visc = calibrate_viscous_multiplier(full, start=previous.get("viscous_multiplier")
                                            or PAPER_VALUES["viscous_multiplier"], overrides=paper_law)
        path = write({"viscous_multiplier": visc["viscous_multiplier"], "viscous_multiplier_calibration": visc}, "paper")
        print(f"[calibrate] viscous_multiplier = {visc['viscous_multiplier']:.4f} written to {path}", flush=True)
    if only in (None, "darcy"):
        current = json.loads(CALIBRATION_FILE.read_text()).get("paper", {}) if CALIBRATION_FILE.exists() else {}
        start = current.get("darcy_constant") if current.get("darcy_constant", 0) > 1 else 150.0
        darcy = calibrate_darcy_constant(darcy_target, start=start, viscous_multiplier=current.get("viscous_multiplier"),
                                         overrides=paper_law)
        path = write({"darcy_constant": darcy["darcy_constant"], "darcy_constant_calibration": darcy}, "paper")
        print(f"[calibrate] darcy_constant = {darcy['darcy_constant']:.4g} m^2 written to {path}", flush=True)
    return 0
