# A user's own YADE script coupled to the liquid: five spheres fall into a tank of viscous liquid,
# sink and settle on the floor. Run it with one command (the liquid is yade_scripts/falling_spheres.scene.json):
#
#     sphdem yade yade_scripts/falling_spheres.py [--out out/falling_spheres.h5]
#
# Everything here is plain YADE but three calls from sphdem.yade.attach: init_mpi() first, couple(ids)
# once the engines are set up, finish() at the end.
from yade import O, utils
from yade.wrapper import (ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, Bo1_Wall_Aabb, InteractionLoop,
                          Ig2_Sphere_Sphere_ScGeom, Ig2_Wall_Sphere_ScGeom, Ip2_FrictMat_FrictMat_FrictPhys,
                          Law2_ScGeom_FrictPhys_CundallStrack, NewtonIntegrator, FrictMat)

from sphdem.yade import attach

attach.init_mpi()  # before anything else: the liquid program waits for it

steel = O.materials.append(FrictMat(density=2500.0, young=1e6, poisson=0.3, frictionAngle=0.5))
spheres = [O.bodies.append(utils.sphere((0.04 + 0.017 * k, 0.075, 0.12 + 0.02 * k), 0.012, material=steel))
           for k in range(5)]
# The DEM's own walls (the liquid has its walls in the scene): a floor and four sides of the 0.15 m tank.
for axis, position, sense in ((2, 0.0, 1), (0, 0.0, 1), (0, 0.15, -1), (1, 0.0, 1), (1, 0.15, -1)):
    O.bodies.append(utils.wall(position, axis=axis, sense=sense, material=steel))

O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()]),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                    [Law2_ScGeom_FrictPhys_CundallStrack()]),
    NewtonIntegrator(gravity=(0, 0, -9.81), damping=0.0),
]
O.dt = 0.5 * utils.PWaveTimeStep()
attach.couple(spheres)  # FoamCoupling goes in before the NewtonIntegrator; the liquid follows O.dt

steps = int(0.6 / O.dt)
print(f"[falling_spheres] {len(spheres)} spheres, dt = {O.dt:.3g} s, {steps} steps", flush=True)
O.run(steps, True)
print(f"[falling_spheres] lowest sphere at z = {min(O.bodies[i].state.pos[2] for i in spheres):.4f} m", flush=True)
attach.finish()
