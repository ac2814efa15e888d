"""The liquid behind `fix ID group sphdem/coupling scene FILE out FILE`: built on MPI rank 0 when the fix
is created, stepped by the fix every DEM step (sphdem.coupling.coupled_liquid), closed by the front end.

The spheres arrive in ascending atom-ID order: for a mixer scene the IDs are the packing's order, so
the species of /mixer/solid_species line up.

With dem.walls_to_liquid the script's `fix mesh/surface` meshes become mesh walls of the liquid (after the
scene's own walls), so the liquid is built at the first run's set-up, when the fix hands them over, and
each mesh then goes where LIGGGHTS moves it (sphdem.coupling.followed_walls)."""
from __future__ import annotations

import math
import time

import numpy as np

from sphdem import scene as scene_mod
from sphdem.coupling.coupled_liquid import CoupledLiquid, log
from sphdem.coupling.dem_walls import with_dem_walls
from sphdem.coupling.followed_walls import FollowedWalls
from sphdem.scene_drivers import scene_drivers
from sphdem.scene.mixer_geometry import MixerGeometry
from sphdem.scene.rotation_schedule import BladeSchedule

OVERLAP_SAMPLE_INTERVAL = 0.05  # [s] of simulated time between overlap samples (mixer scenes), at most


def largest_overlap(bodies: np.ndarray, geo: MixerGeometry | None, blade_angle: float | None = None) -> float:
    """Largest overlap [m] of a sphere with another sphere and, in a mixer, with the floor, the lid, the
    vessel and (at blade_angle [rad]) the blade plates, whose DEM surface is the plate's mid-plane (the
    mesh LIGGGHTS sees, the facets YADE sees): every contact YADE's max_overlap counts."""
    from scipy.spatial import cKDTree
    x, r = bodies[:, 0:3], bodies[:, 6]
    depth = 0.0
    pairs = cKDTree(x).query_pairs(2 * float(r.max()), output_type="ndarray")
    if len(pairs):
        d = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
        depth = max(depth, float(np.max(r[pairs[:, 0]] + r[pairs[:, 1]] - d)))
    if geo is not None:
        depth = max(depth, float(np.max(r - (x[:, 2] - geo.floor_z))))
        depth = max(depth, float(np.max(r - (geo.floor_z + geo.vessel_height - x[:, 2]))))
        rho = np.hypot(x[:, 0] - geo.axis_center[0], x[:, 1] - geo.axis_center[1])
        depth = max(depth, float(np.max(rho + r - geo.vessel_radius)))
        if blade_angle is not None:
            depth = max(depth, float(np.max(r - geo.distance_to_blades(x, blade_angle, mid_plane=True))))
    return depth


def refuse_checkpoints(scene: dict, restart: bool = False) -> None:
    """Coupled checkpoints are built for YADE only: LIGGGHTS' write_restart / read_restart would have to
    bring back the moving blade mesh and the fix's liquid at the same step, which nothing here does or
    tests. A scene that asks for them is refused, not silently run without."""
    if restart or scene["output"]["checkpoint_interval"]:
        raise scene_mod.SceneError("coupled checkpoints and --restart need the YADE backend (--dem yade): "
                                   "with LIGGGHTS set output.checkpoint_interval = 0")


