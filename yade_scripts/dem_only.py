# The DEM of a coupled scene without the liquid, for the coupling-overhead baseline:
#   yade -j1 -n -x yade_scripts/dem_only.py SCENE.json STEPS [--set key=value ...]
# Prints "dem_only: N spheres, X ms/step".
import math
import sys
import time

from sphdem import scene as scene_mod
from sphdem.scene import overrides_from
from sphdem.scene.solids import sphere_list

from yade import O, utils
from yade.wrapper import (ForceResetter, FrictMat, InsertionSortCollider, Bo1_Sphere_Aabb, InteractionLoop,
                          Ig2_Sphere_Sphere_ScGeom, Ip2_FrictMat_FrictMat_FrictPhys,
                          Law2_ScGeom_FrictPhys_CundallStrack, NewtonIntegrator)

args = sys.argv[1:]
sets = [args[i + 1] for i, a in enumerate(args) if a == "--set"]
scene = scene_mod.load(args[0], overrides_from(sets))
steps = int(args[1])
centres, radii = sphere_list(scene)
solid = scene["solids"]
material = O.materials.append(FrictMat(density=solid["density"], young=1e7, poisson=0.3, frictionAngle=math.atan(0.5)))
for c, r in zip(centres.tolist(), radii.tolist()):
    O.bodies.append(utils.sphere(tuple(c), r, material=material, fixed=solid["fixed"]))
O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb()]),
             InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                             [Law2_ScGeom_FrictPhys_CundallStrack()]),
             NewtonIntegrator(gravity=tuple(scene["gravity"]), damping=0.0)]
O.dt = scene["dem"]["dt"]
O.step()  # collider set-up outside the timing
start = time.perf_counter()
for _ in range(steps):
    O.step()
print(f"dem_only: {len(radii)} spheres, {1e3 * (time.perf_counter() - start) / steps:.4f} ms/step", flush=True)
import os
import shutil

shutil.rmtree(os.path.dirname(O.tmpFilename()), ignore_errors=True)  # os._exit skips YADE's clean-up
os._exit(0)
