# Every kind of wall YADE has, moved by every rigid engine, handed to the liquid once (dem.walls_to_liquid in
# moving_walls.scene.json: the scene lists no walls). Run it with one command:
#
#     sphdem yade yade_scripts/moving_walls.py [--out out/moving_walls.h5]
#
# A tank of facets (geom.facetBox) under a lid that is a YADE Wall; a paddle that is a Box, carried
# along x while it turns about the tank's axis (TranslationEngine + RotationEngine: a
# CombinedKinematicEngine); a facet plate screwing down on a HelixEngine; two spheres. The liquid follows
# each moving wall from its engine's parameters, as YADE moves it (exact turn, then the slide, each step).
# SPHDEM_WALLS_TIME [s] sets the run's length (default 0.1); SPHDEM_WALLS_POSES names a JSON file for the
# moved walls' final corners (the test compares them with the liquid's walls).
import json
import os

from yade import O, geom, utils
from yade.wrapper import (Bo1_Box_Aabb, Bo1_Facet_Aabb, Bo1_Sphere_Aabb, Bo1_Wall_Aabb, ForceResetter, FrictMat,
                          HelixEngine, Ig2_Box_Sphere_ScGeom, Ig2_Facet_Sphere_ScGeom, Ig2_Sphere_Sphere_ScGeom,
                          Ig2_Wall_Sphere_ScGeom, InsertionSortCollider, InteractionLoop, Ip2_FrictMat_FrictMat_FrictPhys,
                          Law2_ScGeom_FrictPhys_CundallStrack, NewtonIntegrator, RotationEngine, TranslationEngine)

from sphdem.yade import attach

attach.init_mpi()  # before anything else: the liquid program waits for it

mat = O.materials.append(FrictMat(density=2500.0, young=1e6, poisson=0.3, frictionAngle=0.5))
# The tank: four sides and a floor of facets (open at the top; an open mesh's side far from it comes from
# its winding number, so a tube of facets standing on a Wall floor would leave its bottom corners unclear)
# and a lid that is a YADE Wall, acting on both sides.
O.bodies.append(geom.facetBox((0.1, 0.1, 0.1), (0.1, 0.1, 0.1), wallMask=31, material=mat))
O.bodies.append(utils.wall(0.2, axis=2, sense=0, material=mat))
paddle = O.bodies.append(utils.box((0.1, 0.1, 0.05), (0.04, 0.005, 0.03), fixed=True, material=mat))
plate = O.bodies.append(utils.facet([(0.03, 0.03, 0.115), (0.07, 0.03, 0.115), (0.03, 0.07, 0.115)], fixed=True,
                                    material=mat))
spheres = [O.bodies.append(utils.sphere(c, 0.008, material=mat)) for c in ((0.16, 0.16, 0.05), (0.04, 0.16, 0.05))]

O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Facet_Aabb(), Bo1_Box_Aabb(), Bo1_Wall_Aabb()]),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Facet_Sphere_ScGeom(), Ig2_Box_Sphere_ScGeom(),
                     Ig2_Wall_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                    [Law2_ScGeom_FrictPhys_CundallStrack()]),
    TranslationEngine(velocity=0.05, translationAxis=(1, 0, 0), ids=[paddle])
    + RotationEngine(angularVelocity=1.0, rotationAxis=(0, 0, 1), rotateAroundZero=True, zeroPoint=(0.1, 0.1, 0),
                     ids=[paddle]),
    HelixEngine(angularVelocity=2.0, rotationAxis=(0, 0, 1), linearVelocity=-0.05, zeroPoint=(0.05, 0.05, 0),
                ids=[plate]),
    NewtonIntegrator(gravity=(0, 0, -9.81), damping=0.0),
]
O.dt = 1e-4
attach.couple(spheres)

steps = int(round(float(os.environ.get("SPHDEM_WALLS_TIME", "0.1")) / O.dt))
print(f"[moving_walls] {len(O.bodies)} bodies, dt = {O.dt:.3g} s, {steps} steps", flush=True)
O.run(steps, True)
if os.environ.get("SPHDEM_WALLS_POSES"):
    box = O.bodies[paddle]
    e = box.shape.extents
    corners = {"paddle": [list(box.state.pos + box.state.ori * type(e)(sx * e[0], sy * e[1], sz * e[2]))
                          for sz in (-1, 1) for sy in (-1, 1) for sx in (-1, 1)],
               "plate": [list(O.bodies[plate].state.pos + O.bodies[plate].state.ori * v)
                         for v in O.bodies[plate].shape.vertices],
               "time": O.time}
    with open(os.environ["SPHDEM_WALLS_POSES"], "w") as f:
        json.dump(corners, f)
attach.finish()
