#!/usr/bin/env python3
"""Benchmark: the coupled mixer's step time and its split (DEM, liquid + coupling physics, exchange) with
YADE (FoamCoupling, 1 and 2 threads) and LIGGGHTS (in process, 1 and 2 MPI ranks), at about 5k and 20k
solids of 10 mm (the paper's geometry, Table 3; the liquid content of Table 4), in the same run.

Both backends start from the same settled bed (filled once by LIGGGHTS and cached in
benchmarks/results/beds/), with the blades at full speed from t = 0 (a 5 ms ramp), for a fixed stretch of
simulated time. Per case: ms per coupled step and the split as each backend measures it:
  YADE      DEM = YADE's engines without FoamCoupling; liquid = the fluid program's stages; exchange =
            FoamCoupling's time minus the liquid's (the MPI exchange and the waits)
  LIGGGHTS  DEM = the run minus our fix; liquid = inside the liquid callback; exchange = the fix's gather,
            sort and scatter
and, from the fastest LIGGGHTS case at ~20k, the wall time the paper-size run (20.2 s) would take
(target: 45 min), and for YADE the overhead (liquid + exchange) / DEM (target: <= 30 %).

    /usr/bin/python3 benchmarks/mixer_backends.py             # both sizes (~25 min with the 20k fill)
    /usr/bin/python3 benchmarks/mixer_backends.py --quick     # ~5k only, 0.01 s per case
Each size also runs LIGGGHTS on 1 rank as before issue 13 item 1 (explicit viscosity and drag, every step in
Python: BEFORE), the baseline of the same run.
Output: benchmarks/results/mixer_backends.json and .png
"""
from __future__ import annotations

import argparse
import ast
import json
import math
import os
import platform
import sys
import time
from pathlib import Path

import h5py

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO / "sph_module" / "python"))

from sphdem.mixer_experiment import prepare_packing, run_mixer  # noqa: E402
from sphdem.scene import overrides_from  # noqa: E402

SCENE = REPO / "studies" / "mixer" / "scene_paper.json"
PAPER_END = 20.2  # [s], Table 4's simulated time (scene_paper.json)


def bed_for(count: int, beds: Path) -> Path:
    packing = beds / f"bed_{count}.npz"
    prepare_packing(SCENE, {"mixer.solid_count": count}, packing, dem="liggghts", ranks=2)
    return packing


def split(out: Path, dem: str) -> dict:
    with h5py.File(out, "r") as f:
        stats = json.loads(f.attrs.get("dem_statistics", "{}"))
        stages = ast.literal_eval(str(f.attrs.get("stage_seconds", "{}")))
        liquid_steps = int(f.attrs.get("steps", 0))
        wall = float(f.attrs.get("wall_time_s", float("nan")))
        # The result's own /timings (the same parts for every backend, as the liquid's side measures them:
        # liquid, coupling, recording, Python glue, DEM + exchange + waits), kept beside the split below.
        timings = {k: float(v) for k, v in f["timings"].attrs.items()} if "timings" in f else {}
    if dem == "liggghts":
        steps = stats["steps"]
        return {"steps": steps, "ms_per_step": 1e3 * stats["wall_seconds"] / steps,
                "dem_ms": 1e3 * stats["dem_seconds"] / steps, "liquid_ms": 1e3 * stats["liquid_seconds"] / steps,
                "exchange_ms": 1e3 * stats["exchange_seconds"] / steps, "timings": timings}
    steps = stats["steps"]
    eng = stats["engine_seconds"]
    foam = sum(v for k, v in eng.items() if "Foam" in k or k == "fc")
    liquid = sum(stages.values())
    return {"steps": steps, "ms_per_step": 1e3 * stats["wall_seconds"] / steps,
            "dem_ms": 1e3 * (sum(eng.values()) - foam) / steps, "liquid_ms": 1e3 * liquid / steps,
            "exchange_ms": 1e3 * max(0.0, foam - liquid) / steps, "liquid_steps": liquid_steps,
            "fluid_wall_s": wall, "timings": timings}


# The per-step path as it was before issue 13 item 1 (2026-12-21), run in the same benchmark as the
# baseline: every coupled step in Python and the mixer's explicit viscosity and drag.
BEFORE = {"sets": ["liquid.viscosity_solver=explicit"], "env": {"SPHDEM_PYTHON_STEP": "1"}}


