"""Drivers of a coupled liquid: what moves or records besides the liquid and the spheres, in the spirit of
YADE's O.engines (the integrator knows no blade; a RotationEngine is one entry in the list).

CoupledLiquid holds a list of drivers and calls each at fixed points of its loop: `extra_walls()` before
the liquid is built (walls the driver adds after the scene's), `attach()` once the liquid and its result
file exist, `move(sim, t)` between the two halves of every liquid step (the pose at the step's end time),
`record(...)` before each coupled step and once more at a completed end, `rows()` and `state()` for a
checkpoint, `restore()` from one, and `progress()` for the progress line. The mixer's side
(sphdem/mixer/fluid_side.py) is one driver; a scene's own turning walls are another (SceneWallMotion).
Which drivers a scene needs is decided above this module (sphdem/scene_drivers.py), so the coupled
liquid imports no experiment.
"""
from __future__ import annotations

import math

from sphdem.liquid.wall_motion import RotatingWalls


class Driver:
    """The hooks, each doing nothing by default."""

    def extra_walls(self) -> list:
        return []

    def attach(self, sim, result_file, first_wall: int, resume: bool) -> None:
        """`first_wall`: the engine index of this driver's first extra wall; `resume`: a restarted run."""

    def move(self, sim, t: float) -> None:
        """Walls at their pose and velocity at time t [s] (called between the halves of a step)."""

    def record(self, t: float, bodies, sim, force: bool = False, coupling_stats=None) -> None:
        """Record what is due at time t [s]; `force`: the final state of a completed run."""

    def record_due(self, t: float) -> bool:
        """Whether record() has something to do at time t [s]."""
        return t >= self.record_threshold()

    def record_threshold(self) -> float:
        """The time [s] from which record() has something to do (record_due(t) is t >= it), for the coupled
        steps taken without Python (CoupledStepLoop). A driver that records without saying when is always
        due (-inf: its coupled steps then take the Python path)."""
        return -math.inf if type(self).record is not Driver.record else math.inf

    def turning_walls(self, sim) -> list | None:
        """What move() does, for the C++ per-step path (sphdem.coupling.coupled_liquid, CoupledStepper):
        RotatingWalls.turning_walls() entries, [] when the driver moves nothing, None when its motion is
        not one the C++ path can do (its coupled steps then take the Python path)."""
        return [] if type(self).move is Driver.move else None

    def rows(self) -> dict:
        """{result-file group: rows written}, so a restart cuts the file back to the checkpoint."""
        return {}

    def state(self) -> dict:
        return {}

    def restore(self, state: dict) -> None:
        pass

    def progress(self) -> str:
        return ""


class SceneWallMotion(Driver):
    """The scene's own turning walls (walls[k].rotation; sphdem.liquid.wall_motion)."""

    def __init__(self, scene: dict):
        self.walls = RotatingWalls(scene)

    def attach(self, sim, result_file, first_wall: int, resume: bool) -> None:
        self.move(sim, sim.time)

    def move(self, sim, t: float) -> None:
        if self.walls:
            self.walls.place(sim, t)

    def turning_walls(self, sim) -> list | None:
        return self.walls.turning_walls(sim)
