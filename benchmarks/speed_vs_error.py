#!/usr/bin/env python3
"""Benchmark: error against wall time over a resolution x time-step grid, per verification case.

For each benchmark (hydrostatic tank, Poiseuille start-up, dam break, Stokes settling sphere, U-tube)
it runs a small grid of (resolution x time-step factor), records for every point the case's error
metric (the one docs/validation.md reports), the wall time, the steps and the cost per liquid
particle-step, and finds the Pareto front: the points that no other point beats on both error and
wall time. It then says whether the case's default settings (studies/<case>/scene*.json, and the
resolution docs/validation.md quotes) lie on that front.

  /usr/bin/python3 benchmarks/speed_vs_error.py --case all            # full grids (~15-25 min on 2 cores)
  /usr/bin/python3 benchmarks/speed_vs_error.py --case dam_break --quick  # 2 x 2 at the cheapest settings
  /usr/bin/python3 benchmarks/speed_vs_error.py --markdown            # tables from the saved JSON, no runs
Output: benchmarks/results/speed_vs_error_<case>.json and docs/validation/pareto_<case>.png.

The time-step factor is the Courant number C of eq 24 (`time.courant`) where the acoustic or force
bound sets the step (hydrostatic, dam break, U-tube: the liquid's sub-steps inside a DEM step).
Poiseuille is limited by the viscous bound 0.125 h^2/nu, which C does not scale: there the factor is
`time.max_dt` as a fraction of that bound. The settling sphere steps at the DEM step (dem.dt = 0.002 s
is below the liquid's C = 0.25 step), so there the factor is dem.dt.

Every point runs in its own process (spawned, one OpenMP thread unless --threads says otherwise, so
that a busy second core does not stall an OpenMP barrier); a point that fails, turns unstable or
exceeds its time limit is recorded with its status and left off the front.
"""
from __future__ import annotations

import argparse
import contextlib
import copy
import json
import math
import multiprocessing
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
# Where the sphdem package, the study scenes and the YADE scripts come from: this checkout, or the
# frozen copy --snapshot makes (so that edits and rebuilds in the checkout during a long sweep do not
# change the code under test half-way).
ROOT = Path(os.environ.get("SPHDEM_SVE_ROOT") or REPO)
sys.path.insert(0, str(ROOT / "sph_module" / "python"))

RESULTS = HERE / "results"
PLOTS = REPO / "docs" / "validation"
CODE_INFO: dict = {"snapshot_of_working_tree": False}
CASE_NAMES = ("hydrostatic", "poiseuille", "dam_break", "settling", "u_tube")
# Timing noise on this shared machine (docs/validation.md: other jobs add +-30 %): a dominated point
# whose front neighbour is less than this factor faster is "within timing noise of the front".
TIMING_NOISE = 1.3
# Errors within 1 % of each other (relative) count as equal on the front: the time-step factor often
# moves an error in its 4th digit, which is no reason to call the dearer run better.
ERROR_RTOL = 0.01


# --------------------------------------------------------------------------------------------------
# Pareto front (pure; tests/test_speed_vs_error.py checks it on hand-made points)

def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def dominates(cj, ej, ci, ei, rtol: float = 0.0) -> bool:
    """Whether point j = (cost cj, error ej) dominates point i: no dearer, no less accurate, and
    strictly better in one of the two. With rtol > 0, errors within a factor (1 + rtol) of each other
    count as equal (a 0.1 % difference in an error of 0.5 % is not a reason to pay more)."""
    no_worse = cj <= ci and ej <= ei * (1 + rtol)
    better = cj < ci or ej * (1 + rtol) < ei
    return no_worse and better


def pareto_front(costs, errors, rtol: float = 0.0) -> list[int]:
    """Indices of the non-dominated points (see dominates), sorted by cost, then error. Points with a
    missing or non-finite cost or error (failed runs) are never on the front and dominate nothing.
    Exact ties (equal cost and equal error) dominate neither one another: both stay on the front."""
    valid = [i for i, (c, e) in enumerate(zip(costs, errors)) if _finite(c) and _finite(e)]
    front = [i for i in valid
             if not any(dominates(costs[j], errors[j], costs[i], errors[i], rtol) for j in valid if j != i)]
    return sorted(front, key=lambda i: (costs[i], errors[i]))


