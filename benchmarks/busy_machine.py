#!/usr/bin/env python3
"""Benchmark: a YADE-coupled run on a quiet machine and with one other CPU-bound process (issue 13 item 3;
target: at most 2.5x slower), same run, alternating.

The case is the default mixer scaled down (studies/mixer/scene.json with the tiny overrides of
tests/test_liggghts.py: 250 solids of 20 mm, 0.3 s, blades from 0.05 s), YADE on 1 thread, the liquid on
1 OpenMP thread (the coupled defaults). The bed is filled once, before the timed runs. The load is a
Python busy loop at the same priority (`nice 0`), started before and killed after each loaded run. Per
run: wall time, and from /timings the liquid's own stages and "DEM + exchange + waits" as the liquid's
side sees them; the ratio loaded / quiet of each.

    /usr/bin/python3 benchmarks/busy_machine.py [--repeats 2]    # about 3 minutes
Output: benchmarks/results/busy_machine.json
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

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO / "sph_module" / "python"))

from sphdem.mixer_experiment import run_mixer  # noqa: E402
from sphdem.scene import overrides_from  # noqa: E402

SCENE = REPO / "studies" / "mixer" / "scene.json"
TINY = ["mixer.vessel_diameter=0.2", "mixer.vessel_height=0.2", "mixer.blade_length=0.096",
        "mixer.blade_height=0.0225", "mixer.solid_count=250", "mixer.start_time=0.05", "mixer.ramp_time=0.1",
        "mixer.rve_size=[0.06,0.06,0.06]", "mixer.record_interval=0.025", "time.end=0.3"]
HOG = "while True: pass"


def one_run(tmp: Path, name: str, bed: Path, loaded: bool) -> dict:
    out = tmp / f"{name}.h5"
    hog = subprocess.Popen([sys.executable, "-c", HOG]) if loaded else None
    try:
        start = time.perf_counter()
        rc = run_mixer(SCENE, out, overrides_from(TINY + [f"mixer.packing_file={bed}", "mixer.refill=never"]),
                       timeout_s=1800, plots=False, dem="yade")
        wall = time.perf_counter() - start
    finally:
        if hog is not None:
            hog.kill()
            hog.wait()
    if rc != 0:
        raise SystemExit(f"{name}: the coupled run failed (exit {rc})")
    with h5py.File(out, "r") as f:
        t = dict(f["timings"].attrs)
    return {"name": name, "loaded": loaded, "wall_s": wall, "coupled_wall_s": float(t["wall_s"]),
            "liquid_s": float(t["liquid_s"]), "coupling_s": float(t["coupling_s"]),
            "outside_liquid_s": float(t["outside_liquid_s"]), "coupled_steps": int(t["coupled_steps"])}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    runs = []
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        bed = tmp / "bed.npz"
        print("[busy] filling the bed once", flush=True)
        run_mixer(SCENE, tmp / "fill.h5", overrides_from(TINY + [f"mixer.packing_file={bed}"]), timeout_s=1800,
                  plots=False, dem="yade")
        for k in range(args.repeats):
            for loaded in (False, True):
                r = one_run(tmp, f"{'busy' if loaded else 'quiet'}{k}", bed, loaded)
                runs.append(r)
                print(f"[busy] {r['name']}: coupled loop {r['coupled_wall_s']:.1f} s (liquid {r['liquid_s']:.1f} s, "
                      f"DEM + exchange + waits {r['outside_liquid_s']:.1f} s)", flush=True)
    quiet = min((r for r in runs if not r["loaded"]), key=lambda r: r["coupled_wall_s"])
    busy = [r for r in runs if r["loaded"]]
    ratios = [r["coupled_wall_s"] / quiet["coupled_wall_s"] for r in busy]
    report = {"benchmark": "busy_machine", "date": time.strftime("%Y-%m-%d %H:%M"), "machine": platform.node(),
              "cpu_count": os.cpu_count(), "runs": runs,
              "slowdown_loaded_over_best_quiet": ratios, "target": 2.5, "met": max(ratios) <= 2.5}
    out = HERE / "results" / "busy_machine.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(report, indent=1))
    print(f"[busy] slowdown with one CPU-bound process: {', '.join(f'{x:.2f}x' for x in ratios)} "
          f"(target <= 2.5x); wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
