"""The walls a YADE script builds, handed to the liquid (scene key dem.walls_to_liquid; issue 15): once, before
the first exchange, YADE's side (attach.couple) sends its facets grouped by the engine that moves them
(sphdem.yade.attach.facet_groups); sphdem.coupling.dem_walls turns each group into a mesh wall of the scene,
turning on the group's RotationEngine. The motion of a rigid engine is followed from its parameters: no
facet state crosses MPI after the start."""
from __future__ import annotations

from sphdem.coupling.dem_walls import with_dem_walls

WALLS_TAG = 7171  # sphdem.yade.attach.WALLS_TAG (not imported: attach runs inside YADE only)


def receive_groups() -> list[dict]:
    """The facet groups YADE sends (rank 0 to this rank, once). MPI is already up: the FoamCoupling peer
    initialised it, and mpi4py attaches to it."""
    from mpi4py import MPI
    return MPI.COMM_WORLD.recv(source=0, tag=WALLS_TAG)


def scene_with_yade_walls(scene: dict) -> dict:
    return with_dem_walls(scene, receive_groups())
