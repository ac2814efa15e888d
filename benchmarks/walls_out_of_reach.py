#!/usr/bin/env python3
"""What walls out of reach of the liquid cost ("model only what a scene needs").

Dam break at dx = 10 mm (8,000 liquid particles) with spring-dashpot walls (wall_model.type =
"spring_dashpot"): the tank's 5 planes plus a lid at z = 0.45 m, and the first 200 steps, while the
column still stands at x < 0.2 m, so the far end and the lid are out of reach. The wall stage is timed
(ms per step) with those two walls and without them, 1 thread: the difference is what the two walls
out of reach cost. Writes benchmarks/results/walls_out_of_reach.json.

    OMP_NUM_THREADS=1 /usr/bin/python3 benchmarks/walls_out_of_reach.py
"""
import json
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "sph_module" / "python"))

from sphdem import scene as scene_mod  # noqa: E402
from sphdem.liquid.build import make_simulation  # noqa: E402

STEPS = 200
LID = {"name": "lid", "plane": {"point": [0, 0, 0.45], "normal": [0, 0, -1]}}


def run(with_far_walls: bool) -> dict:
    raw = json.loads((REPO / "studies" / "dam_break" / "scene.json").read_text())
    raw["wall_model"] = {"type": "spring_dashpot"}
    if with_far_walls:
        raw["walls"].append(LID)
    else:
        raw["walls"] = [w for w in raw["walls"] if w["name"] != "far end"]
        raw["domain"]["hi"][0] = 0.8  # the liquid stays at x < 0.2 m for these steps either way
    scene = scene_mod.validate(raw)
    sim, _ = make_simulation(scene)
    sim.advance(1.0, 20)
    before = dict(sim.stage_seconds())
    start = time.perf_counter()
    sim.advance(1.0, STEPS)
    wall_clock = time.perf_counter() - start
    walls_s = sim.stage_seconds()["walls"] - before.get("walls", 0.0)
    return {"walls": len(scene["walls"]), "far_walls": with_far_walls, "ms_per_step": 1e3 * wall_clock / STEPS,
            "wall_stage_ms_per_step": 1e3 * walls_s / STEPS}


def main() -> int:
    rows = [run(True), run(False), run(True), run(False)]  # alternated; best of two each
    best = {flag: min((r for r in rows if r["far_walls"] == flag), key=lambda r: r["wall_stage_ms_per_step"])
            for flag in (True, False)}
    for flag, r in best.items():
        print(f"{r['walls']} walls ({'with' if flag else 'without'} the 2 out of reach): wall stage "
              f"{r['wall_stage_ms_per_step']:.4f} ms/step, step {r['ms_per_step']:.3f} ms")
    extra = best[True]["wall_stage_ms_per_step"] - best[False]["wall_stage_ms_per_step"]
    print(f"the 2 walls out of reach cost {extra:.4f} ms/step")
    out = REPO / "benchmarks" / "results" / "walls_out_of_reach.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"rows": rows, "best": {str(k): v for k, v in best.items()},
                               "far_walls_cost_ms_per_step": extra}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
