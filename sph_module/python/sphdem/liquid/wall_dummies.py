"""Dummy particles that move with their wall: a box or mesh wall that turns or is moved by the DEM carries
the dummy particles behind it rigidly, each at its place in the wall's own frame, with the wall's rigid
velocity (which the no-slip terms of sphdem/src/dummy_boundary.cpp give the liquid beside it).

make_simulation registers each such wall's dummies (the wall each dummy lies deepest behind: its owner,
sphdem.liquid.build._dummy_motion) and their coordinates in the wall's frame at the build. Whoever moves
a wall calls place_wall(sim, index, wall) instead of sim.set_wall: the wall and its dummies go together.
The engine re-sorts its particles at every neighbour rebuild, so dummies are found by id.

Not included: the wall's own acceleration in the dummies' pressure (Adami et al. 2012 have (g - a_wall));
for a turning wall that is the centripetal omega^2 r, small beside g where walls turn slowly."""
from __future__ import annotations

import weakref

import numpy as np

from sphdem import _core

_MOVABLE = (_core.WallPrimitive.Shape.box_outside, _core.WallPrimitive.Shape.mesh)
_REGISTRY: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def register(sim, particles: dict, primitives: list) -> None:
    """particles: make_particles' dict (its 'dummy_owner': the wall index of each dummy, after the liquid);
    primitives: the engine's WallPrimitive of each scene wall at the build."""
    owner = particles.get("dummy_owner")
    if owner is None or not len(owner):
        return
    n_liquid = len(particles["position"]) - len(owner)
    walls = {}
    for k, w in enumerate(primitives):
        if w.shape not in _MOVABLE:
            continue  # planes and cylinders do not turn (a plane may slide along itself: its dummies stay)
        mine = np.flatnonzero(owner == k)
        if not len(mine):
            continue
        x0 = particles["position"][n_liquid + mine]
        local = (x0 - np.asarray(w.point)) @ np.asarray(w.axes)  # axes^T (x - point), row-wise
        walls[k] = (particles["id"][n_liquid + mine], local)
    if walls:
        _REGISTRY[sim] = walls


def has_dummies(sim, index: int) -> bool:
    """Whether wall `index` of sim carries dummy particles that move with it."""
    return index in _REGISTRY.get(sim, {})


def place_wall(sim, index: int, wall) -> None:
    """sim.set_wall(index, wall), and the wall's dummies to its pose, with its rigid velocity."""
    sim.set_wall(index, wall)
    mine = _REGISTRY.get(sim, {}).get(index)
    if mine is None:
        return
    ids, local = mine
    slot = np.empty(len(sim.id), np.int64)
    slot[np.asarray(sim.id)] = np.arange(len(slot))
    at = slot[ids]
    x = local @ np.asarray(wall.axes).T + np.asarray(wall.point)
    position, velocity = np.asarray(sim.position), np.asarray(sim.velocity)
    position[at] = x
    velocity[at] = np.asarray(wall.velocity) + np.cross(np.asarray(wall.angular_velocity), x - np.asarray(wall.rotation_centre))
