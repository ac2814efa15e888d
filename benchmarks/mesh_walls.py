#!/usr/bin/env python3
"""Benchmark: the cost of mesh walls against the analytic walls they stand for (issue 15 item 5), same run.

A still column (H = 0.2 m) in a cylinder of R = 0.05 m and in a 0.1 x 0.1 m box, spring-dashpot walls
(where the wall stage is every liquid particle against every wall within reach), dx = 5 mm. Per case:
the wall stage (Simulation's "walls" timer) and the whole step, in microseconds per liquid particle-step:
  cylinder  analytic floor plane + cylinder  /  a closed 10k-triangle mesh (128 segments x 39 rings + caps)
  box       five analytic planes              /  a 12-triangle mesh box  /  a 10k-triangle mesh box
Also the time to build each mesh's cell grid and to fill the scene (the fill's wall-distance queries).
Timed over 200 steps after 20 (the neighbour lists built), on OMP_NUM_THREADS threads (default 1).

    /usr/bin/python3 benchmarks/mesh_walls.py            # about a minute
Output: benchmarks/results/mesh_walls.json
"""
from __future__ import annotations

import json
import math
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")  # before the engine loads: OpenMP reads it once
HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO / "sph_module" / "python"))

from sphdem import _core, scene as scene_mod  # noqa: E402
from sphdem.liquid.build import FLUID, make_simulation  # noqa: E402

SCENE = REPO / "studies" / "hydrostatic" / "scene.json"
DX, STEPS = 0.005, 200


