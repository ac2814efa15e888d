#!/usr/bin/env python3
"""Benchmark: what the YADE coupling costs per step and per coupled sphere.

For each sphere count it runs, in the same session: YADE alone on the same spheres (DEM baseline),
and the coupled job (YADE + the SPH fluid program over FoamCoupling, exchange every step). From the
fluid side's HDF5 it splits the step into SPH, coupling physics (eq 15, 6, 7 x lambda between liquid
and spheres) and the MPI exchange.

  /usr/bin/python3 benchmarks/coupling_overhead.py            # 1k and 5k spheres
Output: benchmarks/results/coupling_overhead.json
"""
from __future__ import annotations

import ast
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO / "sph_module" / "python"))

from sphdem.yade.coupled_run import run_coupled_scene  # noqa: E402
from sphdem.yade.launcher import mpi_env  # noqa: E402

SCENE = REPO / "studies" / "coupling_overhead" / "scene.json"
# Lattice spacing [m] of sphere centres in the 0.4 m cube that gives about N spheres.
CASES = {1000: 0.04, 4913: 0.0235}


def dem_only(spacing: float, steps: int) -> float:
    cmd = ["yade", "-j1", "-n", "-x", str(REPO / "yade_scripts" / "dem_only.py"), str(SCENE), str(steps),
           "--set", f"solids.lattices=[{{\"lo\": [0.05, 0.05, 0.05], \"hi\": [0.45, 0.45, 0.45], \"spacing\": {spacing}, \"radius\": 0.01}}]"]
    out = subprocess.run(cmd, capture_output=True, text=True, env=mpi_env({**os.environ, "OMP_NUM_THREADS": "1"}),
                         timeout=600, cwd=REPO).stdout
    return float(re.search(r"dem_only: \d+ spheres, ([0-9.]+) ms/step", out).group(1))


def coupled(spacing: float, workdir: Path) -> dict:
    out = workdir / f"coupled_{spacing}.h5"
    lattice = [{"lo": [0.05, 0.05, 0.05], "hi": [0.45, 0.45, 0.45], "spacing": spacing, "radius": 0.01}]
    t0 = time.perf_counter()
    code = run_coupled_scene(SCENE, out, {"solids.lattices": lattice}, timeout_s=1200)
    total = time.perf_counter() - t0
    if code != 0:
        raise RuntimeError(f"coupled run failed ({code})")
    with h5py.File(out) as f:
        stages = ast.literal_eval(f.attrs["stage_seconds"])
        stats = dict(kv.split("=") for kv in f.attrs["exchange_stats"].split())
        steps, wall = int(f.attrs["steps"]), float(f.attrs["wall_time_s"])
        n_liquid = int(f["parameters"].attrs["n_liquid"])
        n_spheres = int(f["coupled"].attrs["tracked_spheres"])
    exchanges = float(stats["exchanges"])
    comm_us = float(stats["comm_us_per_exchange"])
    wait_us = float(stats["wait_us_per_exchange"])
    sph_s = sum(v for k, v in stages.items() if k != "external")
    return {"steps": steps, "wall_s": wall, "process_wall_s": total, "n_liquid": n_liquid,
            "ms_per_step": 1e3 * wall / steps, "sph_ms_per_step": 1e3 * sph_s / steps,
            "coupling_physics_ms_per_step": 1e3 * stages.get("external", 0.0) / steps,
            "exchange_comm_ms_per_step": comm_us / 1e3, "yade_side_wait_ms_per_step": wait_us / 1e3,
            "exchange_us_per_body": float(stats["us_per_body_exchange"]), "exchanges": exchanges,
            "tracked_spheres": n_spheres}


def main() -> int:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n, spacing in CASES.items():
            dem = dem_only(spacing, 200)
            c = coupled(spacing, Path(tmp))
            row = {"spheres": n, "dem_only_ms_per_step": dem, **c,
                   "exchange_us_per_body_step": c["exchange_us_per_body"],
                   "coupling_physics_us_per_body_step": 1e3 * c["coupling_physics_ms_per_step"] / n,
                   "sph_plus_exchange_over_dem": (c["sph_ms_per_step"] + c["coupling_physics_ms_per_step"]
                                                  + c["exchange_comm_ms_per_step"]) / dem}
            rows.append(row)
            print(f"[bench] {n} spheres: DEM alone {dem:.3f} ms/step; coupled {c['ms_per_step']:.3f} ms/step = SPH "
                  f"{c['sph_ms_per_step']:.3f} + coupling {c['coupling_physics_ms_per_step']:.3f} + exchange "
                  f"{c['exchange_comm_ms_per_step']:.3f} (+ waiting for YADE); exchange {c['exchange_us_per_body']:.2f} "
                  f"us/body", flush=True)
    out = HERE / "results" / "coupling_overhead.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"benchmark": "coupling_overhead", "date": time.strftime("%Y-%m-%d %H:%M"),
                               "cpu_count": os.cpu_count(), "cases": rows}, indent=1))
    print(f"[bench] wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
