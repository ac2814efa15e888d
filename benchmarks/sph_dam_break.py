#!/usr/bin/env python3
"""Benchmark: our SPH engine against LIGGGHTS' own SPH on the same 3-D dam break, in the same run.

Reports wall time per liquid particle-step (our figure includes the dummy wall particles' cost),
neighbours per particle counted the same way for both (full list within the 2h support), the surge
front error against Martin & Moyce (1952), and the ratios. Both codes run on one core
(OMP_NUM_THREADS=1, 1 MPI rank). Timing runs (a fixed number of steps) alternate between the codes
and are repeated; the best of the repeats is reported, so a burst of load on the shared machine hits
neither code alone. The full-length runs give the front error and the time to solution.

  /usr/bin/python3 benchmarks/sph_dam_break.py                 # 8k and ~78k, timing + full 8k runs
  /usr/bin/python3 benchmarks/sph_dam_break.py --quick         # 8k timing only (about a minute)
  /usr/bin/python3 benchmarks/sph_dam_break.py --quick --pysph # + PySPH's dam_break_3d (run_pysph.py)
  /usr/bin/python3 benchmarks/sph_dam_break.py --quick --splishsplash  # + SPlisHSPlasH's WCSPH (run_splishsplash.py)

With --pysph, PySPH (1 thread, cubic spline, h = 1.2 dx) joins the alternating timing runs, in two
cases (--pysph-case; run_pysph.py has the details; $SPHDEM_PYSPH locates PySPH):
  example    its own dam_break_3d (SPHERIC Test 2 tank, not ours) at the same fluid particle count:
             dx 0.04 m (9,360 fluid) beside our 10 mm (8,000 liquid), 0.02 m (~80,000) beside 4.6 mm.
             No front error (its column is not Martin & Moyce's).
  same_tank  PySPH's WCSPH scheme on our tank and lattice at our dx, hydrostatic start; without
             --quick also the full run to 0.3 s at 10 mm with the front error and time to solution.
With --splishsplash, SPlisHSPlasH 2.19's WCSPH (PyPI pysplishsplash, in a venv of its own that
run_splishsplash.py makes; single precision) joins the alternating timing runs on our tank and lattice.
Output: benchmarks/results/sph_dam_break.json
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(REPO / "sph_module" / "python"))

import run_liggghts_sph as liggghts  # noqa: E402
import run_pysph  # noqa: E402
import run_splishsplash  # noqa: E402
from sphdem import scene as scene_mod  # noqa: E402
from sphdem.analysis import dam_break  # noqa: E402

SCENE = REPO / "studies" / "dam_break" / "scene.json"


def run_ours(dx: float, t_end: float, max_steps: int | None, workdir: Path, threads: int = 1) -> dict:
    out = workdir / f"sphdem_dx{dx}.h5"
    cmd = [sys.executable, "-m", "sphdem", "run", str(SCENE), "--out", str(out), "--quiet",
           "--set", f"liquid.particle_spacing={dx}", "--set", f"time.end={t_end}",
           "--set", "output.snapshot_interval=0.02"]
    if max_steps:
        cmd += ["--set", f"time.max_steps={max_steps}"]
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    subprocess.run(cmd, check=False, env=env, cwd=REPO)
    with h5py.File(out) as f:
        steps, wall = int(f.attrs["steps"]), float(f.attrs["wall_time_s"])
        n_liquid, n_boundary = int(f["parameters"].attrs["n_liquid"]), int(f["parameters"].attrs["n_boundary"])
        h = float(f["parameters"].attrs["smoothing_length"])
        dts = f["series/dt"][()]
        last = sorted(f["snapshots"])[-1]
        pos = f["snapshots"][last]["position"][()]
    counts = liggghts.count_neighbours(pos, 2 * h)
    result = {"code": "sphdem", "dx": dx, "n_liquid": n_liquid, "n_boundary": n_boundary, "threads": threads,
              "steps": steps, "wall_s": wall, "mean_dt": float(dts.mean()),
              "us_per_liquid_particle_step": 1e6 * wall / (steps * n_liquid),
              "neighbours_within_support_mean": float(counts.mean())}
    if not max_steps:
        scene = scene_mod.load(SCENE, {"liquid.particle_spacing": dx})
        cmp = dam_break.report(out, scene)
        result["front_max_abs_relative_error"] = cmp["max_abs_relative_error"]
        result["front_mean_abs_dZ"] = float(np.mean(np.abs(np.array(cmp["Z_simulated"]) - np.array(cmp["Z_reference"]))))
    return result


def run_liggghts(dx: float, t_end: float, max_steps: int | None) -> dict:
    r = liggghts.run(dx, t_end, ranks=1, max_steps=max_steps, nice=0)  # same priority as ours
    keep = {"code": r["code"], "dx": dx, "n_liquid": r["n_particles"], "steps": r["steps"], "wall_s": r["wall_s"],
            "dt": r["dt"], "us_per_liquid_particle_step": r["us_per_particle_step"],
            "neighbours_within_support_mean": r["neighbours_per_particle"].get("full_list_in_support_mean"),
            "settings": r["settings"]}
    if not max_steps:
        mm = r["martin_moyce"]
        keep["front_mean_abs_dZ"] = mm["mean_abs_dZ"]
        keep["front_max_abs_relative_error"] = max(abs(z - ref) / ref for _, ref, z in mm["points"])
    return keep


# PySPH's tank holds 84x our column's volume: equal fluid particle count, not equal dx.
PYSPH_DX = {0.01: 0.04, 0.0046: 0.02}


def run_pysph_leg(dx: float, max_steps: int | None, case: str = "example") -> dict:
    if case == "same_tank":
        r = run_pysph.run_same_tank(dx, max_steps, hdx=1.2, threads=1, nice=0)
    else:
        r = run_pysph.run(dx, max_steps, kernel="CubicSpline", hdx=1.2, threads=1, nice=0)  # same priority as ours
    if "error" in r:
        return r
    return {**r, "n_liquid": r["n_fluid"], "us_per_liquid_particle_step": r["us_per_fluid_particle_step"]}


def best_of(runs: list[dict]) -> dict:
    best = min(runs, key=lambda r: r["us_per_liquid_particle_step"])
    return {**best, "repeats_us_per_liquid_particle_step": [r["us_per_liquid_particle_step"] for r in runs]}


def add_pysph(row: dict, runs: list[dict], repeats: int, key: str = "pysph") -> None:
    """The PySPH leg of a row (row[key]) and its ratios to ours (same run, row[key + '_ratios'])."""
    if "error" in runs[-1]:
        row[key] = runs[-1]
        print(f"[bench] PySPH: {runs[-1]['error']}", flush=True)
        return
    p, o = best_of(runs), row["sphdem"]
    row[key] = p
    o_all = 1e6 * o["wall_s"] / (o["steps"] * (o["n_liquid"] + o["n_boundary"]))
    row[key + "_ratios"] = r = {
        # > 1: ours is faster. Time per fluid particle-step, PySPH / ours (= throughput ours / PySPH).
        "throughput_ratio_sphdem_over_pysph": p["us_per_liquid_particle_step"] / o["us_per_liquid_particle_step"],
        # The same counting the wall / boundary particles too (ours: dummies, PySPH: one boundary layer).
        "throughput_ratio_incl_boundary": p["us_per_particle_step_incl_boundary"] / o_all,
        # PySPH's EPEC evaluates the forces twice per step, ours (kick-drift-kick) once.
        "throughput_ratio_per_force_evaluation": (p["us_per_liquid_particle_step"] / p["force_evaluations_per_step"]
                                                  / o["us_per_liquid_particle_step"]),
        "us_per_liquid_particle_step_sphdem_over_pysph": o["us_per_liquid_particle_step"] / p["us_per_liquid_particle_step"],
        "neighbour_ratio_sphdem_over_pysph": o["neighbours_within_support_mean"] / p["neighbours_within_support_mean"],
    }
    print(f"[bench] PySPH {p.get('case', 'example')} dx = {p['dx']} ({p['n_fluid']} fluid + {p['n_boundary']} boundary): "
          f"{p['us_per_liquid_particle_step']:.3f} us per fluid particle-step (best of {repeats}) -> sphdem "
          f"x{r['throughput_ratio_sphdem_over_pysph']:.2f} (incl. boundary x{r['throughput_ratio_incl_boundary']:.2f}, "
          f"per force evaluation x{r['throughput_ratio_per_force_evaluation']:.2f})", flush=True)


def add_splishsplash(row: dict, runs: list[dict], repeats: int) -> None:
    """The SPlisHSPlasH leg of a row and its ratio to ours (same run)."""
    if "error" in runs[-1]:
        row["splishsplash"] = runs[-1]
        print(f"[bench] SPlisHSPlasH: {runs[-1]['error']}", flush=True)
        return
    p, o = best_of(runs), row["sphdem"]
    row["splishsplash"] = p
    o_all = 1e6 * o["wall_s"] / (o["steps"] * (o["n_liquid"] + o["n_boundary"]))
    row["splishsplash_ratios"] = r = {
        "throughput_ratio_sphdem_over_splishsplash": p["us_per_liquid_particle_step"] / o["us_per_liquid_particle_step"],
        "throughput_ratio_incl_boundary": p["us_per_particle_step_incl_boundary"] / o_all,
    }
    print(f"[bench] SPlisHSPlasH dx = {p['dx']} ({p['fluid_particles']} fluid + {p['boundary_particles']} boundary): "
          f"{p['us_per_liquid_particle_step']:.3f} us per fluid particle-step (best of {repeats}) -> sphdem "
          f"x{r['throughput_ratio_sphdem_over_splishsplash']:.2f} (incl. boundary x{r['throughput_ratio_incl_boundary']:.2f})",
          flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="8k particles, timing runs only")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--timing-steps", type=int, default=300)
    ap.add_argument("--out", type=Path, default=HERE / "results" / "sph_dam_break.json")
    ap.add_argument("--pysph", action="store_true", help="add PySPH to the timing runs (see --pysph-case)")
    ap.add_argument("--pysph-case", choices=("example", "same_tank", "both"), default="both")
    ap.add_argument("--splishsplash", action="store_true", help="add SPlisHSPlasH's WCSPH to the timing runs")
    args = ap.parse_args(argv)
    spacings = [0.01] if args.quick else [0.01, 0.0046]  # ~8k and ~78k liquid particles
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for dx in spacings:
            ours, theirs = [], []
            cases = ([] if not args.pysph else ["example", "same_tank"] if args.pysph_case == "both"
                     else [args.pysph_case])
            pysph = {c: [] for c in cases}
            splish = []
            for _ in range(args.repeats):
                ours.append(run_ours(dx, 0.3, args.timing_steps, Path(tmp)))
                theirs.append(run_liggghts(dx, 0.3, args.timing_steps))
                for c in cases:
                    if not (pysph[c] and "error" in pysph[c][-1]):
                        pdx = PYSPH_DX.get(dx, 4 * dx) if c == "example" else dx
                        pysph[c].append(run_pysph_leg(pdx, args.timing_steps, c))
                if args.splishsplash and not (splish and "error" in splish[-1]):
                    splish.append(run_splishsplash.run(dx, args.timing_steps))
            row = {"dx": dx, "sphdem": best_of(ours), "liggghts": best_of(theirs)}
            row["throughput_ratio"] = (row["liggghts"]["us_per_liquid_particle_step"]
                                       / row["sphdem"]["us_per_liquid_particle_step"])
            row["neighbour_ratio"] = (row["sphdem"]["neighbours_within_support_mean"]
                                      / row["liggghts"]["neighbours_within_support_mean"])
            print(f"[bench] dx = {dx}: sphdem {row['sphdem']['us_per_liquid_particle_step']:.3f} us, LIGGGHTS "
                  f"{row['liggghts']['us_per_liquid_particle_step']:.3f} us per particle-step (best of "
                  f"{args.repeats}) -> x{row['throughput_ratio']:.2f}", flush=True)
            for c in cases:
                add_pysph(row, pysph[c], args.repeats, "pysph" if c == "example" else "pysph_same_tank")
            if splish:
                add_splishsplash(row, splish, args.repeats)
            if dx == 0.01 and not args.quick:
                full_ours, full_theirs = run_ours(dx, 0.3, None, Path(tmp)), run_liggghts(dx, 0.3, None)
                row["full_run"] = {"sphdem": full_ours, "liggghts": full_theirs,
                                   "time_to_solution_ratio": full_theirs["wall_s"] / full_ours["wall_s"]}
                print(f"[bench] full 0.3 s: sphdem {full_ours['wall_s']:.1f} s ({full_ours['steps']} steps, front "
                      f"error {100 * full_ours['front_max_abs_relative_error']:.1f} %), LIGGGHTS "
                      f"{full_theirs['wall_s']:.1f} s ({full_theirs['steps']} steps, front error "
                      f"{100 * full_theirs['front_max_abs_relative_error']:.1f} %)", flush=True)
                if "same_tank" in cases:
                    full_p = run_pysph_leg(dx, None, "same_tank")
                    row["full_run"]["pysph_same_tank"] = full_p
                    if "error" not in full_p:
                        row["full_run"]["time_to_solution_ratio_pysph"] = full_p["wall_s"] / full_ours["wall_s"]
                        print(f"[bench] full 0.3 s: PySPH (our tank) {full_p['wall_s']:.1f} s ({full_p['steps']} "
                              f"steps, front error {100 * full_p['front_max_abs_relative_error']:.1f} %)", flush=True)
            rows.append(row)
    report = {"benchmark": "sph_dam_break", "date": time.strftime("%Y-%m-%d %H:%M"), "machine": platform.node(),
              "cpu_count": os.cpu_count(), "load_average_1min_end": os.getloadavg()[0], "cases": rows}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1))
    print(f"[bench] wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