def front_slack(costs, errors, i: int, rtol: float = 0.0) -> float | None:
    """How many times dearer point i is than the cheapest point with an error <= error_i (1 + rtol)
    (1.0 on the front; None for a failed point)."""
    if not (_finite(costs[i]) and _finite(errors[i])):
        return None
    best = min(c for c, e in zip(costs, errors) if _finite(c) and _finite(e) and e <= errors[i] * (1 + rtol))
    return costs[i] / best


# --------------------------------------------------------------------------------------------------
# Cases: grids, defaults and the per-point runner

# Each case: the resolution key and its values (full grid, finest last), the time-step key and its
# values, the default point, and the subset --quick runs (the two cheapest of each).
CASES = {
    "hydrostatic": {
        "resolution": ("spacing", [0.1 / 7, 0.01, 0.1 / 12]), "step": ("courant", [0.1, 0.25, 0.3]),
        "quick": ([0.1 / 7, 0.01], [0.25, 0.3]), "default": {"spacing": 0.01, "courant": 0.25},
        "t_end": 1.0, "ci": "dx = 10 mm (t = 0.5 s)",
        "metric": ("probe_error_max", "largest kernel-probe pressure error on the tank axis / (rho0 g H), t = 1 s"),
    },
    "poiseuille": {
        "resolution": ("layers", [10, 20, 40]), "step": ("dt_factor", [0.4, 0.7, 1.0]),
        "quick": ([10, 20], [0.7, 1.0]), "default": {"layers": 20, "dt_factor": 1.0},
        "t_end": 0.5, "ci": "L/dx = 10 and 20",
        "metric": ("l2_error", "relative L2 error of u_x against the series solution at t = 0.5 s"),
    },
    "dam_break": {
        "resolution": ("spacing", [0.02, 0.0125, 0.01]), "step": ("courant", [0.1, 0.25, 0.3]),
        "quick": ([0.02, 0.0125], [0.25, 0.3]), "default": {"spacing": 0.01, "courant": 0.25},
        "t_end": 0.3, "ci": "dx = 20 mm",
        "metric": ("front_max_abs_relative_error", "max |Z - Z_exp| / Z_exp of the surge front against Martin & "
                                                   "Moyce (1952, 2.25 in) for T <= 2.3 (t <= 0.3 s)"),
    },
    "settling": {
        "resolution": ("spacing", [1.0, 0.8059959770082347]), "step": ("dem_dt", [0.001, 0.002]),
        "quick": ([1.0, 0.8059959770082347], [0.001, 0.002]), "default": {"spacing": 0.8059959770082347, "dem_dt": 0.002},
        "t_end": 5.0, "ci": "the default (reduced box R_c = 5 m)",
        "metric": ("abs_relative_error", "|V / V_Stokes - 1|, V the mean settling speed over t = 2.5-5 s, "
                                         "V_Stokes = 0.218 m/s (eq 26), calibrated k_visc"),
    },
    "u_tube": {
        "resolution": ("spacing", [2.5, 2.0]), "step": ("courant", [0.15, 0.2, 0.3]),
        "quick": ([2.5, 2.0], [0.2, 0.3]), "default": {"spacing": 2.0, "courant": 0.2},
        "t_end": 15.0, "ci": "the default (scene_short.json, dx = 2 m)",
        "metric": ("one_minus_r2", "1 - R^2 of the eq 27 exponential fit of Delta H (docs/validation.md: R^2 > 0.98)"),
    },
}
COUPLED_TIMEOUT_S = 600


def label(case: str, s: dict) -> str:
    if case == "hydrostatic" or case == "dam_break":
        return f"dx {s['spacing'] * 1e3:.3g} mm, C {s['courant']:g}"
    if case == "poiseuille":
        return f"L/dx {s['layers']}, dt {s['dt_factor']:g} dt_visc"
    if case == "settling":
        return f"dx {s['spacing']:.3g} m, dem.dt {s['dem_dt'] * 1e3:g} ms"
    return f"dx {s['spacing']:g} m, C {s['courant']:g}"


@contextlib.contextmanager
def extra_overrides(extra: dict):
    """Runs sphdem.verification's case functions with extra scene overrides (e.g. time.courant): the
    functions load their scene through verification.load, which this wraps, so the run and its error
    metric are exactly those of studies/validate.py and the tests, only with the extra keys."""
    from sphdem import verification
    original = verification.load
    verification.load = lambda name, overrides: original(name, {**overrides, **extra})
    try:
        yield verification
    finally:
        verification.load = original


