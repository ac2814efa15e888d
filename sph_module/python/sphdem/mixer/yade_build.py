"""YADE bodies and engines of the mixer. Import inside YADE only (yade_scripts/mixer_*.py).

Contact law: ViscElMat + Law2_ScGeom_ViscElPhys_Basic, YADE's linear spring-dashpot with Coulomb
friction (eqs 9-11). YADE combines the two materials of a contact in series, k = k1 k2 / (k1 + k2)
(measured here: two ViscElMat(kn=1000) give a contact kn = 500), so each material carries twice the
contact values of dem.contact; a sphere on a wall (same material) then sees the same contact values.
Torque: YADE integrates rotations; the coupling applies no torque (as in the paper).
"""
from __future__ import annotations

import math

from yade import O, utils
from yade.wrapper import (Bo1_Facet_Aabb, Bo1_Sphere_Aabb, Bo1_Wall_Aabb, ForceResetter, Ig2_Facet_Sphere_ScGeom,
                          Ig2_Sphere_Sphere_ScGeom, Ig2_Wall_Sphere_ScGeom, InsertionSortCollider, InteractionLoop,
                          Ip2_ViscElMat_ViscElMat_ViscElPhys, Law2_ScGeom_ViscElPhys_Basic, NewtonIntegrator,
                          RotationEngine, ViscElMat)


def contact_material(contact: dict, density: float):
    return O.materials.append(ViscElMat(
        kn=2 * contact["normal_stiffness"], cn=2 * contact["normal_damping"],
        ks=2 * contact["tangential_stiffness"], cs=2 * contact["tangential_damping"],
        frictionAngle=math.atan(contact["friction"]), density=density, label="mixer_contact"))


def add_walls(geo, mixer: dict, material) -> tuple[list, list]:
    """(vessel + floor + lid ids, blade facet ids) at the mixer's initial blade angle."""
    poly = geo.vessel_polygon(mixer["vessel_segments"])
    z0, z1 = geo.floor_z, geo.floor_z + geo.vessel_height
    vessel = []
    for k in range(len(poly)):
        a, b = poly[k], poly[(k + 1) % len(poly)]
        quad = [(a[0], a[1], z0), (b[0], b[1], z0), (b[0], b[1], z1), (a[0], a[1], z1)]
        vessel.append(O.bodies.append(utils.facet(quad[:3], material=material, fixed=True)))
        vessel.append(O.bodies.append(utils.facet([quad[0], quad[2], quad[3]], material=material, fixed=True)))
    vessel.append(O.bodies.append(utils.wall(z0, axis=2, material=material)))
    vessel.append(O.bodies.append(utils.wall(z1, axis=2, material=material)))
    blades = []
    for c in geo.blade_corners(math.radians(mixer["initial_angle_deg"])):
        c = [tuple(map(float, v)) for v in c]
        blades.append(O.bodies.append(utils.facet([c[0], c[1], c[2]], material=material, fixed=True)))
        blades.append(O.bodies.append(utils.facet([c[0], c[2], c[3]], material=material, fixed=True)))
    return vessel, blades


def add_solids(centres, radii, material, rotation: bool = True) -> list:
    """Spheres; rotation=False blocks their rotational degrees of freedom (torque-free solids)."""
    ids = [O.bodies.append(utils.sphere(tuple(map(float, c)), float(r), material=material))
           for c, r in zip(centres, radii)]
    if not rotation:
        for i in ids:
            O.bodies[i].state.blockedDOFs = "XYZ"
    return ids


def set_engines(gravity, damping: float, blade_ids: list, axis_point) -> None:
    O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Facet_Aabb(), Bo1_Wall_Aabb()]),
        InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Facet_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()],
                        [Ip2_ViscElMat_ViscElMat_ViscElPhys()], [Law2_ScGeom_ViscElPhys_Basic()]),
        # Rotates the blade facets about the vessel axis; its angular velocity is set every step from
        # the schedule (the middle of the step), so the angle turned is the schedule's integral.
        RotationEngine(ids=blade_ids, rotationAxis=(0, 0, 1), rotateAroundZero=True,
                       zeroPoint=tuple(map(float, axis_point)), angularVelocity=0.0, label="blades"),
        NewtonIntegrator(gravity=tuple(gravity), damping=damping, label="newton"),
    ]


def blade_angle(blade_id: int, initial_angle: float) -> float:
    """Blade angle [rad] of a blade facet: the rotation of its orientation about z, added to the start."""
    q = O.bodies[blade_id].state.ori
    axis, angle = q.toAxisAngle()
    return initial_angle + float(angle) * (1.0 if axis[2] >= 0 else -1.0)


def max_overlap(sphere_radius: float) -> float:
    """Largest sphere-sphere or sphere-wall overlap now, as a fraction of the diameter."""
    depth = 0.0
    for i in O.interactions:
        if i.isReal:
            depth = max(depth, i.geom.penetrationDepth)
    return depth / (2 * sphere_radius)


def speeds(ids: list):
    import numpy as np
    return np.array([O.bodies[i].state.vel.norm() for i in ids])
