#!/usr/bin/env python3
"""What the SPH-DEM coupling costs when no solid is near the liquid ("model only what a scene needs").

Dam break at dx = 20 mm (8k liquid) on 1 thread: no coupling, 5,000 spheres beside the tank (more than
2h from every liquid particle), and the same spheres inside the liquid column. Prints ms per step and
the coupling stage's share, plus the per-step cost of handing 5,000 spheres over (set_spheres), and
writes benchmarks/results/coupling_far_from_liquid.json.

    OMP_NUM_THREADS=1 /usr/bin/python3 benchmarks/coupling_far_from_liquid.py
"""
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "sph_module" / "python"))

from sphdem import _core, scene as scene_mod  # noqa: E402
from sphdem.liquid.build import make_simulation  # noqa: E402

N_SPHERES, STEPS = 5000, 200


def spheres(where: str, rng) -> np.ndarray:
    x = rng.uniform(2.0, 3.0, N_SPHERES) if where == "far" else rng.uniform(0.0, 0.2, N_SPHERES)
    return np.column_stack([x, rng.uniform(0, 0.1, N_SPHERES), rng.uniform(0, 0.4, N_SPHERES)])


def run(mode: str) -> dict:
    scene = scene_mod.load(REPO / "studies" / "dam_break" / "scene.json", {"liquid.particle_spacing": 0.02})
    sim, _ = make_simulation(scene)
    if mode != "none":
        X = spheres(mode, np.random.default_rng(1))
        coupling = _core.SphDemCoupling(_core.CouplingParameters.from_fluid(sim.config.fluid), sim.config.domain)
        coupling.set_spheres(X, np.zeros_like(X), np.full(N_SPHERES, 0.002))
        sim.add_external_term(coupling)
    sim.advance(1.0, 20)
    before = dict(sim.stage_seconds())
    start = time.perf_counter()
    sim.advance(1.0, STEPS)
    wall = time.perf_counter() - start
    coupling_s = sim.stage_seconds().get("external", 0.0) - before.get("external", 0.0)
    return {"mode": mode, "ms_per_step": 1e3 * wall / STEPS, "coupling_ms_per_step": 1e3 * coupling_s / STEPS}


def main() -> int:
    rows = [run(m) for m in ("none", "far", "inside")]
    p = _core.CouplingParameters()
    p.liquid_rest_density, p.sound_speed, p.kinematic_viscosity, p.smoothing_length = 1000.0, 30.0, 1e-6, 0.024
    c = _core.SphDemCoupling(p, _core.Domain())
    X = np.random.default_rng(1).uniform(0, 1, (N_SPHERES, 3))
    start = time.perf_counter()
    for _ in range(STEPS):
        c.set_spheres(X, np.zeros_like(X), np.full(N_SPHERES, 0.002))
    handover_ms = 1e3 * (time.perf_counter() - start) / STEPS
    for r in rows:
        print(f"{r['mode']:7s} {r['ms_per_step']:.3f} ms/step, coupling stage {r['coupling_ms_per_step']:.3f} ms/step")
    print(f"set_spheres ({N_SPHERES} spheres): {handover_ms:.3f} ms per step")
    out = REPO / "benchmarks" / "results" / "coupling_far_from_liquid.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"rows": rows, "set_spheres_ms": handover_ms, "spheres": N_SPHERES}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
