"""The walls a YADE script builds, handed to the liquid (scene key dem.walls_to_liquid; issue 15): once, before
the first exchange, YADE's side (attach.couple) sends its facets, boxes and walls grouped by the engines
that move them (sphdem.yade.attach.facet_groups); sphdem.coupling.dem_walls turns each group into a wall of
the scene, and sphdem.coupling.followed_walls.KinematicWalls moves the moving ones as YADE's engines do,
from the engines' parameters: no wall state crosses MPI after the start."""
from __future__ import annotations

from sphdem.coupling.dem_walls import with_dem_walls
from sphdem.coupling.followed_walls import KinematicWalls

WALLS_TAG = 7171  # sphdem.yade.attach.WALLS_TAG (not imported: attach runs inside YADE only)


def receive_groups() -> list[dict]:
    """The facet groups YADE sends (rank 0 to this rank, once). MPI is already up: the FoamCoupling peer
    initialised it, and mpi4py attaches to it."""
    from mpi4py import MPI
    return MPI.COMM_WORLD.recv(source=0, tag=WALLS_TAG)


def scene_with_yade_walls(scene: dict) -> tuple[dict, KinematicWalls]:
    """The scene with YADE's walls, and the driver that moves those its engines move."""
    from sphdem.liquid.build import wall_primitive  # the engine's module
    scene, moving = with_dem_walls(scene, receive_groups())
    walls = [(index, wall_primitive(scene["walls"][index]), name, motion) for index, name, motion in moving]
    return scene, KinematicWalls(walls)