def run_case(dem: str, parallel: int, count: int, bed: Path, sim_time: float, work: Path, before: bool = False) -> dict:
    out = work / f"{dem}_{parallel}_{count}{'_before' if before else ''}.h5"
    sets = [f"mixer.solid_count={count}", f"mixer.packing_file={bed}", "mixer.refill=never", "mixer.start_time=0",
            "mixer.ramp_time=0.005", f"time.end={sim_time}", "mixer.record_interval=1.0",
            # The series default is time.end / 200, every 4-9 steps of these short runs: 0.5 ms per step of
            # HDF5 writes (profiled). 5 ms: about what the 2.2 s default mixer writes (11 ms).
            "output.series_interval=0.005",
            "output.progress_interval=30"]
    if dem == "yade":
        sets.append(f"dem.threads={parallel}")
    if before:
        sets += BEFORE["sets"]
    saved = {k: os.environ.get(k) for k in BEFORE["env"]}
    os.environ.update(BEFORE["env"] if before else {k: "0" for k in BEFORE["env"]})
    start = time.perf_counter()
    try:
        rc = run_mixer(SCENE, out, overrides_from(sets), timeout_s=3600, plots=False, dem=dem,
                       ranks=parallel if dem == "liggghts" else 1)
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    row = {"backend": dem, "parallel": parallel, "parallel_kind": "MPI ranks" if dem == "liggghts" else "threads",
           "solids": count, "simulated_s": sim_time, "exit": rc, "total_wall_s": time.perf_counter() - start,
           "variant": "before" if before else "now"}
    if rc == 0:
        row |= split(out, dem)
    print(json.dumps(row), flush=True)
    return row


def plot(rows: list[dict], png: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ok = [r for r in rows if r.get("exit") == 0]
    labels = [f"{r['backend']}\n{r['parallel']} {'rk' if r['backend'] == 'liggghts' else 'th'}\n{r['solids']}"
              + ("\nbefore" if r.get("variant") == "before" else "") for r in ok]
    fig, ax = plt.subplots(figsize=(1.2 * len(ok) + 2, 4))
    bottom = [0.0] * len(ok)
    for key, colour in (("dem_ms", "tab:grey"), ("liquid_ms", "tab:blue"), ("exchange_ms", "tab:orange")):
        vals = [r[key] for r in ok]
        ax.bar(labels, vals, bottom=bottom, color=colour, label=key.replace("_ms", ""))
        bottom = [b + v for b, v in zip(bottom, vals)]
    ax.set_ylabel("ms per coupled step")
    ax.set_yscale("log")
    ax.set_title("Coupled mixer step: DEM / liquid + coupling / exchange")
    ax.legend()
    fig.tight_layout()
    fig.savefig(png, dpi=120)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--sim-time", type=float, default=None, help="simulated seconds per case")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "mixer_backends.json")
    args = ap.parse_args(argv)
    counts = [4860] if args.quick else [4860, 19440]
    sim_time = args.sim_time or (0.01 if args.quick else 0.02)
    work = args.out.parent / "mixer_backends"
    beds = args.out.parent / "beds"
    work.mkdir(parents=True, exist_ok=True)
    beds.mkdir(parents=True, exist_ok=True)
    rows = []
    for count in counts:
        bed = bed_for(count, beds)
        rows.append(run_case("liggghts", 1, count, bed, sim_time, work, before=True))
        for dem, parallel in (("liggghts", 1), ("liggghts", 2), ("yade", 1), ("yade", 2)):
            rows.append(run_case(dem, parallel, count, bed, sim_time, work))
    summary = {}
    lig20 = [r for r in rows if r["backend"] == "liggghts" and r["solids"] == max(counts) and r.get("exit") == 0
             and r["variant"] == "now"]
    if lig20:
        best = min(lig20, key=lambda r: r["ms_per_step"])
        dt = sim_time / best["steps"]
        hours = best["ms_per_step"] * 1e-3 * math.ceil(PAPER_END / dt) / 3600
        summary["paper_size_liggghts"] = {"ms_per_step": best["ms_per_step"], "ranks": best["parallel"], "dt": dt,
                                          "steps": math.ceil(PAPER_END / dt), "projected_hours": hours,
                                          "target_hours": 0.75, "met": hours <= 0.75}
    for r in rows:
        if r["backend"] == "yade" and r.get("exit") == 0:
            r["overhead_over_dem"] = (r["liquid_ms"] + r["exchange_ms"]) / r["dem_ms"]
    for count in counts:
        lig = [r for r in rows if r["backend"] == "liggghts" and r["solids"] == count and r.get("exit") == 0
               and r["variant"] == "now"]
        base = [r for r in rows if r["solids"] == count and r.get("exit") == 0 and r["variant"] == "before"]
        if lig and base:
            now = [r for r in lig if r["parallel"] == 1]
            if now:
                summary[f"liggghts_speedup_over_before_{count}"] = base[0]["ms_per_step"] / now[0]["ms_per_step"]
                summary[f"liggghts_overhead_over_dem_{count}"] = {
                    "before": (base[0]["liquid_ms"] + base[0]["exchange_ms"]) / base[0]["dem_ms"],
                    "now": (now[0]["liquid_ms"] + now[0]["exchange_ms"]) / now[0]["dem_ms"], "target": 0.20}
        yade = [r for r in rows if r["backend"] == "yade" and r["solids"] == count and r.get("exit") == 0]
        if lig and yade:
            summary[f"speedup_liggghts_over_yade_{count}"] = (min(r["ms_per_step"] for r in yade)
                                                              / min(r["ms_per_step"] for r in lig))
    result = {"machine": platform.platform(), "cores": __import__("os").cpu_count(), "date": time.strftime("%Y-%m-%d"),
              "rows": rows, "summary": summary}
    args.out.write_text(json.dumps(result, indent=1))
    plot(rows, args.out.with_suffix(".png"))
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