def _h5_cost(path) -> dict:
    import h5py
    with h5py.File(path) as f:
        steps = int(f.attrs.get("steps", 0))
        wall = float(f.attrs.get("wall_time_s", math.nan))
        n_liquid = int(f["parameters"].attrs["n_liquid"])
        n_boundary = int(f["parameters"].attrs["n_boundary"])
    return {"steps": steps, "solver_wall_time_s": wall, "n_liquid": n_liquid, "n_boundary": n_boundary,
            "us_per_liquid_particle_step": 1e6 * wall / (max(steps, 1) * n_liquid)}


def _cpu_seconds() -> float:
    """User + system CPU time of this process and of its waited-for children (mpirun, and through it
    YADE and the fluid program)."""
    import resource
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def run_point(case: str, s: dict, workdir: str, t_end: float) -> dict:
    """One grid point (runs in a spawned child). Returns the error metric, costs and status."""
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    log = open(workdir / "run.log", "w")
    os.dup2(log.fileno(), 1)  # the runs' own output (and YADE's, MPI's) goes to the point's log
    os.dup2(log.fileno(), 2)
    start = time.perf_counter()
    cpu0 = _cpu_seconds()
    out = {}
    if case == "hydrostatic":
        with extra_overrides({"time.courant": s["courant"]}) as v:
            r = v.hydrostatic(s["spacing"], t_end, workdir)
        out = {"error": r["probe_error_max"], "particle_error_max": r["particle_error_max"],
               "max_speed": r["max_speed"]}
    elif case == "poiseuille":
        dx = 1e-3 / s["layers"]
        extra = {}
        if s["dt_factor"] < 1.0:  # cap the automatic step below the viscous bound 0.125 h^2 / nu
            extra["time.max_dt"] = s["dt_factor"] * 0.125 * (1.3 * dx) ** 2 / 1e-6
        with extra_overrides(extra) as v:
            r = v.poiseuille(s["layers"], t_end, workdir)
        out = {"error": r["l2_error"]}
    elif case == "dam_break":
        with extra_overrides({"time.courant": s["courant"]}) as v:
            r = v.dam_break_front(s["spacing"], t_end, workdir, plot=False)
        out = {"error": r["front_max_abs_relative_error"], "front_relative_error": r["front_relative_error"]}
    elif case == "settling":
        from sphdem import verification
        from sphdem.analysis import settling
        from sphdem.yade.coupled_run import run_coupled_scene
        overrides = {"liquid.particle_spacing": s["spacing"], "dem.dt": s["dem_dt"]}
        h5 = workdir / "settling.h5"
        code = run_coupled_scene(verification.STUDIES / "settling_sphere" / "scene.json", h5, overrides,
                                 timeout_s=COUPLED_TIMEOUT_S)
        r = {"status": "completed" if code == 0 else ("timeout" if code == 124 else f"exit code {code}")}
        out = {"error": None}
        if h5.exists() and code == 0:
            rep = settling.report(h5, verification.load("settling_sphere", overrides))
            out = {"error": abs(rep["relative_error"]), "relative_error": rep["relative_error"],
                   "terminal_velocity": rep["terminal_velocity"], "spread": rep["spread"],
                   "stokes_velocity": rep["stokes_velocity"]}
    elif case == "u_tube":
        from sphdem import verification
        overrides = {"liquid.particle_spacing": s["spacing"], "time.courant": s["courant"]}
        r = verification.u_tube(workdir, "scene_short.json", overrides, plot=False, timeout_s=COUPLED_TIMEOUT_S)
        if r["status"] == 124 or str(r["status"]) == "exit code 124":
            r["status"] = "timeout"
        r2 = r.get("r2", math.nan)
        monotonic = r.get("regime") == "monotonic"
        out = {"error": (1.0 - r2) if (monotonic and _finite(r2)) else None, "r2": r2, "regime": r.get("regime"),
               "rate": r.get("rate"), "permeability": r.get("permeability"), "C_eq29": r.get("C_eq29"),
               "t_half": r.get("t_half")}
        if r["status"] == "completed" and not monotonic:
            r["status"] = f"completed, {r.get('regime')} (eq 27 fit does not apply)"
        h5 = Path(r["output"])
    else:
        raise ValueError(case)
    wall = time.perf_counter() - start
    out.update(status=r["status"], wall_time_s=wall, cpu_time_s=_cpu_seconds() - cpu0)
    if case in ("hydrostatic", "poiseuille", "dam_break"):
        out.update(steps=r["steps"], solver_wall_time_s=r["wall_time_s"], n_liquid=r["n_liquid"],
                   us_per_liquid_particle_step=r["us_per_liquid_particle_step"])
    elif h5.exists():
        out.update(_h5_cost(h5))
    if _finite(out.get("steps")) and out.get("steps"):
        out["dt_mean_s"] = t_end / out["steps"] if out["status"] == "completed" else None
    for f in workdir.glob("*.h5"):  # keep the machine's disk free; the JSON holds what matters
        f.unlink()
    return out


