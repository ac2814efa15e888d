"""Fluid side of a YADE-coupled run (MPI rank 1; YADE is rank 0). Started by `python3 -m sphdem coupled`.

Per DEM step of length dt (the DEM's step; the liquid sub-cycles when its own stable step is shorter):

    begin_step   liquid kick + drift to t + dt
    receive      sphere states at t + dt from YADE (positions, velocities, radii)
    end_step     liquid rates at t + dt with those spheres (eq 15 density, eq 6 + eq 7 x lambda forces), kick
    send         the equal and opposite forces on the spheres, which YADE applies in the same step

Both sides thus use forces evaluated at the same instant, and momentum is exchanged exactly.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time as wallclock
from pathlib import Path

import numpy as np

from sphdem import _core, scene as scene_mod
from sphdem.build import make_simulation
from sphdem.cli import overrides_from
from sphdem.coupling_setup import make_coupling
from sphdem.mixer.fluid_side import MixerFluidSide, blade_walls
from sphdem.output import ResultFile, append_row
from sphdem.reach import cell_width, write_occupancy
from sphdem.solids import sphere_list
from sphdem.yade._yade_peer import FoamCouplingPeer


def log(msg: str) -> None:
    print(f"[sphdem-fluid] {msg}", file=sys.stderr, flush=True)


class CoupledRecorder:
    """Sphere states and coupling forces at every series sample, next to the liquid's HDF5 series."""

    def __init__(self, result_file: ResultFile, n_spheres: int, max_tracked: int = 100):
        self.f = result_file.f
        self.n = min(n_spheres, max_tracked)  # the first spheres of the list are tracked
        g = self.f.create_group("coupled")
        g.attrs["tracked_spheres"] = self.n
        g.create_dataset("time", shape=(0,), maxshape=(None,), dtype="f8")
        for name in ("sphere_position", "sphere_velocity", "sphere_force"):
            g.create_dataset(name, shape=(0, self.n, 3), maxshape=(None, self.n, 3), dtype="f8")
        g.create_dataset("total_force_on_spheres", shape=(0, 3), maxshape=(None, 3), dtype="f8")

    def sample(self, t: float, bodies: np.ndarray, forces: np.ndarray) -> None:
        g = self.f["coupled"]
        append_row(g["time"], t)
        # With a reach-limited list the exchanged spheres change; rows past the list are NaN.
        m = min(self.n, len(bodies))
        for name, data in (("sphere_position", bodies[:m, 0:3]), ("sphere_velocity", bodies[:m, 3:6]),
                           ("sphere_force", forces[:m])):
            row = np.full((self.n, 3), np.nan)
            row[:m] = data
            append_row(g[name], row)
        append_row(g["total_force_on_spheres"], forces.sum(axis=0))