def subdivided_box(lo, hi, k):
    """A closed box, each face a k x k grid of quads (12 k^2 triangles), vertices shared, facing outwards."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    index, vertices, triangles = {}, [], []

    def vid(p):
        key = tuple(np.round(p, 12))
        if key not in index:
            index[key] = len(vertices)
            vertices.append(p)
        return index[key]

    s = np.linspace(0.0, 1.0, k + 1)
    for axis in range(3):
        u, v = [a for a in range(3) if a != axis]
        for side, sign in ((lo[axis], -1.0), (hi[axis], 1.0)):
            for i in range(k):
                for j in range(k):
                    corners = []
                    for di, dj in ((0, 0), (1, 0), (1, 1), (0, 1)):
                        p = np.empty(3)
                        p[axis] = side
                        p[u] = lo[u] + s[i + di] * (hi[u] - lo[u])
                        p[v] = lo[v] + s[j + dj] * (hi[v] - lo[v])
                        corners.append(vid(p))
                    a, b, c, d = corners
                    # (u, v, axis) is right-handed for axis 0 and 2 and left-handed for 1; face outwards.
                    outward = sign * (1.0 if axis != 1 else -1.0)
                    triangles += [[a, b, c], [a, c, d]] if outward > 0 else [[a, c, b], [a, d, c]]
    return np.array(vertices), np.array(triangles, np.int32)


def cylinder(radius, height, segments, rings):
    """A closed cylinder (side in `rings` bands, both caps), circumscribed, facing outwards."""
    phi = 2 * math.pi * (np.arange(segments) + 0.5) / segments
    circle = radius / math.cos(math.pi / segments) * np.stack([np.cos(phi), np.sin(phi)], axis=1)
    z = np.linspace(0.0, height, rings + 1)
    vertices = [np.c_[circle, np.full(segments, zk)] for zk in z] + [np.array([[0, 0, 0], [0, 0, height]])]
    v = np.concatenate(vertices)
    bottom, top = len(v) - 2, len(v) - 1
    tris = []
    for r in range(rings):
        for k in range(segments):
            a, b = r * segments + k, r * segments + (k + 1) % segments
            tris += [[a, b, b + segments], [a, b + segments, a + segments]]
    for k in range(segments):
        a, b = k, (k + 1) % segments
        tris += [[bottom, b, a], [top, rings * segments + a, rings * segments + b]]
    return v, np.array(tris, np.int32)


def mesh_wall(v, t, offset=(0.0, 0.0, 0.0)):
    return {"name": "tank", "mesh": {"vertices": v.tolist(), "triangles": t.tolist(), "liquid_side": "inside",
                                     "offset": list(offset)}}


def run_case(name: str, overrides: dict) -> dict:
    scene = scene_mod.load(SCENE, {"liquid.particle_spacing": DX, "wall_model.type": "spring_dashpot", **overrides})
    start = time.perf_counter()
    sim, _ = make_simulation(scene)
    fill_s = time.perf_counter() - start
    sim.advance(1.0, 20)  # past the first neighbour build
    before = dict(sim.stage_seconds())
    start = time.perf_counter()
    sim.advance(1.0, STEPS)
    step_s = time.perf_counter() - start
    walls_s = sim.stage_seconds()["walls"] - before.get("walls", 0.0)
    n = int(np.count_nonzero(np.asarray(sim.kind) == FLUID))
    per = 1e6 / (STEPS * n)
    return {"case": name, "n_liquid": n, "steps": STEPS, "walls_us_per_particle_step": walls_s * per,
            "step_us_per_particle_step": step_s * per, "fill_s": fill_s}


def main() -> int:
    threads = os.environ.get("OMP_NUM_THREADS", "1")
    cyl_v, cyl_t = cylinder(0.05, 0.3, 128, 39)
    box_v, box_t = subdivided_box([0, 0, 0], [0.1, 0.1, 0.3], 29)
    box12_v, box12_t = subdivided_box([0, 0, 0], [0.1, 0.1, 0.3], 1)
    builds = {}
    for label, (v, t) in {"cylinder_mesh": (cyl_v, cyl_t), "box_mesh_10k": (box_v, box_t)}.items():
        start = time.perf_counter()
        mesh = _core.TriangleMesh(v, t)
        builds[label] = {"triangles": mesh.triangle_count, "closed": mesh.closed, "cell_width_m": mesh.cell_width,
                         "build_s": time.perf_counter() - start}
    column = {"liquid.regions": [{"cylinder": {"center": [0.05, 0.05, 0.0], "axis": [0, 0, 1], "radius": 0.05,
                                               "length": 0.2}}]}
    cases = [
        ("cylinder_analytic", {**column, "walls": [
            {"name": "floor", "plane": {"point": [0, 0, 0], "normal": [0, 0, 1]}},
            {"name": "side", "cylinder": {"center": [0.05, 0.05, 0.0], "axis": [0, 0, 1], "radius": 0.05}}]}),
        ("cylinder_mesh_10k", {**column, "walls": [mesh_wall(cyl_v, cyl_t, (0.05, 0.05, 0.0))]}),
        ("box_planes", {}),
        ("box_mesh_12", {"walls": [mesh_wall(box12_v, box12_t)]}),
        ("box_mesh_10k", {"walls": [mesh_wall(box_v, box_t)]}),
    ]
    rows = []
    for name, overrides in cases:
        row = run_case(name, overrides)
        rows.append(row)
        print(json.dumps(row), flush=True)
    by = {r["case"]: r for r in rows}
    ratios = {"cylinder_mesh_10k_over_analytic_walls": by["cylinder_mesh_10k"]["walls_us_per_particle_step"]
              / by["cylinder_analytic"]["walls_us_per_particle_step"],
              "box_mesh_12_over_planes_walls": by["box_mesh_12"]["walls_us_per_particle_step"]
              / by["box_planes"]["walls_us_per_particle_step"],
              "box_mesh_10k_over_planes_walls": by["box_mesh_10k"]["walls_us_per_particle_step"]
              / by["box_planes"]["walls_us_per_particle_step"]}
    report = {"benchmark": "mesh_walls", "date": time.strftime("%Y-%m-%d %H:%M"), "machine": platform.node(),
              "cpu_count": os.cpu_count(), "omp_threads": threads, "dx_m": DX, "steps": STEPS,
              "mesh_builds": builds, "cases": rows, "ratios": ratios,
              "load_average_1min_end": os.getloadavg()[0]}
    out = HERE / "results" / "mesh_walls.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(report, indent=1))
    print(json.dumps(ratios), f"\nwrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
