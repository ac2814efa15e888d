"""Walls that turn on a schedule (scene key walls[k].rotation, a box_outside): each step, between its two
halves, the wall is placed at its pose at the step's end time, where the liquid's forces are evaluated
(rotated about its axis by the schedule's angle: the mixer's BladeSchedule), with its rigid velocity
omega x (x - centre), which the wall contact sees. Walls that slide along themselves (walls[k].velocity)
need no driver: their pose does not change."""
from __future__ import annotations

import math

import numpy as np

from sphdem.liquid.wall_dummies import has_dummies, place_wall
from sphdem.scene.rotation_schedule import BladeSchedule


def rotation_matrix(axis, angle: float) -> np.ndarray:
    """Rodrigues: the rotation by `angle` [rad] about the unit `axis`, written out (one small array per
    call: it is built for every turning wall in every liquid step)."""
    x, y, z = (float(a) for a in axis)
    c, s = math.cos(angle), math.sin(angle)
    t = 1.0 - c
    return np.array([[c + t * x * x, t * x * y - s * z, t * x * z + s * y],
                     [t * x * y + s * z, c + t * y * y, t * y * z - s * x],
                     [t * x * z - s * y, t * y * z + s * x, c + t * z * z]])


class RotatingWalls:
    """Box walls that turn rigidly about an axis on a schedule: each has its pose at the schedule's angle
    `angle0` (centre, axes) and is turned from there by angle(t) - angle0 about the axis through `pivot`.
    Built from a scene's walls[k].rotation entries, or (about_axis) for walls made elsewhere: the mixer's
    blades are one use of it."""

    def __init__(self, scene: dict | None = None):
        self.walls = []
        if scene is None:
            return
        from sphdem.liquid.build import wall_primitive  # the engine's module, loaded only where walls move
        for index, wall in enumerate(scene["walls"]):
            if "rotation" in wall:
                r = wall["rotation"]
                schedule = BladeSchedule(r["omega"], r["ramp_time"], r["start_time"], r["stop_time"])
                self._add(index, wall_primitive(wall), r["centre"], r["axis"], schedule, 0.0)

    @classmethod
    def about_axis(cls, indexed_walls, pivot, axis, schedule: BladeSchedule, angle0: float) -> "RotatingWalls":
        """(engine index, WallPrimitive at the schedule's angle angle0 [rad]) pairs, all turning together."""
        out = cls()
        for index, primitive in indexed_walls:
            out._add(index, primitive, pivot, axis, schedule, angle0)
        return out

    def _add(self, index, primitive, pivot, axis, schedule, angle0) -> None:
        pivot = np.array(pivot, float)
        primitive.rotation_centre = pivot  # fixed: set once, not every step
        axis = np.array(axis, float)
        shared = (id(schedule), tuple(axis), float(angle0))  # walls with one rotation and angular velocity
        self.walls.append((index, primitive, np.array(primitive.point, float) - pivot,
                           np.array(primitive.axes, float), pivot, axis, schedule, float(angle0), shared))

    def __bool__(self) -> bool:
        return bool(self.walls)

    def place(self, sim, t: float) -> None:
        """Every wall at its pose and rigid velocity at time t [s]. Walls that turn together (the mixer's
        blades: one axis, schedule and start angle) share one rotation per call."""
        turns = {}
        for index, w, arm0, axes0, pivot, axis, schedule, angle0, key in self.walls:
            if key not in turns:
                turns[key] = (rotation_matrix(axis, schedule.angle(t) - angle0), axis * schedule.angular_velocity(t))
            turn, omega = turns[key]
            w.point = pivot + turn @ arm0
            w.axes = turn @ axes0
            w.angular_velocity = omega
            place_wall(sim, index, w)

    def turning_walls(self, sim) -> list | None:
        """(index, primitive, arm (its centre less the pivot at angle0), axes at angle0, pivot, axis,
        schedule, angle0) per wall, for the C++ per-step path
        (sphdem._core.CoupledStepper.add_turning_wall); None when a wall carries dummy particles (they move
        with it here, in Python: sphdem.liquid.wall_dummies)."""
        if any(has_dummies(sim, index) for index, *_ in self.walls):
            return None
        return [(index, w, arm0, axes0, pivot, axis, schedule, angle0)
                for index, w, arm0, axes0, pivot, axis, schedule, angle0, _ in self.walls]

    def advance(self, sim, end_time: float, max_steps: int) -> None:
        """sim.advance one step at a time, the walls placed at each step's end time between its halves."""
        taken = 0
        while sim.time < end_time * (1 - 1e-12) and taken < max_steps:
            t_new = sim.time + sim.dt  # the step about to be taken ends here
            sim.begin_step()
            self.place(sim, t_new)
            sim.end_step()
            taken += 1
