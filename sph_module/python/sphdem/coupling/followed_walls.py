"""Mesh walls that go where the DEM moves them (issue 15): LIGGGHTS' `fix mesh/surface` under `fix move/mesh`
(FollowedWalls, from the poses the fix reports), and YADE's facets, boxes and walls under its kinematic
engines (KinematicWalls, from the engines' parameters: a rigid velocity field v(x) = A + W x x, constant).

The DEM reports each mesh's rigid pose with every exchange (x = R p + T, p the mesh as captured at the
first run's set-up; coupling/liggghts/mesh_walls.hpp), valid at the end of the DEM step the liquid is
about to take. Between two reports the wall moves by the screw motion that takes the first pose to the
second (Chasles: a turn about one axis and a slide along it, both at constant rate), so the liquid's
sub-steps see it in between, and the contact law sees that motion's rigid velocity. A constant rotation
about a fixed axis (move/mesh rotate, rotate/variable within a step) and a translation (linear, wiggle
within a step) are screw motions: the liquid's wall is where LIGGGHTS' mesh is, with its velocity, to
round-off."""
from __future__ import annotations

import math

import numpy as np

from sphdem.coupling.drivers import Driver
from sphdem.liquid.wall_dummies import place_wall
from sphdem.liquid.wall_motion import rotation_matrix

# The rms misfit comes from moments of size^2 whose difference cancels: for a rigid motion it is round-off
# of order sqrt(1e-16) = 1e-8 of the size (measured: 1e-7 for LIGGGHTS' turning 256-triangle drum after
# 550 steps, whose nodes also carry the mover's own round-off). A mesh is taken as deforming when it
# misses its rigid fit by more than 1e-5 of its size (1 um on a 0.1 m mesh).
RIGID_MISFIT = 1e-5


def rotation_vector(rotation: np.ndarray) -> np.ndarray:
    """The axis times the angle [rad] of a rotation matrix (the inverse of Rodrigues' formula)."""
    cos_angle = min(1.0, max(-1.0, 0.5 * (np.trace(rotation) - 1.0)))
    angle = math.acos(cos_angle)
    skew = np.array([rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0], rotation[1, 0] - rotation[0, 1]])
    if angle < 1e-6:  # sin(angle) ~ angle: the skew part is 2 angle axis
        return 0.5 * skew
    if math.pi - angle < 1e-6:
        raise ValueError("a mesh turned by half a turn within one DEM step: the liquid cannot follow it")
    return angle / (2.0 * math.sin(angle)) * skew


class FollowedWalls(Driver):
    """`walls`: (engine wall index, WallPrimitive at the captured pose, DEM name) per mesh, in report
    order; `rows`: each one's row in the DEM's report (which also has meshes without triangles), default
    0, 1, ... Dummy particles behind a mesh go with it (sphdem.liquid.wall_dummies)."""

    def __init__(self, walls: list, rows: list[int] | None = None):
        self.walls = walls
        self.rows = list(range(len(walls))) if rows is None else list(rows)
        identity = [(np.eye(3), np.zeros(3))] * len(walls)
        self.before, self.after = list(identity), list(identity)  # poses at t_before, t_after
        self.t_before = self.t_after = 0.0

    def report(self, poses: np.ndarray, t: float) -> None:
        """The DEM's poses (k, 14: R row-major, T [m], rms misfit [m], size [m]) at time t [s]."""
        poses = np.asarray(poses, float).reshape(-1, 14)
        if len(poses) <= max(self.rows, default=-1):
            raise ValueError(f"the DEM reported {len(poses)} mesh poses for {len(self.walls)} mesh walls")
        poses = poses[self.rows]
        new = []
        for (index, _, name), row in zip(self.walls, poses):
            rotation, translation, misfit, size = row[:9].reshape(3, 3), row[9:12], row[12], row[13]
            if misfit > RIGID_MISFIT * max(size, 1e-300):
                raise ValueError(f"fix {name} mesh/surface deforms ({misfit:.3g} m rms off its rigid motion, mesh "
                                 f"size {size:.3g} m): the liquid follows meshes that move rigidly only")
            new.append((rotation.copy(), translation.copy()))
        if t > self.t_after:
            self.before, self.t_before = self.after, self.t_after
        else:  # the same time again (a new run's set-up, the start): no motion in between
            self.before, self.t_before = new, t
        self.after, self.t_after = new, t

    def attach(self, sim, result_file, first_wall: int, resume: bool) -> None:
        self.move(sim, sim.time)

    def move(self, sim, t: float) -> None:
        span = self.t_after - self.t_before
        s = 1.0 if span <= 0 else min(1.0, max(0.0, (t - self.t_before) / span))
        for (index, w, _), (ra, ta), (rb, tb) in zip(self.walls, self.before, self.after):
            place_on_screw(sim, index, w, Screw(rb @ ra.T, tb - rb @ ra.T @ ta), s, span, ra, ta)


