#!/usr/bin/env python3
"""Benchmark: cost per particle-step of our SPH engine from ~10k to ~1M liquid particles, 1 and 2 threads.

The case is the 3-D dam break (studies/dam_break/scene.json) with liquid.particle_spacing set per
size. Each (size, threads) case runs in a fresh subprocess (OMP_NUM_THREADS=threads): it builds the
simulation, takes a few warm-up steps (the first neighbour build, first-touch of memory), then times a
fixed number of steps with no output. Reported per case:

* us per liquid particle-step and us per (liquid + wall) particle-step of the timed steps;
* memory per particle: peak RSS (getrusage ru_maxrss) minus the RSS before the build, divided by the
  particle count (liquid + wall). The peak includes the Python builder's temporaries (lattice
  candidates, masks); the RSS held after the run (VmRSS) is given too as the steady figure;
* the engine's stage times over the timed steps and the neighbour builds among them. The timed steps
  are at the start of the collapse, where the liquid barely moves, so the lists (skin h/4) are rebuilt
  rarely or never there; later in the run a rebuild comes every few steps, so a long run costs
  somewhat more per step than these figures. One explicit rebuild (sort + lists) is timed after the
  window and reported per particle, to price them.

The engine is OpenMP (shared memory, one process): the issue's "2-rank speed-up" is, for us, the
2-thread speed-up t(1 thread) / t(2 threads) at the same size. On the shared 2-core machine a second
thread competes with whatever else runs, so the speed-up is a lower bound when the load average is
above ~0; cpu_per_wall (CPU seconds over wall seconds of the timed steps) tells how much of two cores
the case actually got.

  /usr/bin/python3 benchmarks/sph_scaling.py           # ~10k, ~100k, ~1M liquid at 1 and 2 threads
  /usr/bin/python3 benchmarks/sph_scaling.py --quick   # ~10k and ~100k, 1 thread (smoke run)
Output: benchmarks/results/sph_scaling.json and .png
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
SCENE = REPO / "studies" / "dam_break" / "scene.json"
# Liquid column 0.2 x 0.1 x 0.4 m = 0.008 m^3: N_liquid ~ 0.008 / dx^3 (fewer where dx does not divide).
SIZES = {"10k": 0.0093, "100k": 0.0043, "1M": 0.002}


def _vmrss_kb() -> int:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def worker(dx: float, steps: int, warmup: int) -> dict:
    """One case in this process (called in a fresh subprocess): build, warm up, time `steps` steps."""
    sys.path.insert(0, str(REPO / "sph_module" / "python"))
    from sphdem import scene as scene_mod
    from sphdem.liquid import build

    scene = scene_mod.load(SCENE, {"liquid.particle_spacing": dx})
    rss0 = _vmrss_kb()
    t0 = time.perf_counter()
    sim, particles = build.make_simulation(scene)
    build_s = time.perf_counter() - t0
    peak_after_build = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    n_liquid = int((particles["kind"] == 0).sum())
    n_total = int(len(particles["kind"]))
    del particles  # the engine holds its own copy
    far = 1e9  # end time never reached: max_steps bounds advance()

    t0 = time.perf_counter()
    done_warm = sim.advance(far, warmup)
    warm_s = time.perf_counter() - t0
    warm_stages = dict(sim.stage_seconds())
    builds0 = sim.neighbour_builds
    load0 = os.getloadavg()[0]
    ru0 = resource.getrusage(resource.RUSAGE_SELF)
    t0 = time.perf_counter()
    done = sim.advance(far, steps)
    wall = time.perf_counter() - t0
    ru1 = resource.getrusage(resource.RUSAGE_SELF)
    cpu = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
    stages = {k: v - warm_stages.get(k, 0.0) for k, v in sim.stage_seconds().items()}
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    rss_end = _vmrss_kb()
    t0 = time.perf_counter()
    sim.rebuild_neighbours()  # one explicit sort + list build, to price the rebuilds the window lacks
    rebuild_s = time.perf_counter() - t0
    d = sim.diagnostics()
    return {
        "dx": dx, "threads": int(os.environ.get("OMP_NUM_THREADS", "0") or 0),
        "n_liquid": n_liquid, "n_boundary": n_total - n_liquid, "n_total": n_total,
        "h": float(scene["liquid"]["smoothing_length_factor"] * dx),
        "build_s": build_s, "warmup_steps": done_warm, "warmup_s": warm_s,
        "warmup_stage_seconds": warm_stages,
        "steps": done, "wall_s": wall, "sim_time_end_s": sim.time, "mean_dt": d["dt"],
        "neighbour_builds_in_timed_steps": sim.neighbour_builds - builds0,
        "stage_seconds_timed": stages,
        "one_neighbour_rebuild_s": rebuild_s,
        "one_neighbour_rebuild_us_per_particle": 1e6 * rebuild_s / n_total,
        "neighbours_per_particle_engine": d["neighbours_per_particle"],
        "us_per_liquid_particle_step": 1e6 * wall / (done * n_liquid),
        "us_per_particle_step": 1e6 * wall / (done * n_total),
        "ms_per_step": 1e3 * wall / done,
        # CPU seconds / wall seconds of the timed steps: ~threads when every thread had a core to itself
        "cpu_s": cpu, "cpu_per_wall": cpu / wall,
        "load_average_1min_start": load0,
        "rss_before_build_MB": rss0 / 1024, "peak_rss_MB": peak / 1024,
        "peak_rss_after_build_MB": peak_after_build / 1024, "rss_end_MB": rss_end / 1024,
        "peak_bytes_per_particle": 1024 * (peak - rss0) / n_total,
        "steady_bytes_per_particle": 1024 * (rss_end - rss0) / n_total,
        "load_average_1min_end": os.getloadavg()[0],
    }


def run_case(dx: float, threads: int, steps: int, warmup: int, timeout: float) -> dict:
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(dx),
           "--steps", str(steps), "--warmup", str(warmup)]
    try:
        proc = subprocess.run(cmd, env=env, cwd=REPO, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"dx": dx, "threads": threads, "error": f"timed out after {timeout:.0f} s"}
    if proc.returncode != 0:
        return {"dx": dx, "threads": threads, "error": f"rc={proc.returncode}: {proc.stderr[-2000:]}"}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    for threads, marker in ((1, "o"), (2, "s")):
        sel = sorted((r for r in rows if r.get("threads") == threads and "error" not in r),
                     key=lambda r: r["n_liquid"])
        if not sel:
            continue
        n = [r["n_liquid"] for r in sel]
        # CPU / wall of the timed steps: below ~1.5 at 2 threads, the second thread had no core of its own
        cores = f" (got {min(r['cpu_per_wall'] for r in sel):.1f}-{max(r['cpu_per_wall'] for r in sel):.1f} cores)"
        ax1.plot(n, [r["us_per_liquid_particle_step"] for r in sel], marker + "-",
                 label=f"{threads} thread{'s' * (threads > 1)}, per liquid particle{cores}")
        ax1.plot(n, [r["us_per_particle_step"] for r in sel], marker + "--",
                 label=f"{threads} thread{'s' * (threads > 1)}, per liquid + wall particle")
        if threads == 1:
            ax2.plot(n, [r["peak_bytes_per_particle"] for r in sel], "o-", label="peak RSS delta")
            ax2.plot(n, [r["steady_bytes_per_particle"] for r in sel], "o--", label="RSS after run")
    for ax, ylabel, title in ((ax1, "µs per particle-step", "sphdem SPH, 3-D dam break"),
                              (ax2, "bytes per particle (liquid + wall)", "memory (1 thread)")):
        ax.set_xscale("log")
        ax.set_xlabel("liquid particles")
        ax.set_ylabel(ylabel)
        ax.set_ylim(bottom=0)
        ax.set_title(title)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="~10k and ~100k liquid particles, 1 thread")
    ap.add_argument("--sizes", nargs="+", choices=sorted(SIZES), default=None)
    ap.add_argument("--threads", nargs="+", type=int, default=None)
    ap.add_argument("--steps", type=int, default=30, help="timed steps per case")
    ap.add_argument("--warmup", type=int, default=5, help="untimed steps before the timed ones")
    ap.add_argument("--repeats", type=int, default=2, help="best of this many (1 for the 1M case)")
    ap.add_argument("--timeout", type=float, default=900.0, help="per case [s]")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "sph_scaling.json")
    ap.add_argument("--worker", type=float, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker is not None:
        print(json.dumps(worker(args.worker, args.steps, args.warmup)))
        return 0

    sizes = args.sizes or (["10k", "100k"] if args.quick else ["10k", "100k", "1M"])
    threads = args.threads or ([1] if args.quick else [1, 2])
    rows = []
    for size in sizes:
        dx = SIZES[size]
        repeats = 1 if size == "1M" else args.repeats
        runs = {t: [] for t in threads}
        for _ in range(repeats):
            for t in threads:  # alternate thread counts, so a burst of load hits neither alone
                r = run_case(dx, t, args.steps, args.warmup, args.timeout)
                runs[t].append(r)
                if "error" in r:
                    print(f"[scaling] {size} dx={dx} {t} thr: FAILED {r['error'][:300]}", flush=True)
                else:
                    print(f"[scaling] {size} dx={dx} {t} thr: {r['n_liquid']} liquid + {r['n_boundary']} wall, "
                          f"{r['us_per_liquid_particle_step']:.3f} us/liquid p-step, "
                          f"{r['us_per_particle_step']:.3f} us/p-step, peak {r['peak_bytes_per_particle']:.0f} B/p, "
                          f"cpu/wall {r['cpu_per_wall']:.2f}, build {r['build_s']:.1f} s, "
                          f"load {r['load_average_1min_start']:.2f}", flush=True)
        for t in threads:
            good = [r for r in runs[t] if "error" not in r]
            if not good:
                rows.append({**runs[t][-1], "size": size})
                continue
            best = min(good, key=lambda r: r["us_per_liquid_particle_step"])
            rows.append({**best, "size": size,
                         "repeats_us_per_liquid_particle_step": [r["us_per_liquid_particle_step"] for r in good]})
    cores = {}
    speedups = {}
    for size in sizes:
        one = [r for r in rows if r["size"] == size and r.get("threads") == 1 and "error" not in r]
        two = [r for r in rows if r["size"] == size and r.get("threads") == 2 and "error" not in r]
        if one and two:
            speedups[size] = one[0]["wall_s"] / one[0]["steps"] / (two[0]["wall_s"] / two[0]["steps"])
            cores[size] = two[0]["cpu_per_wall"]
    report = {"benchmark": "sph_scaling", "date": time.strftime("%Y-%m-%d %H:%M"), "machine": platform.node(),
              "cpu_count": os.cpu_count(), "scene": str(SCENE.relative_to(REPO)),
              "steps": args.steps, "warmup": args.warmup,
              "note": ("OpenMP engine: the '2-rank' speed-up is the 2-thread speed-up at equal size. Memory per "
                       "particle counts liquid + wall particles; peak includes the Python builder's temporaries."),
              "two_thread_speedup": speedups,
              # < ~1.5: the 2-thread case got about one core (others' jobs took the second), so its
              # speed-up says nothing about the engine
              "two_thread_cpu_per_wall": cores, "load_average_1min_end": os.getloadavg()[0], "cases": rows}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1))
    plot(rows, args.out.with_suffix(".png"))
    print(f"[scaling] 2-thread speed-up: {speedups}; cores the 2-thread cases got (cpu/wall): {cores}")
    print(f"[scaling] wrote {args.out} and {args.out.with_suffix('.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
