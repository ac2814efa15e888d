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


def best_of(runs: list[dict]) -> dict:
    best = min(runs, key=lambda r: r["us_per_liquid_particle_step"])
    return {**best, "repeats_us_per_liquid_particle_step": [r["us_per_liquid_particle_step"] for r in runs]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="8k particles, timing runs only")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--timing-steps", type=int, default=300)
    ap.add_argument("--out", type=Path, default=HERE / "results" / "sph_dam_break.json")
    args = ap.parse_args(argv)
    spacings = [0.01] if args.quick else [0.01, 0.0046]  # ~8k and ~78k liquid particles
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for dx in spacings:
            ours, theirs = [], []
            for _ in range(args.repeats):
                ours.append(run_ours(dx, 0.3, args.timing_steps, Path(tmp)))
                theirs.append(run_liggghts(dx, 0.3, args.timing_steps))
            row = {"dx": dx, "sphdem": best_of(ours), "liggghts": best_of(theirs)}
            row["throughput_ratio"] = (row["liggghts"]["us_per_liquid_particle_step"]
                                       / row["sphdem"]["us_per_liquid_particle_step"])
            row["neighbour_ratio"] = (row["sphdem"]["neighbours_within_support_mean"]
                                      / row["liggghts"]["neighbours_within_support_mean"])
            print(f"[bench] dx = {dx}: sphdem {row['sphdem']['us_per_liquid_particle_step']:.3f} us, LIGGGHTS "
                  f"{row['liggghts']['us_per_liquid_particle_step']:.3f} us per particle-step (best of "
                  f"{args.repeats}) -> x{row['throughput_ratio']:.2f}", flush=True)
            if dx == 0.01 and not args.quick:
                full_ours, full_theirs = run_ours(dx, 0.3, None, Path(tmp)), run_liggghts(dx, 0.3, None)
                row["full_run"] = {"sphdem": full_ours, "liggghts": full_theirs,
                                   "time_to_solution_ratio": full_theirs["wall_s"] / full_ours["wall_s"]}
                print(f"[bench] full 0.3 s: sphdem {full_ours['wall_s']:.1f} s ({full_ours['steps']} steps, front "
                      f"error {100 * full_ours['front_max_abs_relative_error']:.1f} %), LIGGGHTS "
                      f"{full_theirs['wall_s']:.1f} s ({full_theirs['steps']} steps, front error "
                      f"{100 * full_theirs['front_max_abs_relative_error']:.1f} %)", flush=True)
            rows.append(row)
    report = {"benchmark": "sph_dam_break", "date": time.strftime("%Y-%m-%d %H:%M"), "machine": platform.node(),
              "cpu_count": os.cpu_count(), "load_average_1min_end": os.getloadavg()[0], "cases": rows}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1))
    print(f"[bench] wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