def place_on_screw(sim, index: int, wall, screw: "Screw", s: float, duration: float, rotation0: np.ndarray,
                   translation0: np.ndarray) -> None:
    """The wall (x = rotation0 p + translation0 before the screw) moved by the fraction s of `screw`, which
    takes `duration` [s]: its pose, and the screw's rigid velocity for the contact law and its dummies."""
    wall.axes = screw.rotation(s) @ rotation0
    wall.point = screw.apply(s, translation0)
    wall.rotation_centre = screw.centre
    wall.velocity = screw.slide / duration if duration > 0 else np.zeros(3)
    wall.angular_velocity = screw.angle * screw.axis / duration if duration > 0 else np.zeros(3)
    place_wall(sim, index, wall)


class Screw:
    """The rigid map x -> R x + d as a turn by `angle` about `axis` through `centre` and a `slide` along
    the axis; `apply(s, x)` moves x by the fraction s of it."""

    def __init__(self, rotation: np.ndarray, translation: np.ndarray):
        turn = rotation_vector(rotation)
        self.angle = float(np.linalg.norm(turn))
        self.axis = turn / self.angle if self.angle > 1e-12 else np.array([0.0, 0.0, 1.0])
        if self.angle <= 1e-12:  # a translation
            self.angle, self.slide, self.centre = 0.0, np.asarray(translation, float), np.zeros(3)
            return
        self.slide = float(translation @ self.axis) * self.axis
        across = translation - self.slide
        # The axis passes through the point the turn alone would take to itself shifted by `across`: on the
        # chord's perpendicular bisector, |across| / 2 cot(angle / 2) from its middle.
        self.centre = 0.5 * (across + np.cross(self.axis, across) / math.tan(0.5 * self.angle))

    def rotation(self, s: float) -> np.ndarray:
        return rotation_matrix(self.axis, s * self.angle)

    def apply(self, s: float, x: np.ndarray) -> np.ndarray:
        return self.rotation(s) @ (np.asarray(x, float) - self.centre) + self.centre + s * self.slide


class KinematicWalls(Driver):
    """Walls a DEM's kinematic engines move, from the engines' parameters and the DEM's step: per step of
    dt [s] the wall turns by angular_velocity dt [rad/s] about the axis through `centre` [m] and then
    moves by velocity dt [m/s], the order in which YADE's engines and integrator move a body (a
    TranslationEngine + RotationEngine pair, a HelixEngine). That step's map is a screw, and n steps are
    the same screw n times over, so the wall is where YADE's body is after any number of steps, to
    round-off, and in between (a liquid sub-step) on the screw. `walls`: (engine wall index, WallPrimitive
    at the pose of t = 0, name, motion {"velocity", "angular_velocity", "centre", "dt"}) per wall."""

    def __init__(self, walls: list):
        self.walls = []
        for index, primitive, name, m in walls:
            turn = rotation_matrix(_unit(m["angular_velocity"]), float(np.linalg.norm(m["angular_velocity"])) * m["dt"])
            centre = np.asarray(m["centre"], float)
            step = Screw(turn, centre - turn @ centre + np.asarray(m["velocity"], float) * m["dt"])
            self.walls.append((index, primitive, step, float(m["dt"])))
        self.names = [name for _, _, name, _ in walls]
        self.result_file = None

    def attach(self, sim, result_file, first_wall: int, resume: bool) -> None:
        self.result_file = result_file
        self.move(sim, sim.time)

    def record(self, t: float, bodies, sim, force: bool = False, coupling_stats=None) -> None:
        """At the end: each moved wall's last pose (x = axes p + point, p its vertices as handed over) in the
        result file's root attribute `dem_wall_poses` (JSON {name: {time, axes, point}})."""
        if not force or self.result_file is None or not self.walls:
            return
        import json
        self.move(sim, t)
        poses = {name: {"time": t, "axes": np.asarray(w.axes).tolist(), "point": np.asarray(w.point).tolist()}
                 for name, (_, w, _, _) in zip(self.names, self.walls)}
        self.result_file.f.attrs["dem_wall_poses"] = json.dumps(poses)

    def move(self, sim, t: float) -> None:
        for index, w, step, dt in self.walls:
            place_on_screw(sim, index, w, step, t / dt, dt, np.eye(3), np.zeros(3))


def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else np.array([0.0, 0.0, 1.0])
