"""Walls that turn on a schedule (scene key walls[k].rotation, a box_outside): each step, between its two
halves, the wall is placed at its pose at the step's end time, where the liquid's forces are evaluated
(rotated about its axis by the schedule's angle: the mixer's BladeSchedule), with its rigid velocity
omega x (x - centre), which the wall contact sees. Walls that slide along themselves (walls[k].velocity)
need no driver: their pose does not change."""
from __future__ import annotations

import math

import numpy as np

from sphdem.liquid.wall_dummies import place_wall
from sphdem.scene.rotation_schedule import BladeSchedule


def rotation_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues: the rotation by `angle` [rad] about the unit `axis`."""
    a = np.asarray(axis, float)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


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
        self.walls.append((index, primitive, np.array(primitive.point, float), np.array(primitive.axes, float),
                           np.array(pivot, float), np.array(axis, float), schedule, float(angle0)))

    def __bool__(self) -> bool:
        return bool(self.walls)

    def place(self, sim, t: float) -> None:
        """Every wall at its pose and rigid velocity at time t [s]."""
        for index, w, centre0, axes0, pivot, axis, schedule, angle0 in self.walls:
            turn = rotation_matrix(axis, schedule.angle(t) - angle0)
            w.point = pivot + turn @ (centre0 - pivot)
            w.axes = turn @ axes0
            w.rotation_centre = pivot
            w.angular_velocity = axis * schedule.angular_velocity(t)
            place_wall(sim, index, w)

    def advance(self, sim, end_time: float, max_steps: int) -> None:
        """sim.advance one step at a time, the walls placed at each step's end time between its halves."""
        taken = 0
        while sim.time < end_time * (1 - 1e-12) and taken < max_steps:
            t_new = sim.time + sim.dt  # the step about to be taken ends here
            sim.begin_step()
            self.place(sim, t_new)
            sim.end_step()
            taken += 1