def run(scene: dict, out_path: str, silence_timeout: float) -> int:
    mixer = scene["mixer"] is not None
    sim, particles = make_simulation(scene, blade_walls(scene) if mixer else ())
    coupling, values = make_coupling(scene, sim)
    log(f"{int((particles['kind'] == 0).sum())} liquid particles; k_visc = {values['viscous_multiplier']} "
        f"({values['viscous_multiplier_source']}), C = {values['darcy_constant']} m^2 ({values['darcy_constant_source']})")
    peer = FoamCouplingPeer(silence_timeout_s=silence_timeout)
    result_file = ResultFile(out_path, scene, particles, sim)
    result_file.f.attrs["coupling"] = str(values)
    side = MixerFluidSide(scene, sim, result_file, len(scene["walls"])) if mixer else None

    bodies = peer.receive_bodies()
    if bodies is None:
        raise RuntimeError("YADE terminated before the first exchange")
    coupling.set_spheres(bodies[:, 0:3], bodies[:, 3:6], bodies[:, 9])
    sim.refresh_rates()
    recorder = CoupledRecorder(result_file, len(bodies))
    reach_steps = scene["coupling"]["reach_update_steps"]
    reach_file = Path(str(out_path) + ".reach.npz")
    reach_file.unlink(missing_ok=True)  # a previous run's reach must not steer this one
    max_radius = float(np.max(sphere_list(scene)[1]))
    exchanged_total = 0
    # Sub-steps keep the automatic safety margin C / 0.3, and at least 10 % below the limit: the limit is
    # taken once per DEM step and may fall during its sub-steps (at C = 0.3 they would sit on it).
    courant_ratio = min(scene["time"]["courant"] / 0.3, 0.9)

    def send(bodies):
        forces = np.asarray(coupling.sphere_forces)
        peer.send_forces(np.hstack([forces, np.zeros_like(forces)]))  # torque ignored, as in the paper
        return forces

    forces = send(bodies)
    # Sending the DEM's own step as the fluid dt makes YADE exchange every DEM step (interval 1).
    dem_dt = peer.exchange_time_step(scene["dem"]["dt"])
    series_dt, snap_dt = scene["output"]["series_interval"], scene["output"]["snapshot_interval"]
    next_series, next_snap = 0.0, 0.0
    start, last_progress, status, message, substeps_total = wallclock.perf_counter(), 0.0, "completed", "", 0
    try:
        while True:
            if sim.time >= next_series * (1 - 1e-12):
                result_file.sample(sim.diagnostics())
                recorder.sample(sim.time, bodies, forces)
                next_series += series_dt
            if side:
                side.maybe_record(sim.time, bodies, sim)
            if snap_dt > 0 and sim.time >= next_snap * (1 - 1e-12):
                result_file.snapshot(sim)
                next_snap += snap_dt
            limit = sim.stable_limit()[0] * courant_ratio
            n_sub = max(1, math.ceil(dem_dt / limit * (1 - 1e-12)))
            tau = dem_dt / n_sub
            for _ in range(n_sub - 1):  # spheres move kinematically during the liquid's sub-steps
                sim.set_time_step(tau)
                t_new = sim.time + tau
                sim.begin_step()
                if side:
                    side.move_blades(sim, t_new)
                bodies[:, 0:3] += tau * bodies[:, 3:6]
                coupling.set_spheres(bodies[:, 0:3], bodies[:, 3:6], bodies[:, 9])
                sim.end_step()
            sim.set_time_step(tau)
            t_new = sim.time + tau
            sim.begin_step()
            if side:
                side.move_blades(sim, t_new)
            new_bodies = peer.receive_bodies()
            if new_bodies is None:  # YADE ended: finish the begun step with the last sphere states
                sim.end_step()
                break
            bodies = new_bodies
            coupling.set_spheres(bodies[:, 0:3], bodies[:, 3:6], bodies[:, 9])
            sim.end_step()
            forces = send(bodies)
            dem_dt = peer.exchange_time_step(dem_dt)
            substeps_total += n_sub
            exchanged_total += len(bodies)
            if reach_steps and sim.step_count % reach_steps == 0:
                liquid = np.asarray(sim.position)[np.asarray(sim.kind) == 0]
                width = cell_width(sim.config.fluid.smoothing_length, max_radius,
                                   2 * sim.diagnostics()["max_speed"] + 1e-3, reach_steps, dem_dt)
                write_occupancy(reach_file, liquid, width)
            now = wallclock.perf_counter()
            if now - last_progress > scene["output"]["progress_interval"]:
                d = sim.diagnostics()
                log(f"t = {sim.time:.4g}/{scene['time']['end']:.4g} s, DEM dt {dem_dt:.3g} s x {n_sub} liquid "
                    f"sub-step(s), vmax {d['max_speed']:.3g} m/s, {len(bodies)} coupled spheres"
                    + (f", mixing index {side.last_index:.3f}" if side else ""))
                last_progress = now
    except _core.InstabilityError as err:
        status, message = "unstable", str(err)
        log(f"STOPPED: {message}")
    wall = wallclock.perf_counter() - start
    result_file.snapshot(sim)
    if side and status == "completed":
        side.maybe_record(sim.time, bodies, sim, force=True)
    stats = peer.stats()
    result_file.f.attrs["exchange_stats"] = stats["summary"]
    result_file.f.attrs["mean_exchanged_spheres"] = exchanged_total / max(1, stats["exchanges"] - 1)
    result_file.f.attrs["stage_seconds"] = str(sim.stage_seconds())
    result_file.finish(status, message, wall, sim.step_count, sim)
    reach_file.unlink(missing_ok=True)
    if status == "unstable":  # output is safe on disk; now stop YADE too, which waits in its exchange
        peer.abort(f"fluid side unstable: {message}", 3)
    log(f"{status}: t = {sim.time:.4g} s, {sim.step_count} liquid steps ({substeps_total} in coupled steps), "
        f"wall {wall:.1f} s; exchange {stats['us_per_body_exchange']:.2f} us per body")
    return 0 if status == "completed" else 3


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene")
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--out", required=True)
    ap.add_argument("--silence-timeout", type=float, default=60.0,
                    help="longest wait for YADE between exchanges [s] before stopping with an error")
    args = ap.parse_args(argv)
    scene = scene_mod.load(args.scene, overrides_from(args.set))
    return run(scene, args.out, args.silence_timeout)


if __name__ == "__main__":
    sys.exit(main())
