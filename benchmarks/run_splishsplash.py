#!/usr/bin/env python3
"""SPlisHSPlasH 2.19's WCSPH (PyPI `pysplishsplash`) on our 3-D dam break (studies/dam_break), headless, for
benchmarks/sph_dam_break.py --splishsplash. Its wheel runs in a venv of its own, made from /usr/bin/python3
at $SPHDEM_SPLISH (default ~/.cache/sphdem/splish) by `ensure_venv` (`pip install pysplishsplash`, about
15 s with the package index reachable).

Settings (chosen to match ours where the code allows): WCSPH (simulationMethod 0), Tait stiffness
rho0 c0^2 / 7 with exponent 7 (c0 = 30 m/s, as our scene), a fixed step (cflMethod 0), cubic-spline
kernel, particle radius dx/2 (its support is 4 r = 2 dx, fixed: r also sets the particle volume), the
standard viscosity at nu = alpha h c0 / 10 (our artificial viscosity alpha = 0.1, h = 1.2 dx), Akinci
(2012) boundary particles (one layer; its default volume maps blew up in step 1 in this thin tank). The
wheel is single precision (AVX/FMA); our engine is double precision. Its start is not hydrostatic, so
its column bounces: time per step is compared here, not its front.

Headless, its bundled libGLdispatch crashes against Debian's libGLX at import: Debian's own
libGLdispatch.so.0 is preloaded (LD_PRELOAD).

    /usr/bin/python3 benchmarks/run_splishsplash.py --dx 0.01 --steps 300
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
VENV = Path(os.environ.get("SPHDEM_SPLISH", Path.home() / ".cache" / "sphdem" / "splish"))
GL_DISPATCH = "/usr/lib/x86_64-linux-gnu/libGLdispatch.so.0"
C0, ALPHA, H_FACTOR, RHO0 = 30.0, 0.1, 1.2, 1000.0
TANK = ([0.0, 0.0, 0.0], [0.8, 0.1, 0.45])     # studies/dam_break: x along the tank, z up [m]
COLUMN = ([0.0, 0.0, 0.0], [0.2, 0.1, 0.4])


def ensure_venv() -> Path:
    python = VENV / "bin" / "python"
    probe = [str(python), "-c", "import pysplishsplash"]
    env = dict(os.environ, LD_PRELOAD=GL_DISPATCH)
    if python.exists() and subprocess.run(probe, env=env, capture_output=True).returncode == 0:
        return python
    VENV.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run(["/usr/bin/python3", "-m", "venv", str(VENV)], check=True)
    subprocess.run([str(python), "-m", "pip", "install", "-q", "pysplishsplash"], check=True)
    return python


def scene(dx: float, dt: float, box_obj: str) -> dict:
    """Our tank and column on our lattice (the column's particles at dx/2, 3 dx/2, ... from its walls). Its
    Akinci particles sit on the wall surface, so its walls stand dx/2 outside ours: a liquid particle at
    dx/2 from a boundary particle (half a spacing) starts with a pressure that blew the column apart."""
    r = 0.5 * dx
    lo, hi = [a - r for a in TANK[0]], [b + r for b in TANK[1]]
    centre = [0.5 * (a + b) for a, b in zip(lo, hi)]
    size = [b - a for a, b in zip(lo, hi)]
    return {
        "Configuration": {"particleRadius": r, "simulationMethod": 0, "gravitation": [0, 0, -9.81],
                          "timeStepSize": dt, "cflMethod": 0, "boundaryHandlingMethod": 0, "kernel": 0,
                          "gradKernel": 0, "numberOfStepsPerRenderUpdate": 1, "enableVTKExport": False,
                          "enablePartioExport": False, "WCSPH": {"stiffness": RHO0 * C0 ** 2 / 7, "exponent": 7}},
        "Materials": [{"id": "Fluid", "density0": RHO0, "viscosityMethod": 1,
                       "Standard viscosity": {"viscosity": ALPHA * H_FACTOR * dx * C0 / 10}}],
        "RigidBodies": [{"geometryFile": box_obj, "translation": centre, "scale": size, "isDynamic": False,
                         "isWall": True, "mapInvert": True, "samplingMode": 0}],
        # Its block fills [start + r, end - r] at spacing 2 r: widened by r to hold our 20 x 10 x 40 at 10 mm.
        "FluidBlocks": [{"denseMode": 0, "start": [a - r for a in COLUMN[0]], "end": [b + r for b in COLUMN[1]],
                         "translation": [0, 0, 0], "scale": [1, 1, 1]}],
    }


# Runs inside the venv: times the steps after `warmup` with a time-step callback.
RUNNER = r'''
import json, sys, time
import pysplishsplash as sph
scene, out, steps, warmup, dt = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5])
base = sph.Exec.SimulatorBase()
# The step is fixed: stopping half a step after the last one to time runs exactly that many.
base.init(sceneFile=scene, useGui=False, initialPause=False, outputDir=out, useCache=False,
          stopAt=(warmup + steps + 0.5) * dt)
stamps = []
base.setTimeStepCB(lambda: stamps.append(time.perf_counter()))
base.initSimulation()
sim = sph.Simulation.getCurrent()
fluid = sim.getFluidModel(0)
n = fluid.numActiveParticles()
start = time.perf_counter()
base.runSimulation()  # samples its boundary particles in the first step (the warm-up)
boundary = sum(sim.getBoundaryModel(k).numberOfParticles() for k in range(sim.numberOfBoundaryModels()))
timed = stamps[warmup:warmup + steps]
per_step = (timed[-1] - timed[0]) / (len(timed) - 1) if len(timed) > 1 else float("nan")
print("RESULT " + json.dumps({"fluid_particles": int(n), "boundary_particles": int(boundary), "steps_timed": len(timed) - 1,
                              "s_per_step": per_step, "wall_s": time.perf_counter() - start}))
base.cleanup()
'''


def run(dx: float, steps: int, warmup: int = 20, dt: float | None = None, threads: int = 1) -> dict:
    """Times `steps` steps (after `warmup`) of SPlisHSPlasH's WCSPH dam break at spacing dx [m]."""
    python = ensure_venv()
    dt = dt or (1e-4 if dx >= 0.01 else 1e-4 * dx / 0.01)
    with tempfile.TemporaryDirectory() as d:
        work = Path(d)
        box = next((VENV / "bin" / "data" / "models").glob("UnitBox.obj"), None)
        if box is None:
            return {"error": f"UnitBox.obj not found under {VENV / 'bin' / 'data' / 'models'}"}
        (work / "scene.json").write_text(json.dumps(scene(dx, dt, str(box))))
        (work / "runner.py").write_text(RUNNER)
        env = dict(os.environ, LD_PRELOAD=GL_DISPATCH, OMP_NUM_THREADS=str(threads))
        proc = subprocess.run([str(python), str(work / "runner.py"), str(work / "scene.json"), str(work / "out"),
                               str(steps), str(warmup), repr(dt)], env=env, capture_output=True, text=True, cwd=work,
                              timeout=1800)
    line = next((l for l in proc.stdout.splitlines() if l.startswith("RESULT ")), None)
    if proc.returncode != 0 or line is None:
        return {"error": f"SPlisHSPlasH exit {proc.returncode}: {(proc.stdout + proc.stderr)[-800:]}"}
    r = json.loads(line[len("RESULT "):])
    r.update(dx=dx, dt=dt, threads=threads, code="SPlisHSPlasH 2.19 WCSPH (pysplishsplash, single precision)",
             us_per_liquid_particle_step=1e6 * r["s_per_step"] / r["fluid_particles"],
             us_per_particle_step_incl_boundary=1e6 * r["s_per_step"] / (r["fluid_particles"] + r["boundary_particles"]))
    return r


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dx", type=float, default=0.01)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    print(json.dumps(run(args.dx, args.steps, threads=args.threads), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