def run_isolated(case: str, s: dict, workdir: Path, t_end: float, timeout_s: float) -> dict:
    """run_point in a fresh spawned process with a time limit; failures become a status, not a crash."""
    ctx = multiprocessing.get_context("spawn")
    start = time.perf_counter()
    pool = ctx.Pool(1)
    try:
        out = pool.apply_async(run_point, (case, s, str(workdir), t_end)).get(timeout_s)
    except multiprocessing.TimeoutError:
        out = {"status": f"timeout after {timeout_s:.0f} s", "error": None, "wall_time_s": time.perf_counter() - start}
    except Exception as err:  # noqa: BLE001 - a failed point is a result
        out = {"status": f"failed: {type(err).__name__}: {err}"[:400], "error": None,
               "wall_time_s": time.perf_counter() - start}
    finally:
        pool.terminate()
        pool.join()
    log = Path(workdir) / "run.log"
    if (out["status"] != "completed" or out.get("error") is None) and log.exists():
        out["log_tail"] = log.read_text(errors="replace")[-1500:]
    return out


# --------------------------------------------------------------------------------------------------
# Machine, analysis, plot, tables

def make_snapshot(dest: Path) -> dict:
    """Copies what the runs use (sphdem with its compiled modules, yade_scripts, the five cases' scenes
    and the calibration) from the checkout to dest, and points this process and its children at it."""
    import hashlib
    import shutil
    skip = shutil.ignore_patterns("__pycache__", "results", "*.h5")
    shutil.copytree(REPO / "sph_module" / "python", dest / "sph_module" / "python", ignore=skip)
    shutil.copytree(REPO / "yade_scripts", dest / "yade_scripts", ignore=skip)
    for name in ("hydrostatic", "poiseuille", "dam_break", "settling_sphere", "u_tube", "calibration"):
        shutil.copytree(REPO / "studies" / name, dest / "studies" / name, ignore=skip)
    diff = subprocess.run(["git", "diff", "HEAD"], cwd=REPO, capture_output=True).stdout
    changed = subprocess.run(["git", "diff", "HEAD", "--name-only"], cwd=REPO, capture_output=True, text=True).stdout.split()
    point_at(dest)
    compiled = {str(f.relative_to(dest)): hashlib.sha1(f.read_bytes()).hexdigest()[:12]
                for f in sorted((dest / "sph_module" / "python").rglob("*.so"))}
    return {"snapshot_of_working_tree": True, "compiled_modules_sha1": compiled, "snapshot_time": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
            "uncommitted_diff_sha1": hashlib.sha1(diff).hexdigest(), "uncommitted_files": changed}


def point_at(root: Path) -> None:
    os.environ["SPHDEM_SVE_ROOT"] = str(root)
    python_dir = str(root / "sph_module" / "python")
    # PYTHONPATH wins over the checkout's sphdem.pth in the fluid program and in YADE's scripts too.
    os.environ["PYTHONPATH"] = python_dir + (os.pathsep + os.environ["PYTHONPATH"] if os.environ.get("PYTHONPATH") else "")
    sys.path.insert(0, python_dir)
    # The dam-break reference data (studies/dam_break/reference) travel with the copy.


def machine_info() -> dict:
    model = ""
    with contextlib.suppress(OSError):
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    mem = ""
    with contextlib.suppress(OSError):
        mem = open("/proc/meminfo").readline().split(":", 1)[1].strip()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True).stdout.strip()
    return {"platform": platform.platform(), "node": platform.node(), "cpu_model": model, "cpu_count": os.cpu_count(),
            "memory": mem, "python": platform.python_version(), "omp_threads": os.environ.get("OMP_NUM_THREADS"),
            "nice": os.nice(0), "load_average_at_start": list(os.getloadavg()), "git_commit": commit,
            "code": CODE_INFO,
            "date": time.strftime("%Y-%m-%d %H:%M %Z")}


