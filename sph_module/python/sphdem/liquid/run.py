"""Runs a scene: builds the simulation, advances it with progress output, writes the HDF5 result."""
from __future__ import annotations

import sys
import time as wallclock
from pathlib import Path

from sphdem import _core
from sphdem.liquid import checkpoint
from sphdem.liquid.build import make_simulation
from sphdem.liquid.output import ResultFile
from sphdem.liquid.wall_motion import RotatingWalls


class RunResult(dict):
    """Summary of a finished run: status, steps, wall_time_s, us_per_particle_step, output path, ..."""


def _progress(sim, end, n_liquid, start, stream):
    d = sim.diagnostics()
    elapsed = wallclock.perf_counter() - start
    frac = min(sim.time / end, 1.0)
    eta = elapsed * (1 - frac) / frac if frac > 0 else float("nan")
    print(f"[sphdem] t = {sim.time:.4g}/{end:.4g} s ({100 * frac:4.1f} %)  step {sim.step_count}  "
          f"dt {d['dt']:.3g} s ({d['dt_bound'].split(' (')[0]})  vmax {d['max_speed']:.3g} m/s  "
          f"max|rho/rho0-1| {100 * d['max_density_error']:.2f} %  ETA {eta:.0f} s", file=stream, flush=True)


def run_scene(scene: dict, output: str | Path | None = None, quiet: bool = False, stream=sys.stdout,
              restart: bool = False, stop_at: float | None = None) -> RunResult:
    """Runs a validated scene to its end time. Returns a RunResult; on an instability the HDF5 file keeps
    everything written so far plus /last_good, and the result's status is 'unstable'.

    With output.checkpoint_interval > 0 a checkpoint is written at that interval (sphdem/liquid/checkpoint.py);
    restart=True continues from it. stop_at [s] ends the run early, as an interruption would (tests)."""
    out_cfg = scene["output"]
    path = Path(output or out_cfg["file"] or f"{scene['name']}.h5")
    path.parent.mkdir(parents=True, exist_ok=True)
    ckpt_dt = out_cfg["checkpoint_interval"]
    ckpt_path = Path(out_cfg["checkpoint_file"]) if out_cfg["checkpoint_file"] else checkpoint.default_path(path)
    series_dt, snap_dt = out_cfg["series_interval"], out_cfg["snapshot_interval"]
    if restart:
        sim, particles, counters = checkpoint.read(ckpt_path, scene)
        result_file = ResultFile(path, scene, particles, sim, resume=counters)
        next_series, next_snap, next_ckpt = counters["next_series"], counters["next_snap"], counters["next_ckpt"]
        if not quiet:
            print(f"[sphdem] restarting from {ckpt_path} at t = {sim.time:.6g} s, step {sim.step_count}",
                  file=stream, flush=True)
    else:
        sim, particles = make_simulation(scene)
        result_file = ResultFile(path, scene, particles, sim)
        next_series, next_snap, next_ckpt = 0.0, 0.0, ckpt_dt
    moving = RotatingWalls(scene)
    if moving:
        moving.place(sim, sim.time)
    n_liquid = int((particles["kind"] == 0).sum())
    end = scene["time"]["end"]
    max_steps = scene["time"]["max_steps"]
    start = wallclock.perf_counter()
    last_progress = start
    status, message = "completed", ""
    if not quiet:
        print(f"[sphdem] {scene['name']}: {n_liquid} liquid + {len(particles['kind']) - n_liquid} boundary "
              f"particles, h = {particles['smoothing_length']:.4g} m, end {end} s -> {path}", file=stream, flush=True)
    try:
        while True:
            # Sample at (or just past) each output time; the step itself is never shortened for output.
            if sim.time >= next_series * (1 - 1e-12):
                result_file.sample(sim.diagnostics())
                next_series += series_dt
            # snapshot_interval 0: the first snapshot here, the last after the loop.
            if (snap_dt > 0 or result_file.n_snapshots == 0) and sim.time >= next_snap * (1 - 1e-12):
                result_file.snapshot(sim)
                next_snap += snap_dt
            if ckpt_dt > 0 and sim.time >= next_ckpt * (1 - 1e-12) and sim.time < end * (1 - 1e-12):
                next_ckpt += ckpt_dt
                result_file.f.flush()
                checkpoint.write(ckpt_path, sim, scene, particles["smoothing_length"],
                                 {"series": result_file.n_series, "snapshots": result_file.n_snapshots,
                                  "next_series": next_series, "next_snap": next_snap, "next_ckpt": next_ckpt})
            if sim.time >= end * (1 - 1e-12):
                break
            if stop_at is not None and sim.time >= stop_at:
                status, message = "stopped", f"stopped at t = {sim.time} s (stop_at)"
                break
            if sim.step_count >= max_steps:
                status, message = "stopped", f"time.max_steps = {max_steps} reached at t = {sim.time} s"
                break
            target = min(next_series, next_snap if snap_dt > 0 else end, next_ckpt if ckpt_dt > 0 else end, end)
            if moving:
                moving.advance(sim, target, max_steps - sim.step_count)
            else:
                sim.advance(target, max_steps - sim.step_count)
            now = wallclock.perf_counter()
            if not quiet and now - last_progress >= out_cfg["progress_interval"]:
                _progress(sim, end, n_liquid, start, stream)
                last_progress = now
    except _core.InstabilityError as err:
        status, message = "unstable", str(err)
        print(f"[sphdem] STOPPED: {message}", file=sys.stderr, flush=True)
    wall = wallclock.perf_counter() - start
    if status != "unstable" and (snap_dt == 0 or result_file.n_snapshots == 0 or
                                 result_file.f["snapshots"][f"{result_file.n_snapshots - 1:06d}"].attrs["time"] < sim.time):
        result_file.snapshot(sim)
    result_file.finish(status, message, wall, sim.step_count, sim)
    particle_steps = max(sim.step_count, 1) * len(particles["kind"])
    result = RunResult(status=status, message=message, steps=sim.step_count, time=sim.time, wall_time_s=wall,
                       n_liquid=n_liquid, n_particles=len(particles["kind"]), output=str(path),
                       us_per_particle_step=1e6 * wall / particle_steps,
                       us_per_liquid_particle_step=1e6 * wall / (max(sim.step_count, 1) * n_liquid),
                       neighbour_builds=sim.neighbour_builds)
    if not quiet:
        print(f"[sphdem] {status}: {sim.step_count} steps, t = {sim.time:.4g} s, wall {wall:.1f} s, "
              f"{result['us_per_liquid_particle_step']:.3f} us per liquid particle-step", file=stream, flush=True)
    return result
