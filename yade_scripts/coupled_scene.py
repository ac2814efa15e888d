# YADE side of a coupled run: builds the solids of an sphdem scene (the same JSON the fluid side
# reads), couples them through FoamCoupling and runs to the scene's end time.
#
#   Started by `python3 -m sphdem coupled SCENE.json` (never by hand: it needs the fluid peer).
#   Arguments: SCENE.json [--set key=value ...] (the same overrides the fluid side got)
#   Environment: SPHDEM_FLUID_OUT (the result file), SPHDEM_RESTART_DEM (a save to continue from)
import math
import os
import sys

import numpy as np

from sphdem import scene as scene_mod
from sphdem.coupling import checkpoint as coupled_checkpoint
from sphdem.scene import overrides_from
from sphdem.liquid.preflight import require_dem_dt
from sphdem.scene.solids import sphere_list
from sphdem.yade import attach, dem_checkpoint

from yade import O, utils
from yade.wrapper import (ForceResetter, FrictMat, InsertionSortCollider, Bo1_Sphere_Aabb, InteractionLoop,
                          Ig2_Sphere_Sphere_ScGeom, Ip2_FrictMat_FrictMat_FrictPhys,
                          Law2_ScGeom_FrictPhys_CundallStrack, NewtonIntegrator)

attach.init_mpi()
args = sys.argv[1:]
scene_path = args[0]
sets = [args[i + 1] for i, a in enumerate(args) if a == "--set"]
try:
    scene = scene_mod.load(scene_path, overrides_from(sets))
    centres, radii = sphere_list(scene)
    if len(radii) == 0:
        raise scene_mod.SceneError("the scene has no solids: nothing to couple")
    require_dem_dt(scene)
except Exception as err:  # the fluid side validates the same scene; stop both with the message
    attach.abort(f"coupled_scene.py: {err}")

solid = scene["solids"]
out = os.environ.get("SPHDEM_FLUID_OUT")  # the result file; checkpoints sit next to it
restart = os.environ.get("SPHDEM_RESTART_DEM")  # a save of this scene (sphdem/coupling/checkpoint.py)
if restart:
    ids = dem_checkpoint.load(restart)["ids"]
    print(f"[yade] restarted from {restart} at t = {O.time:.6g} s, iteration {O.iter}", file=sys.stderr, flush=True)
else:
    material = O.materials.append(FrictMat(density=solid["density"], young=1e7, poisson=0.3,
                                           frictionAngle=math.atan(0.5)))
    ids = [O.bodies.append(utils.sphere(tuple(c), r, material=material, fixed=solid["fixed"]))
           for c, r in zip(centres.tolist(), radii.tolist())]
    O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb()]),
        InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                        [Law2_ScGeom_FrictPhys_CundallStrack()]),
        NewtonIntegrator(gravity=tuple(scene["gravity"]), damping=0.0, label="newton"),
    ]
    O.dt = scene["dem"]["dt"]
attach.couple(ids)
steps = coupled_checkpoint.total_steps(scene)
print(f"[yade] {len(ids)} spheres ({'fixed' if solid['fixed'] else 'free'}), dt = {O.dt:.4g} s, {steps} steps",
      file=sys.stderr, flush=True)
# Step from this (the main) thread: O.run(n, True) would leave it busy-waiting for the simulation
# thread, one more spinning thread on a machine that has two cores for YADE and the fluid together.
held = solid["release_time"] > 0 and not solid["fixed"] and O.time < solid["release_time"] - 0.5 * O.dt
if held and not restart:  # a loaded scene keeps its blocked DOFs
    for i in ids:
        O.bodies[i].state.blockedDOFs = "xyzXYZ"
# Only spheres within reach of the liquid are exchanged, when the scene asks for it; the fluid side
# writes where the liquid is (sphdem/coupling/reach.py) and the list is changed on exchange steps only.
reach_steps = scene["coupling"]["reach_update_steps"]
reach_file = None
if reach_steps:
    from sphdem.coupling.reach import spheres_in_reach
    reach_file = out + ".reach.npz" if out else None
ids_array = np.array(ids)
while O.iter < steps:
    step = O.iter
    if reach_file and step % reach_steps == 0 and step > 0:
        mask = spheres_in_reach(reach_file, np.array([O.bodies[i].state.pos for i in ids]))
        if mask is not None:
            attach.set_bodies(ids_array[mask].tolist())
    if held and O.time >= solid["release_time"] - 0.5 * O.dt:
        for i in ids:
            O.bodies[i].state.blockedDOFs = ""
        held = False
        print(f"[yade] spheres released at t = {O.time:.4g} s", file=sys.stderr, flush=True)
    O.step()
    if out and coupled_checkpoint.due(scene, O.iter):
        dem_checkpoint.save(out, O.iter, {"ids": ids})
        attach.couple(ids)  # the save is reloaded: a new scene, new engines
attach.finish()
