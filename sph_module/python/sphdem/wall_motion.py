"""Walls that turn on a schedule (scene key walls[k].rotation, a box_outside): each step, between its two
halves, the wall is placed at its pose at the step's end time, where the liquid's forces are evaluated
(rotated about its axis by the schedule's angle: the mixer's BladeSchedule), with its rigid velocity
omega x (x - centre), which the wall contact sees. Walls that slide along themselves (walls[k].velocity)
need no driver: their pose does not change."""
from __future__ import annotations

import math

import numpy as np

from sphdem.mixer.schedule import BladeSchedule


def rotation_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues: the rotation by `angle` [rad] about the unit `axis`."""
    a = np.asarray(axis, float)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


class RotatingWalls:
    def __init__(self, scene: dict):
        from sphdem.build import wall_primitive  # the engine's module, loaded only where walls move
        self.walls = []
        for index, wall in enumerate(scene["walls"]):
            if "rotation" in wall:
                r = wall["rotation"]
                primitive = wall_primitive(wall)
                schedule = BladeSchedule(r["omega"], r["ramp_time"], r["start_time"], r["stop_time"])
                self.walls.append((index, primitive, np.array(primitive.point, float), np.array(r["centre"], float),
                                   np.array(r["axis"], float), schedule))

    def __bool__(self) -> bool:
        return bool(self.walls)

    def place(self, sim, t: float) -> None:
        """Every rotating wall at its pose and rigid velocity at time t [s]."""
        for index, w, centre0, pivot, axis, schedule in self.walls:
            turn = rotation_matrix(axis, schedule.angle(t))
            w.point = pivot + turn @ (centre0 - pivot)
            w.axes = turn
            w.rotation_centre = pivot
            w.angular_velocity = axis * schedule.angular_velocity(t)
            sim.set_wall(index, w)

    def advance(self, sim, end_time: float, max_steps: int) -> None:
        """sim.advance one step at a time, the walls placed at each step's end time between its halves."""
        taken = 0
        while sim.time < end_time * (1 - 1e-12) and taken < max_steps:
            t_new = sim.time + sim.dt  # the step about to be taken ends here
            sim.begin_step()
            self.place(sim, t_new)
            sim.end_step()
            taken += 1
