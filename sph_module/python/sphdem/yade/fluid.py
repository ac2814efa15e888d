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
import sys
from pathlib import Path

import numpy as np

from sphdem import _core, scene as scene_mod
from sphdem.coupling import checkpoint as coupled_checkpoint
from sphdem.scene import overrides_from
from sphdem.coupling.coupled_liquid import CoupledLiquid, log
from sphdem.scene_drivers import scene_drivers
from sphdem.coupling.reach import cell_width, write_occupancy
from sphdem.scene.solids import sphere_list
from sphdem.yade._yade_peer import FoamCouplingPeer


def spheres_of(bodies: np.ndarray | None) -> np.ndarray | None:
    """FoamCoupling's (n, 10) x y z vx vy vz wx wy wz radius as the liquid's (n, 7) x y z vx vy vz radius."""
    return None if bodies is None else np.column_stack([bodies[:, 0:6], bodies[:, 9]])


def run(scene: dict, out_path: str, silence_timeout: float, restart_from: str | None = None) -> int:
    peer = FoamCouplingPeer(silence_timeout_s=silence_timeout)  # MPI starts here; YADE is waiting
    drivers = []
    if scene["dem"]["walls_to_liquid"]:
        from sphdem.yade import dem_walls
        scene, moved = dem_walls.scene_with_yade_walls(scene)
        drivers.append(moved)
        log(f"walls from YADE: {', '.join(w['name'] for w in scene['walls'])}"
            + (f" ({len(moved.walls)} moved by YADE's engines)" if moved.walls else ""))
    liquid = CoupledLiquid(scene, out_path, "yade", restart_from, drivers=scene_drivers(scene) + drivers)
    sim = liquid.sim
    reach_steps = scene["coupling"]["reach_update_steps"]
    reach_file = Path(str(out_path) + ".reach.npz")
    reach_file.unlink(missing_ok=True)  # a previous run's reach must not steer this one
    scene_radii = sphere_list(scene)[1]
    max_radius = float(np.max(scene_radii)) if len(scene_radii) else 0.0  # a user's script: from its spheres

    def send(forces):
        peer.send_forces(np.hstack([forces, np.zeros_like(forces)]))  # torque ignored, as in the paper

    if restart_from:
        # YADE, loaded from its save of the same step, goes straight on with the next step's exchange.
        dem_dt = liquid.dem_dt
    else:
        bodies = spheres_of(peer.receive_bodies())
        if bodies is None:
            raise RuntimeError("YADE terminated before the first exchange")
        send(liquid.start(bodies))
        max_radius = max(max_radius, float(bodies[:, 6].max()) if len(bodies) else 0.0)
        # Sending the DEM's own step as the fluid dt makes YADE exchange every DEM step (interval 1). A
        # user's own script (`sphdem yade`) sets O.dt itself: the smallest step gives interval 1 too, and
        # YADE answers with its O.dt, which the liquid then follows.
        dem_dt = peer.exchange_time_step(scene["dem"]["dt"] or sys.float_info.min)
    status, message = "completed", ""
    try:
        while True:
            liquid.begin(dem_dt)
            bodies = spheres_of(peer.receive_bodies())
            if bodies is None:  # YADE ended
                liquid.end_without_spheres()
                break
            send(liquid.finish(bodies))
            dem_dt = peer.exchange_time_step(dem_dt)
            # YADE's step of this exchange ends at iteration `exchanges + 1`, where it saves (mixer_scene.py).
            dem_iter = liquid.exchanges + 1
            if coupled_checkpoint.due(scene, dem_iter):
                liquid.write_checkpoint(coupled_checkpoint.liquid_path(out_path, dem_iter), dem_iter)
                coupled_checkpoint.prune(out_path, "liquid")
            if reach_steps and liquid.exchanges % reach_steps == 0:  # DEM steps (the liquid may sub-step)
                positions = np.asarray(sim.position)[np.asarray(sim.kind) == 0]
                width = cell_width(sim.config.fluid.smoothing_length, max_radius,
                                   2 * sim.diagnostics()["max_speed"] + 1e-3, reach_steps, dem_dt)
                write_occupancy(reach_file, positions, width)
    except _core.InstabilityError as err:
        status, message = "unstable", str(err)
        log(f"STOPPED: {message}")
    stats = peer.stats()
    liquid.close(status, message, {"exchange_stats": stats["summary"]})
    reach_file.unlink(missing_ok=True)
    if status == "unstable":  # output is safe on disk; now stop YADE too, which waits in its exchange
        peer.abort(f"fluid side unstable: {message}", 3)
    log(f"exchange {stats['us_per_body_exchange']:.2f} us per body")
    return 0 if status == "completed" else 3


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene")
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--out", required=True)
    ap.add_argument("--silence-timeout", type=float, default=60.0,
                    help="longest wait for YADE between exchanges [s] before stopping with an error")
    ap.add_argument("--restart", default=None, help="liquid checkpoint to continue from (sphdem/coupling/checkpoint.py)")
    args = ap.parse_args(argv)
    scene = scene_mod.load(args.scene, overrides_from(args.set))
    return run(scene, args.out, args.silence_timeout, args.restart)


if __name__ == "__main__":
    sys.exit(main())