def analyse(points: list[dict], cost_key: str = "wall_time_s", rtol: float = ERROR_RTOL) -> dict:
    """Front, per-point on_front / front_slack / dominated_by (for cost_key), and where the default sits."""
    costs = [p.get(cost_key) if p.get("error") is not None else None for p in points]
    errors = [p.get("error") for p in points]
    front = pareto_front(costs, errors, rtol)
    strict = pareto_front(costs, errors, 0.0)
    for i, p in enumerate(points):
        p["on_front"] = i in front
        p["on_strict_front"] = i in strict
        p["front_slack"] = front_slack(costs, errors, i, rtol)
        p.pop("dominated_by", None)
        if not p["on_front"] and p["front_slack"] is not None:
            p["dominated_by"] = [points[j]["label"] for j in front
                                 if dominates(costs[j], errors[j], costs[i], errors[i], rtol)]
    d = next((i for i, p in enumerate(points) if p["is_default"]), None)
    out = {"cost": cost_key, "error_rtol": rtol, "front": [points[i]["label"] for i in front],
           "strict_front": [points[i]["label"] for i in strict], "default_index": d}
    if d is None:
        out.update(default_on_front=None, default_note="the default point was not in this grid (--quick?)")
        return out
    p = points[d]
    out["default_on_front"] = p["on_front"]
    if p["error"] is None:
        note = f"the default point did not give an error ({p['status']})"
    elif p["on_front"]:
        rank = front.index(d)
        where = ("the cheapest front point" if rank == 0 else
                 "the most accurate front point" if rank == len(front) - 1 else f"front point {rank + 1} of {len(front)}")
        note = f"on the front ({where})"
    else:
        note = (f"off the front: {' and '.join(p['dominated_by'])} "
                f"{'is' if len(p['dominated_by']) == 1 else 'are'} as accurate (within {100 * rtol:g} %) and cheaper; "
                f"the default costs {p['front_slack']:.2f}x the cheapest point that is as accurate"
                + (" (within the timing noise)" if p["front_slack"] < TIMING_NOISE else ""))
    out["default_on_strict_front"] = p["on_strict_front"]
    out["default_note"] = note
    out["default_within_timing_noise"] = bool(p["on_front"] or (p["front_slack"] or math.inf) < TIMING_NOISE)
    return out


