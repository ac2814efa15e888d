"""The mixer on the liquid's side of a coupled run: blade walls that follow the schedule, and the /mixer
group of the result file (frames of every solid and liquid particle, the blade angle, and the mixing
indices computed as the run goes, so a long run can be watched).

HDF5 layout, group /mixer:
  attrs    vessel_radius, vessel_height [m], axis_center [x, y] m, floor_z [m], solid_diameter [m],
           rve_size [m], liquid_particle_volume [m^3], blade_count
  time (F,) [s], blade_angle (F,) [rad], solid_position (F, N, 3) float32 [m], solid_species (N,) int8,
  solid_radius (N,) float32 [m], solid_velocity (F, N, 3) float32 [m/s], liquid_position (F, L, 3)
  float32 [m], liquid_velocity (F, L, 3) float32 [m/s], mixing_index (F,) (eq 25,
  1 = segregated), lacey_index (F,) (1 = mixed);
  the coupling in the bed, percentiles 10 / 50 / 90 over the solids within the liquid's reach (NaN when
  none): sphere_solid_fraction (F, 3) Phi_s of the drag law, drag_ratio (F, 3) K dt / M of the plain drag
  (the DEM step's relaxation factor handles any value), lambda_equivalent (F, 3) F_hat(Phi_s) over its
  Stokes term (eq 19's lambda in the default law's terms); liquid_solid_fraction (F, 3) eq 20's Phi over
  the liquid particles
"""
from __future__ import annotations

import math

import numpy as np

from sphdem import _core
from sphdem.analysis.mixing import local_average_index
from sphdem.coupling.drivers import Driver
from sphdem.scene.mixer_geometry import MixerGeometry
from sphdem.scene.rotation_schedule import BladeSchedule
from sphdem.scene.mixer_section import read_packing
from sphdem.liquid.output import append_row
from sphdem.liquid.wall_motion import RotatingWalls


COUPLING_STATS = ("sphere_solid_fraction", "drag_ratio", "lambda_equivalent", "liquid_solid_fraction")
# The vertical force budget by height: BUDGET_BINS equal layers from the floor to the top of the bed
# (highest solid centre + d) at each frame, per layer [height of its middle [m], solids, liquid particles,
# sum of the liquid's vertical force on its solids / sum of their weight] (1: the liquid carries them).
BUDGET_BINS = 8


def blade_walls(scene: dict) -> list:
    """The blades as box walls of the liquid at the initial angle (appended after the scene's walls)."""
    geo = MixerGeometry.from_scene(scene["mixer"])
    walls = []
    for k, (centre, axes, half) in enumerate(geo.blade_frames(math.radians(scene["mixer"]["initial_angle_deg"]))):
        w = _core.WallPrimitive()
        w.shape = _core.WallPrimitive.Shape.box_outside
        w.point, w.axes, w.half_size = centre, axes, half
        w.rotation_centre = geo.axis_point
        w.name = f"blade{k}"
        walls.append(w)
    return walls


