# YADE script: checks the FoamCoupling protocol against a fluid peer (yade_constant_force_peer).
#
# A few spheres under gravity in free space (no contacts), coupled with attach.couple(). The
# peer returns F = (0, 0, m g) for each sphere, so they must float in place; with the peer's
# --scale 0 they must fall exactly like YADE's leapfrog free fall.
#
#   mpirun --bind-to none -x OMP_WAIT_POLICY=PASSIVE -x PYTHONUNBUFFERED=1 \
#     -n 1 yade -j1 -n -x yade_scripts/protocol_check.py --steps 1000 --expect float \
#     : -n 1 build/coupling/yade/yade_constant_force_peer --density 2500
#
# Prints "protocol_check: PASS|FAIL|DONE ..." and writes a JSON result to --result (or env
# SPHDEM_PROTOCOL_RESULT). Exit code 0 = pass (or --expect none), 1 = check failed.
# Fault injection for tests: --die-after K (os._exit(3) at iteration K), --hang-after K,
# --end-with killmpi (end with fc.killMPI() instead of attach.finish()), --couple-box.
import argparse
import json
import math
import os
import sys
import time

# The in-tree attach.py, loaded by path: user scripts write `from sphdem.yade import attach`, but
# that also imports the sphdem package (and its compiled SPH engine), which this check must not
# depend on.
# (yade runs the script with exec: __file__ is /usr/bin/yade there, sys.argv[0] is the script)
_here = os.path.dirname(os.path.abspath(sys.argv[0]))
_attach_py = os.path.join(_here, "..", "sph_module", "python", "sphdem", "yade", "attach.py")
if os.path.isfile(_attach_py):
    import importlib.util
    _spec = importlib.util.spec_from_file_location("sphdem_yade_attach", _attach_py)
    attach = importlib.util.module_from_spec(_spec)
    _spec.loader.exec_module(attach)
else:  # script copied out of the repository
    from sphdem.yade import attach

from yade import O, utils
from yade.wrapper import (Bo1_Sphere_Aabb, Bo1_Box_Aabb, ForceResetter, FrictMat,
                          InsertionSortCollider, InteractionLoop, Ig2_Sphere_Sphere_ScGeom,
                          Ip2_FrictMat_FrictMat_FrictPhys, Law2_ScGeom_FrictPhys_CundallStrack,
                          NewtonIntegrator, PyRunner)

ap = argparse.ArgumentParser(prog="protocol_check.py")
ap.add_argument("--n", type=int, default=5, help="number of spheres")
ap.add_argument("--steps", type=int, default=1000)
ap.add_argument("--dt", type=float, default=1e-4, help="fixed DEM time step, s")
ap.add_argument("--radius", type=float, default=0.01)
ap.add_argument("--density", type=float, default=2500.0, help="must match the peer's --density")
ap.add_argument("--gravity", type=float, default=9.81)
ap.add_argument("--expect", choices=("float", "fall", "none"), default="float")
ap.add_argument("--result", default=os.environ.get("SPHDEM_PROTOCOL_RESULT", ""))
ap.add_argument("--die-after", type=int, default=0)
ap.add_argument("--hang-after", type=int, default=0)
ap.add_argument("--end-with", choices=("finish", "killmpi"), default="finish")
ap.add_argument("--couple-box", action="store_true", help="also list a box (must be refused)")
args = ap.parse_args(sys.argv[1:])

