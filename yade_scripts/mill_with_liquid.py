# YADE's own example of a rotating mill with bumps (examples/mill.py of the yade package: a drum of
# facets built by pack.sweptPolylines2gtsSurface, end caps, two clouds of spheres, a RotationEngine),
# with a liquid added. The mill's facets become the liquid's walls (the scene sets dem.walls_to_liquid):
# nothing here describes them a second time. Run it with one command:
#
#     sphdem yade yade_scripts/mill_with_liquid.py [--out out/mill_with_liquid.h5]
#
# The example's own file is executed as it is, up to its GUI lines; then four changes for a coupled
# run: the spheres get the scene's solid density (FoamCoupling sends no masses), gravity is 9.81 m/s^2
# (the example's 50 would need a faster liquid), the drum turns at 2 rad/s instead of 20 (the liquid's
# sound speed must stay >= 10x the wall speed: 20 m/s at the rim would need c0 = 200 m/s and a 7x
# smaller step), and the run is SPHDEM_MILL_TIME long (default 0.05 s).
import os
from pathlib import Path

from yade import O
from yade.wrapper import NewtonIntegrator, RotationEngine, Sphere

from sphdem.yade import attach

EXAMPLE = Path(os.environ.get("SPHDEM_YADE_EXAMPLES", "/usr/share/doc/yade/examples")) / "mill.py"

attach.init_mpi()  # before anything else: the liquid program waits for it
if not EXAMPLE.is_file():
    attach.abort(f"YADE's example {EXAMPLE} is missing (Debian package yade; or set SPHDEM_YADE_EXAMPLES)", 2)
source = EXAMPLE.read_text()
exec(compile(source[:source.index("O.saveTmp()")], str(EXAMPLE), "exec"))  # the mill, spheres, engines

density = float(os.environ.get("SPHDEM_SOLID_DENSITY", "2500"))
spheres = [b.id for b in O.bodies if isinstance(b.shape, Sphere)]
for i in spheres:
    O.bodies[i].material.density = density  # one shared material: set before the masses are recomputed
    r = O.bodies[i].shape.radius
    O.bodies[i].state.mass = density * 4.0 / 3.0 * 3.141592653589793 * r ** 3
    O.bodies[i].state.inertia = [0.4 * O.bodies[i].state.mass * r * r] * 3
for e in O.engines:
    if isinstance(e, RotationEngine):
        e.angularVelocity = 2.0 * (1 if e.angularVelocity > 0 else -1)
    if isinstance(e, NewtonIntegrator):
        e.gravity = (0, 0, -9.81)
O.dt = 0.5 * utils.PWaveTimeStep()  # noqa: F821 (yade's utils, in the example's namespace)
attach.couple(spheres)

steps = int(float(os.environ.get("SPHDEM_MILL_TIME", "0.05")) / O.dt)
print(f"[mill] {len(spheres)} spheres, dt = {O.dt:.3g} s, {steps} steps", flush=True)
O.run(steps, True)
attach.finish()