class MixerFluidSide(Driver):
    """The mixer as a driver of the coupled liquid (sphdem/coupling/drivers.py): its blades are extra walls
    turned on the blade schedule, and it records the /mixer frames at mixer.record_interval."""

    def __init__(self, scene: dict):
        self.scene = scene
        self.m = scene["mixer"]
        self.geo = MixerGeometry.from_scene(self.m)
        self.schedule = BladeSchedule.from_scene(self.m)
        # mixer.blades_from_dem: the blades are the DEM's mesh, placed by sphdem.coupling.followed_walls.
        self.walls = [] if self.m["blades_from_dem"] else blade_walls(scene)
        bed = read_packing(scene["solids"]["packing_file"])
        self.bed_radii = bed["radii"]
        self.species = bed["species"].astype(np.int8)
        self.rve = self.m["rve_size"]
        self.grid_origin = self.geo.axis_point - np.array([self.geo.vessel_radius, self.geo.vessel_radius, 0.0])
        self.next_frame = 0.0
        self.last_index = float("nan")
        self.rotor = self.group = None

    def extra_walls(self) -> list:
        return self.walls

    def attach(self, sim, result_file, first_wall: int, resume: bool) -> None:
        """`resume`: the result file already holds the /mixer group (a restarted run appends to it)."""
        self.rotor = RotatingWalls.about_axis([(first_wall + k, w) for k, w in enumerate(self.walls)],
                                              self.geo.axis_point, [0.0, 0.0, 1.0], self.schedule,
                                              self.schedule.initial_angle)
        liquid = np.asarray(sim.kind) == 0
        self.n_liquid = int(liquid.sum())
        if resume:
            self.group = result_file.f["mixer"]
            return
        fluid = self.scene["liquid"]
        g = result_file.f.create_group("mixer")
        g.attrs.update({"vessel_radius": self.geo.vessel_radius, "vessel_height": self.geo.vessel_height,
                        "axis_center": list(self.geo.axis_center), "floor_z": self.geo.floor_z,
                        "solid_diameter": self.m["solid_diameter"], "rve_size": self.rve,
                        "liquid_particle_volume": float(np.asarray(sim.mass)[liquid][0]) / fluid["rest_density"],
                        "blade_count": self.geo.blade_count})
        n = len(self.species)
        g.create_dataset("solid_species", data=self.species)
        g.create_dataset("solid_radius", data=self.bed_radii.astype(np.float32))
        for name in ("time", "blade_angle", "mixing_index", "lacey_index"):
            g.create_dataset(name, shape=(0,), maxshape=(None,), dtype="f8")
        for name in COUPLING_STATS:
            g.create_dataset(name, shape=(0, 3), maxshape=(None, 3), dtype="f8")
        g.create_dataset("force_budget", shape=(0, BUDGET_BINS, 4), maxshape=(None, BUDGET_BINS, 4), dtype="f8")
        g.create_dataset("solid_position", shape=(0, n, 3), maxshape=(None, n, 3), dtype="f4",
                         chunks=(1, n, 3), compression="gzip", compression_opts=1)
        g.create_dataset("solid_velocity", shape=(0, n, 3), maxshape=(None, n, 3), dtype="f4",
                         chunks=(1, n, 3), compression="gzip", compression_opts=1)
        for name in ("liquid_position", "liquid_velocity"):
            g.create_dataset(name, shape=(0, self.n_liquid, 3), maxshape=(None, self.n_liquid, 3),
                             dtype="f4", chunks=(1, max(1, self.n_liquid), 3))
        self.group = g

    def move(self, sim, t: float) -> None:
        """Blade walls at time t [s]: pose at schedule.angle(t), rigid velocity omega(t) about the axis
        (rotating walls, sphdem.liquid.wall_motion, as any scene's turning box)."""
        self.rotor.place(sim, t)

    def turning_walls(self, sim) -> list | None:
        return self.rotor.turning_walls(sim)

    def record_threshold(self) -> float:
        return self.next_frame * (1 - 1e-12) - 1e-15  # record()'s own test

    def rows(self) -> dict:
        return {"mixer": self.group["time"].shape[0]}

    def state(self) -> dict:
        return {"next_frame": self.next_frame, "last_index": self.last_index}

    def restore(self, state: dict) -> None:
        self.next_frame, self.last_index = state["next_frame"], state["last_index"]

    def progress(self) -> str:
        return f"mixing index {self.last_index:.3f}"

    def record(self, t: float, bodies: np.ndarray, sim, force: bool = False, coupling_stats=None) -> None:
        """A frame when the record interval has passed (or `force`: the final state). `coupling_stats`: a
        callable returning {name: values} for COUPLING_STATS (CoupledLiquid.coupling_stats)."""
        if not force and t < self.next_frame * (1 - 1e-12) - 1e-15:
            return
        self.next_frame += self.m["record_interval"]
        if len(bodies) != self.m["solid_count"]:  # a reach-limited exchange must hand every solid here
            raise RuntimeError(f"mixer frame at t = {t:.6g} s: the DEM handed {len(bodies)} of the "
                               f"{self.m['solid_count']} solids (yade_scripts/mixer_scene.py exchanges all of "
                               "them around each frame time)")
        solids = bodies[:, 0:3]
        is_liquid = np.asarray(sim.kind) == 0
        liquid = np.asarray(sim.position)[is_liquid]
        try:
            idx = local_average_index(solids, self.species, self.rve, origin=self.grid_origin)
            xi, lacey = idx["xi"], idx["lacey"]
        except ValueError:  # e.g. a bed too small for the RVE: recorded as NaN, the plots say so
            xi = lacey = float("nan")
        for name, value in (("time", t), ("blade_angle", self.schedule.angle(t)), ("mixing_index", xi),
                            ("lacey_index", lacey), ("solid_position", solids.astype(np.float32)),
                            ("liquid_position", liquid.astype(np.float32)),
                            ("solid_velocity", bodies[:, 3:6].astype(np.float32)),
                            ("liquid_velocity", np.asarray(sim.velocity)[is_liquid].astype(np.float32))):
            if name in self.group:  # a result begun before the velocities were recorded has none
                append_row(self.group[name], value)
        stats = coupling_stats() if coupling_stats else {}
        for name in COUPLING_STATS:
            if name in self.group:
                values = np.asarray(stats.get(name, ()), float)
                values = values[np.isfinite(values)]
                append_row(self.group[name], np.percentile(values, [10, 50, 90]) if len(values) else np.full(3, np.nan))
        if "force_budget" in self.group:
            append_row(self.group["force_budget"], self.force_budget(solids, liquid, stats.get("budget")))
        self.last_index = xi

    def force_budget(self, solids: np.ndarray, liquid: np.ndarray, budget) -> np.ndarray:
        """(BUDGET_BINS, 4): see BUDGET_BINS. The liquid-force column is NaN without a budget from the coupling."""
        top = float(solids[:, 2].max()) + self.m["solid_diameter"] if len(solids) else self.geo.floor_z + 1.0
        edges = np.linspace(self.geo.floor_z, top, BUDGET_BINS + 1)
        out = np.full((BUDGET_BINS, 4), np.nan)
        out[:, 0] = 0.5 * (edges[1:] + edges[:-1])
        out[:, 1] = np.histogram(solids[:, 2], edges)[0]
        out[:, 2] = np.histogram(liquid[:, 2], edges)[0] if len(liquid) else 0
        if budget is not None and len(budget) == len(solids):
            layer = np.clip(np.searchsorted(edges, budget[:, 0]) - 1, 0, BUDGET_BINS - 1)
            force = np.bincount(layer, budget[:, 1], BUDGET_BINS)
            weight = np.bincount(layer, -budget[:, 2], BUDGET_BINS)
            with np.errstate(invalid="ignore", divide="ignore"):
                out[:, 3] = np.where(weight > 0, force / weight, np.nan)
        return out