try:
    attach.init_mpi()

    g, dt, r = args.gravity, args.dt, args.radius
    mat = O.materials.append(FrictMat(density=args.density, young=1e7, poisson=0.3,
                                      frictionAngle=0.5))
    side = max(1, int(math.ceil(args.n ** (1.0 / 3.0))))
    ids = []
    for k in range(args.n):  # cubic grid, 3 r apart: no contacts
        i, j, l = k % side, (k // side) % side, k // (side * side)
        ids.append(O.bodies.append(utils.sphere((3 * r * i, 3 * r * j, 1.0 + 3 * r * l), r,
                                                material=mat)))
    listed = list(ids)
    if args.couple_box:
        listed.append(O.bodies.append(utils.box((0, 0, -1), (r, r, r), material=mat)))

    O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Box_Aabb()]),
        InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                        [Law2_ScGeom_FrictPhys_CundallStrack()]),
        NewtonIntegrator(gravity=(0, 0, -g), damping=0.0),
    ]
    if args.die_after > 0:
        O.engines = O.engines + [PyRunner(iterPeriod=args.die_after, initRun=False,
                                          command="import os, time; print('protocol_check: dying at "
                                                  "t=%.6f' % time.time(), flush=True); "
                                                  "os._exit(3)")]
    if args.hang_after > 0:
        O.engines = O.engines + [PyRunner(iterPeriod=args.hang_after, initRun=False,
                                          command="import time; time.sleep(3600)")]
    O.dt = dt
    fc = attach.couple(listed)
    O.timingEnabled = True

    z0 = [O.bodies[i].state.pos[2] for i in ids]
    t0 = time.perf_counter()
    O.run(args.steps, True)
    wall = time.perf_counter() - t0

    if args.end_with == "killmpi":
        print("protocol_check: DONE %d steps, ending with fc.killMPI()" % O.iter, flush=True)
        fc.killMPI()
        os._exit(0)

    n_steps = O.iter
    dz = [O.bodies[i].state.pos[2] - z0[k] for k, i in enumerate(ids)]
    vel = [tuple(O.bodies[i].state.vel) for i in ids]
    angvel = [tuple(O.bodies[i].state.angVel) for i in ids]
    # NewtonIntegrator (leapfrog, v first): after N steps v = -g N dt, z - z0 = -g dt^2 N(N+1)/2
    dz_fall = -g * dt * dt * n_steps * (n_steps + 1) / 2.0
    vz_fall = -g * dt * n_steps
    # Forces exactly cancelling gravity leave only round-off (|a| ~ 1e-15 m/s^2 -> ~1e-17 m);
    # a one-step lag of the force would already leave v = -g dt and dz ~ g dt T. Tolerance: half
    # of one unbalanced step, 0.5 g dt^2 for position and 0.5 g dt for velocity.
    tol_dz, tol_v = 0.5 * g * dt * dt, 0.5 * g * dt
    max_dz = max(abs(d) for d in dz)
    max_v = max(math.sqrt(sum(c * c for c in v)) for v in vel)
    if args.expect == "float":
        ok = max_dz <= tol_dz and max_v <= tol_v
        why = "max|dz|=%.3g m (tol %.3g), max|v|=%.3g m/s (tol %.3g)" % (max_dz, tol_dz, max_v,
                                                                         tol_v)
    elif args.expect == "fall":
        err = max(abs(d - dz_fall) for d in dz)
        ok = err <= 1e-9 * abs(dz_fall) + 1e-15
        why = "dz=%.9g m vs leapfrog free fall %.9g (g t^2/2 = %.9g), max err %.3g" % (
            dz[0], dz_fall, -0.5 * g * (n_steps * dt) ** 2, err)
    else:
        ok, why = True, "no check"

    exec_us = fc.execTime / 1e3 / max(1, fc.execCount)  # execTime is in ns
    result = {
        "ok": bool(ok), "expect": args.expect, "why": why, "n": args.n, "steps": n_steps,
        "dt": dt, "t": n_steps * dt, "gravity": g, "density": args.density, "radius": r,
        "z0": z0, "dz": dz, "vel": vel, "angvel": angvel, "max_abs_dz": max_dz,
        "max_abs_v": max_v, "tol_dz": tol_dz, "tol_v": tol_v, "dz_free_fall": dz_fall,
        "vz_free_fall": vz_fall, "dz_gt2_half": -0.5 * g * (n_steps * dt) ** 2,
        "data_exchange_interval": int(fc.dataExchangeInterval),
        "fc_exec_count": int(fc.execCount), "fc_exec_us_per_call": exec_us,
        "fc_exec_us_per_body_call": exec_us / max(1, len(listed)),
        "wall_us_per_step": wall / max(1, n_steps) * 1e6,
        "attach_module": os.path.abspath(attach.__file__),
    }
    if args.result:
        with open(args.result, "w") as f:
            json.dump(result, f, indent=1)
    print("protocol_check: %s n=%d steps=%d %s fc_us_per_call=%.1f wall_us_per_step=%.1f" % (
        "PASS" if ok else ("DONE" if args.expect == "none" else "FAIL"), args.n, n_steps, why,
        exec_us, result["wall_us_per_step"]), flush=True)
except attach.CouplingSetupError as e:
    attach.abort("setup refused: %s" % e, code=2)
except SystemExit:
    raise
except BaseException:
    import traceback
    traceback.print_exc()
    attach.abort("protocol_check.py raised (see traceback above)", code=1)

attach.finish(0 if ok else 1)