class LiquidOfFix:
    """One fix's liquid; `exchange` is what the fix calls."""

    def __init__(self, fix_id: str, args: list[str]):
        if len(args) % 2:
            raise ValueError(f"fix {fix_id} sphdem/coupling: arguments must be key value pairs, got {args}")
        opts = dict(zip(args[0::2], args[1::2]))
        unknown = set(opts) - {"scene", "out"}
        if unknown or "scene" not in opts or "out" not in opts:
            raise ValueError(f"fix {fix_id} sphdem/coupling: needs `scene FILE out FILE` (got {sorted(opts)})")
        self.fix_id = fix_id
        self.scene = scene_mod.load(opts["scene"])
        refuse_checkpoints(self.scene)
        self.out = opts["out"]
        self.wants_dem_meshes = self.scene["dem"]["walls_to_liquid"]  # read by the fix (bind_liggghts.cpp)
        self.followed: FollowedWalls | None = None
        self.liquid: CoupledLiquid | None = None
        if not self.wants_dem_meshes:
            self.liquid = CoupledLiquid(self.scene, self.out, "liggghts", drivers=scene_drivers(self.scene))
        self.geo = MixerGeometry.from_scene(self.scene["mixer"]) if self.scene["mixer"] is not None else None
        self.schedule = BladeSchedule.from_scene(self.scene["mixer"]) if self.geo is not None else None
        self.max_overlap = 0.0
        self.diagnostics_s = 0.0  # [s] spent sampling the overlap: a diagnostic, not the liquid's cost
        self.overlap_interval = min(OVERLAP_SAMPLE_INTERVAL, self.scene["time"]["end"] / 20)
        self.next_overlap = 0.0
        self.started = False

    def receive_dem_meshes(self, meshes: list[dict]) -> None:
        """The fix's meshes ({"fix_id", "moving", "corners" (n, 3, 3) [m]}) at the first run's set-up: the
        liquid is built with them as walls."""
        from sphdem.liquid.build import wall_primitive  # the engine's module
        rows = [k for k, m in enumerate(meshes) if len(m["corners"])]  # the fix reports every mesh's pose
        groups = [{"name": meshes[k]["fix_id"], "corners": meshes[k]["corners"]} for k in rows]
        first = len(self.scene["walls"])
        self.scene, _ = with_dem_walls(self.scene, groups, "the LIGGGHTS script has no fix mesh/surface")
        moving = [m["fix_id"] for m in meshes if m["moving"]]
        walls = [(first + k, wall_primitive(self.scene["walls"][first + k]), g["name"]) for k, g in enumerate(groups)]
        self.followed = FollowedWalls(walls, rows)
        log(f"fix {self.fix_id} sphdem/coupling: walls from LIGGGHTS: "
            + ", ".join(f"{g['name']} ({len(g['corners'])} triangles{', moving' if g['name'] in moving else ''})"
                        for g in groups))
        self.liquid = CoupledLiquid(self.scene, self.out, "liggghts",
                                    drivers=scene_drivers(self.scene) + [self.followed])

    @property
    def step_entry(self):
        """The C entry through which the fix takes the steps until Python is due (bind_liggghts.cpp reads it
        after every exchange; None: every step comes here)."""
        return self.liquid.step_entry if self.liquid is not None else None

    def raise_step_loop_error(self) -> None:
        self.liquid.raise_step_loop_error()

    def sync(self) -> None:
        """The liquid's state as the fix's C++ steps left it (before anything reads it)."""
        if self.liquid is not None:
            self.liquid.sync_step_loop()

    def exchange(self, rows: np.ndarray, advance: bool, dt: float, mesh_poses: np.ndarray) -> np.ndarray:
        """rows (n, 10): x y z vx vy vz radius and the DEM's own force on the atom this step [SI];
        mesh_poses (k, 14): the meshes' poses at the end of this step (walls_to_liquid). Between two visits
        here the fix takes the steps in C++ (step_entry), up to the next one with something to do in Python."""
        self.sync()
        forces = self._exchange(rows, advance, dt, mesh_poses)
        if self.followed is None:
            self.liquid.arm_step_loop(self.next_overlap if self.geo is not None else math.inf)
        return forces

    def _exchange(self, rows: np.ndarray, advance: bool, dt: float, mesh_poses: np.ndarray) -> np.ndarray:
        bodies, dem_forces = rows[:, :7], rows[:, 7:10]
        if self.followed is not None:
            self.followed.report(mesh_poses, self.liquid.sim.time + (dt if advance and self.started else 0.0))
        if not self.started:
            self.started = True
            return self.liquid.start(bodies, dem_forces)
        if not advance:  # a new `run` command: same state, same forces
            if len(self.liquid.forces) != len(bodies):
                raise ValueError(f"fix {self.fix_id} sphdem/coupling: the group has {len(bodies)} atoms now, "
                                 f"{len(self.liquid.forces)} when the liquid started; atoms may not be added or "
                                 "removed between runs of a coupled script")
            return self.liquid.forces
        forces = self.liquid.step(bodies, dt, dem_forces)
        t = self.liquid.sim.time
        if self.geo is not None and t >= self.next_overlap:
            start = time.perf_counter()
            self.max_overlap = max(self.max_overlap, largest_overlap(self.liquid.bodies, self.geo,
                                                                     self.schedule.angle(t)))
            self.next_overlap = t + self.overlap_interval
            self.diagnostics_s += time.perf_counter() - start
        return forces


LIQUIDS: dict[str, LiquidOfFix] = {}


def factory(fix_id: str, args: list[str]):
    if fix_id in LIQUIDS:
        raise ValueError(f"fix {fix_id} sphdem/coupling: defined twice in one run")
    liquid = LiquidOfFix(fix_id, args)
    LIQUIDS[fix_id] = liquid
    log(f"fix {fix_id} sphdem/coupling: liquid of {liquid.scene['name'] or 'scene'} -> {liquid.out}")
    return liquid