def plot(case: str, res: dict, png: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = res["points"]
    ok = [p for p in pts if p.get("error") is not None and _finite(p.get("wall_time_s"))]
    failed = [p for p in pts if p not in ok]
    fig, ax = plt.subplots(figsize=(6.8, 4.8))
    res_key, res_values = CASES[case]["resolution"]
    step_key, step_values = CASES[case]["step"]
    colours = plt.cm.viridis([k / max(1, len(res_values) - 1) * 0.85 for k in range(len(res_values))])
    for k, p in enumerate(ok):
        c = colours[res_values.index(p["settings"][res_key])] if p["settings"][res_key] in res_values else "grey"
        ax.plot(p["wall_time_s"], p["error"], "o", color=c, ms=7, mec="k" if p["on_front"] else c, zorder=3)
        if _finite(p.get("cpu_time_s")):
            ax.plot([p["cpu_time_s"], p["wall_time_s"]], [p["error"]] * 2, "-", color="0.75", lw=0.8, zorder=1)
            ax.plot(p["cpu_time_s"], p["error"], "o", ms=4, mfc="none", mec="0.55", zorder=1,
                    label="CPU time of the same point" if k == 0 else None)
        # Labels around the marker by time-step value (smallest step = dearest: right of it; largest:
        # left), so that the points of one resolution (nearly equal errors) do not write over each other.
        j = step_values.index(p["settings"][step_key]) if p["settings"][step_key] in step_values else k
        dx_, dy_, ha = ((6, 7, "left"), (6, -11, "left"), (-6, 7, "right"))[j % 3]
        ax.annotate(p["label"], (p["wall_time_s"], p["error"]), xytext=(dx_, dy_), textcoords="offset points",
                    fontsize=7, ha=ha)
    front = sorted((p for p in ok if p["on_front"]), key=lambda p: p["wall_time_s"])
    if front:
        xs = [p["wall_time_s"] for p in front]
        ys = [p["error"] for p in front]
        xmax = max(p["wall_time_s"] for p in ok) * 2.2
        ax.step(xs + [xmax], ys + [ys[-1]], where="post", color="C3", lw=1.2, zorder=2, label="Pareto front")
    d = [p for p in ok if p["is_default"]]
    if d:
        ax.plot(d[0]["wall_time_s"], d[0]["error"], "*", ms=18, mfc="none", mec="C3", mew=1.6, zorder=4,
                label="default settings" + (" (on front)" if d[0]["on_front"] else " (off front)"))
    ax.set_xscale("log")
    ax.set_yscale("log")
    if ok:  # a log axis over less than a factor of 3 would only show noise digits: widen it
        lo, hi = min(p["error"] for p in ok), max(p["error"] for p in ok)
        if lo > 0 and hi / lo < 3:
            mid = math.sqrt(lo * hi)
            ax.set_ylim(mid / 1.8, mid * 1.8)
        times = [p["wall_time_s"] for p in ok] + [p["cpu_time_s"] for p in ok if _finite(p.get("cpu_time_s"))]
        ax.set_xlim(min(times) / 1.4, max(times) * 2.2)
    ax.set_xlabel("wall time [s]")
    ax.set_ylabel(CASES[case]["metric"][0])
    title = f"{case}: error vs wall time" + (" (quick grid)" if res["quick"] else "")
    ax.set_title(title, fontsize=9)
    if failed:  # points without an error: listed in the corner, one line each
        lines = ["no error:"] + [f"{p['label']}: {p['status'].split(' (')[0][:45]}" for p in failed[:6]]
        lines += [f"and {len(failed) - 6} more"] if len(failed) > 6 else []
        ax.text(0.02, 0.03, "\n".join(lines), transform=ax.transAxes, fontsize=7, va="bottom", ha="left",
                color="0.3", bbox=dict(boxstyle="round", fc="white", ec="0.8"))
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="best")
    m = res["machine"]
    fig.text(0.01, 0.005, f"{m['cpu_count']} x {m['cpu_model'][:40]}, {m['date']}, OMP threads {m['omp_threads']}, "
                          f"load at start {m['load_average_at_start'][0]:.1f}", fontsize=6, color="grey")
    fig.tight_layout(rect=(0, 0.02, 1, 1))
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=120)
    plt.close(fig)


def _fmt(x, spec):
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def markdown(res: dict) -> str:
    case = res["case"]
    rows = [f"**{case}** — metric `{res['metric']['name']}`: {res['metric']['description']}.", "",
            "| settings | error | wall time [s] | CPU time [s] | steps | µs / liquid particle-step | status | on front? (wall) | on front? (CPU) |",
            "|---|---|---|---|---|---|---|---|---|"]
    for p in res["points"]:
        name = p["label"] + (" **(default)**" if p["is_default"] else "")
        err = p.get("error")
        front = "**yes**" if p.get("on_front") else ("no" if p.get("front_slack") is None else
                                                       f"no ({p['front_slack']:.2f}× slower than the front)")
        if p.get("front_slack") is None and not p.get("on_front"):
            front = "–"
        cpu = ("**yes**" if p.get("on_cpu_time_front") else "–" if p.get("cpu_time_front_slack") is None
               else f"no ({p['cpu_time_front_slack']:.2f}×)")
        err_text = "–" if err is None else f"{err * 100:.3g} %"
        rows.append(f"| {name} | {err_text} | {_fmt(p.get('wall_time_s'), '.1f')} | "
                    f"{_fmt(p.get('cpu_time_s'), '.1f')} | {p.get('steps', '–')} | {_fmt(p.get('us_per_liquid_particle_step'), '.2f')} | "
                    f"{p['status']} | {front} | {cpu} |")
    rows += ["", f"Default (wall time): {res['analysis']['default_note']}.",
             f"Default (CPU time): {res['analysis_cpu_time']['default_note']}."]
    return "\n".join(rows)


# --------------------------------------------------------------------------------------------------

