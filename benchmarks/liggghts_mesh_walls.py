#!/usr/bin/env python3
"""Benchmark: what it costs the liquid to follow a LIGGGHTS mesh (issue 15 items 3 and 5), same run.

studies/rotating_paddle under LIGGGHTS, the paddle a 10,092-triangle closed mesh (each face of the box a
29 x 29 grid) turned by `fix move/mesh rotate` at 2 rad/s, dt = 2e-4 s, 300 steps, 1 rank, 1 thread:
  scene_box       the liquid's paddle is the scene's turning box (analytic; walls_to_liquid off)
  liggghts_mesh   the liquid's paddle is LIGGGHTS' mesh, its pose fitted to the nodes every step
Per case, from the result file: the liquid's wall stage and its whole step (microseconds per liquid
particle-step), the Python glue per step, and the fix's rigid fit of the mesh per step (ms). LIGGGHTS
holds the same mesh in both cases, so its DEM cost cancels.

    /usr/bin/python3 benchmarks/liggghts_mesh_walls.py      # about a minute
Output: benchmarks/results/liggghts_mesh_walls.json
"""
from __future__ import annotations

import ast
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO / "sph_module" / "python"))
sys.path.insert(0, str(HERE))

from mesh_walls import subdivided_box  # noqa: E402
from sphdem.liggghts.run import environment  # noqa: E402
from sphdem.scene.mesh_file import write_ascii_stl  # noqa: E402

PADDLE_LO, PADDLE_HI = [-0.035, -0.004, 0.004], [0.035, 0.004, 0.046]
DT, STEPS, PERIOD = 2e-4, 300, math.pi
SCRIPT = REPO / "studies" / "rotating_paddle" / "paddle_liggghts.in"


def run_case(tmp: Path, name: str, from_liggghts: bool, stl: Path) -> dict:
    raw = json.loads((REPO / "studies" / "rotating_paddle" / "scene.json").read_text())
    raw["output"] = {"series_interval": 0.02, "snapshot_interval": 0.0}
    raw["time"]["end"] = STEPS * DT
    raw["solids"] = {"density": 2500.0}
    if from_liggghts:
        raw["walls"] = raw["walls"][:3]
        raw["dem"] = {"walls_to_liquid": True}
    else:
        raw["walls"][3]["rotation"].update(omega=2 * math.pi / PERIOD, ramp_time=0.0)
    scene, out = tmp / f"{name}.json", tmp / f"{name}.h5"
    scene.write_text(json.dumps(raw))
    env = {**environment(), "OMP_NUM_THREADS": "1", "PYTHONPATH": str(REPO / "sph_module" / "python")}
    proc = subprocess.run([sys.executable, "-m", "sphdem", "liggghts", str(SCRIPT), "--screen", str(tmp / f"{name}.screen"),
                           "--var", "stl", str(stl), "--var", "scene", str(scene), "--var", "out", str(out),
                           "--var", "period", repr(PERIOD), "--var", "dt", repr(DT), "--var", "steps", str(STEPS)],
                          cwd=REPO, capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        raise SystemExit(f"{name} failed:\n{(proc.stdout + proc.stderr)[-3000:]}")
    with h5py.File(out, "r") as f:
        stages = ast.literal_eval(f.attrs["stage_seconds"])
        stats = json.loads(f.attrs["dem_statistics"])
        timings = dict(f["timings"].attrs)
        n = int(f["parameters"].attrs["n_liquid"])
        steps = int(timings["liquid_steps"])
    per = 1e6 / (n * steps)
    return {"case": name, "n_liquid": n, "liquid_steps": steps,
            "walls_us_per_particle_step": stages["walls"] * per,
            "liquid_us_per_particle_step": sum(stages.values()) * per,
            "glue_ms_per_step": 1e3 * timings["glue_s"] / steps,
            "mesh_pose_ms_per_step": 1e3 * stats.get("mesh_pose_seconds", 0.0) / max(stats["steps"], 1)}


def main() -> int:
    v, t = subdivided_box(PADDLE_LO, PADDLE_HI, 29)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        stl = tmp / "paddle.stl"
        write_ascii_stl(stl, v[t], "paddle")
        rows = []
        for name, from_liggghts in (("scene_box", False), ("liggghts_mesh", True)):
            row = run_case(tmp, name, from_liggghts, stl)
            rows.append(row)
            print(json.dumps(row), flush=True)
    box, mesh = rows
    ratios = {"walls_mesh_over_box": mesh["walls_us_per_particle_step"] / box["walls_us_per_particle_step"],
              "liquid_mesh_over_box": mesh["liquid_us_per_particle_step"] / box["liquid_us_per_particle_step"]}
    report = {"benchmark": "liggghts_mesh_walls", "date": time.strftime("%Y-%m-%d %H:%M"), "machine": platform.node(),
              "cpu_count": os.cpu_count(), "triangles": int(len(t)), "dt_s": DT, "steps": STEPS, "cases": rows,
              "ratios": ratios, "load_average_1min_end": os.getloadavg()[0]}
    out = HERE / "results" / "liggghts_mesh_walls.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(report, indent=1))
    print(json.dumps(ratios), f"\nwrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