def sweep(case: str, quick: bool, timeout_s: float) -> dict:
    spec = CASES[case]
    res_key, res_values = spec["resolution"]
    step_key, step_values = spec["step"]
    if quick:
        res_values, step_values = spec["quick"]
    machine = machine_info()
    started = time.perf_counter()
    points = []
    with tempfile.TemporaryDirectory(prefix=f"speed_vs_error_{case}_") as tmp:
        for rv in res_values:
            for sv in step_values:
                s = {res_key: rv, step_key: sv}
                lab = label(case, s)
                print(f"[speed_vs_error] {case}: {lab} ...", flush=True)
                r = run_isolated(case, s, Path(tmp) / f"p{len(points)}", spec["t_end"], timeout_s)
                p = {"label": lab, "settings": s, "is_default": s == spec["default"], **r}
                points.append(p)
                print(f"[speed_vs_error]   {p['status']}: error {_fmt(p.get('error'), '.4g')}, "
                      f"wall {_fmt(p.get('wall_time_s'), '.1f')} s, steps {p.get('steps', '–')}, "
                      f"{_fmt(p.get('us_per_liquid_particle_step'), '.2f')} us/particle-step", flush=True)
    machine["load_average_at_end"] = list(os.getloadavg())
    res = {"benchmark": "speed_vs_error", "case": case, "quick": quick,
           "command": "nice -n 10 /usr/bin/python3 benchmarks/speed_vs_error.py --case " + case + (" --quick" if quick else ""),
           "machine": machine, "metric": {"name": spec["metric"][0], "description": spec["metric"][1]},
           "cost": "wall_time_s: elapsed time of the whole point (scene build, run, and for coupled cases the "
                   "MPI/YADE start-up), in its own process; solver_wall_time_s: the time stepping alone",
           "t_end": spec["t_end"], "ci_setting": spec["ci"],
           "grid": {"resolution": {"key": res_key, "values": res_values}, "time_step": {"key": step_key, "values": step_values}},
           "default": spec["default"], "points": points}
    res["analysis"] = analyse(points, "wall_time_s")
    res["default_on_front"] = res["analysis"]["default_on_front"]
    # The same on CPU time, which the other jobs on a shared machine disturb much less than wall time.
    cpu_points = copy.deepcopy(points)
    res["analysis_cpu_time"] = analyse(cpu_points, "cpu_time_s")
    for p, q in zip(points, cpu_points):
        p["on_cpu_time_front"], p["cpu_time_front_slack"] = q["on_front"], q["front_slack"]
    res["case_compute_s"] = time.perf_counter() - started
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"speed_vs_error_{case}.json"
    path.write_text(json.dumps(res, indent=1))
    png = PLOTS / f"pareto_{case}.png"
    plot(case, res, png)
    res["plot"] = str(png.relative_to(REPO))
    path.write_text(json.dumps(res, indent=1))
    print(f"[speed_vs_error] {case}: front = {res['analysis']['front']}; default: {res['analysis']['default_note']}; "
          f"{res['case_compute_s']:.0f} s; wrote {path.relative_to(REPO)} and {res['plot']}", flush=True)
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", choices=CASE_NAMES + ("all",), default="all")
    ap.add_argument("--quick", action="store_true", help="2 x 2 grid at the cheapest settings (a few minutes)")
    ap.add_argument("--threads", type=int, default=1, help="OpenMP threads of the single-phase runs (default 1)")
    ap.add_argument("--timeout", type=float, default=900, help="wall-time limit per point [s]")
    ap.add_argument("--markdown", action="store_true", help="print the tables of the saved JSON files; no runs")
    ap.add_argument("--snapshot", action="store_true",
                    help="run a frozen copy of the checkout's sphdem, scenes and YADE scripts (for a checkout "
                         "that is being edited and rebuilt meanwhile)")
    args = ap.parse_args(argv)
    cases = CASE_NAMES if args.case == "all" else (args.case,)
    if args.markdown:
        for case in cases:
            path = RESULTS / f"speed_vs_error_{case}.json"
            if path.exists():
                print(markdown(json.loads(path.read_text())) + "\n")
        return 0
    os.environ["OMP_NUM_THREADS"] = str(args.threads)  # inherited by the spawned point processes
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="speed_vs_error_code_") as snap:
        if args.snapshot:
            CODE_INFO.update(make_snapshot(Path(snap)))
            print(f"[speed_vs_error] running a snapshot of the working tree in {snap}", flush=True)
        for case in cases:
            sweep(case, args.quick, args.timeout)
    print(f"[speed_vs_error] total {time.perf_counter() - start:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
