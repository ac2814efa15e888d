#!/usr/bin/python3
"""Reference run of PySPH's own 3-D dam break example (pysph.examples.dam_break_3d), for comparison with sphdem.

Usage:
    /usr/bin/python3 benchmarks/run_pysph.py --dx 0.04 --max-steps 300 [--json out.json] [--threads 1]

or, from another benchmark script (with benchmarks/ on sys.path):
    from run_pysph import run
    result = run(dx=0.04, max_steps=300)

PySPH lives in its own virtual environment, outside this repository: $SPHDEM_PYSPH names its `pysph`
script or its `python` (default /opt/pysph-venv/bin/pysph). To install it (about 5 minutes, it
builds from source):
    python3 -m venv /opt/pysph-venv
    /opt/pysph-venv/bin/pip install numpy Cython Mako compyle cyarray wheel
    /opt/pysph-venv/bin/pip install --no-build-isolation pysph
When it is missing, run() returns {"code": "PySPH", "error": "pysph not installed: ..."}.

What runs: the example unchanged except `--kernel CubicSpline --hdx 1.2` (the M4 cubic spline with
support 2h = 2.4 dx, as ours), a fixed number of steps (--max-steps) and no output files
(--disable-output), on one thread (no --openmp, OMP_NUM_THREADS=1). Its own numerics stay: the WCSPH
scheme with continuity density, Tait (gamma 7, c0 = 10 sqrt(2 g 0.55) = 32.9 m/s), Monaghan
viscosity alpha 0.25, XSPH, the predictor-corrector EPEC integrator (two force evaluations per
step), adaptive dt, one layer of boundary particles.

Its case is not ours: SPHERIC Test 2 (Kleefsman et al. 2005), a 1.228 x 1.0 x 0.55 m column in a
3.22 x 1.0 x 1.0 m tank with an obstacle, run for 6 s. So it is compared at equal fluid particle
count (dx 0.04 m gives 9,360 fluid particles, dx 0.02 m about 80,000), not at equal dx, and its
column (height / width 0.45) is not Martin & Moyce's n^2 = 2 column, so no front error is computed
(see the 'front_error' entry of the result).

A second case, `case="same_tank"`, runs PySPH on OUR tank instead, so the comparison is at equal dx
and the front error can be computed: our lattice and dam break (0.2 x 0.1 x 0.4 m column in a
0.8 x 0.1 m tank, no obstacle, 3 layers of PySPH boundary particles), the example's WCSPH scheme
and EPEC integrator, with our c0 = 30 m/s and alpha = 0.1 and a hydrostatic start
(fluid and boundary density from the inverse Tait law, as ours). This script itself is the PySPH
application then (run with PySPH's python: `python run_pysph.py --same-tank-app ...`). Its front is
recorded every 0.005 s as the largest fluid x + dx/2 and compared with Martin & Moyce as
sphdem.analysis.dam_break does for ours.

Timing is PySPH's own "Run took" (the solver loop: it excludes the set-up, in which PySPH generates
and compiles its kernels on first use; a one-step run compiles them first anyway). Neighbours are
counted like the other legs (full list within the 2h support, self excluded) on the initial
particles, which the example's geometry class creates in PySPH's environment.
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from run_liggghts_sph import count_neighbours  # noqa: E402

CODE_NAME = "PySPH"
DEFAULT = "/opt/pysph-venv/bin/pysph"
INSTALL = ("python3 -m venv /opt/pysph-venv && /opt/pysph-venv/bin/pip install numpy Cython Mako compyle "
           "cyarray wheel && /opt/pysph-venv/bin/pip install --no-build-isolation pysph "
           "(or point SPHDEM_PYSPH at an existing pysph script or python)")
EXAMPLE = "pysph.examples.dam_break_3d"
# Geometry of the example (pysph.examples._db_geometry.DamBreak3DGeometry defaults, example's layers).
GEOMETRY = {"case": "SPHERIC Test 2 (Kleefsman et al. 2005), dam_break_3d example",
            "fluid_column_lxwxh_m": [1.228, 1.0, 0.55], "tank_lxwxh_m": [3.22, 1.0, 1.0],
            "obstacle_lxwxh_m": [0.16, 0.4, 0.161], "boundary_layers": 1, "t_final_s": 6.0}

_compiled: set = set()


def python_exe() -> Path | None:
    """The python of PySPH's environment, from $SPHDEM_PYSPH (its pysph script or its python)."""
    given = Path(os.environ.get("SPHDEM_PYSPH", DEFAULT))
    candidates = [given] if given.name.startswith("python") else [given.parent / "python", given.parent / "python3"]
    for c in candidates:
        if c.exists() and os.access(c, os.X_OK):
            probe = subprocess.run([str(c), "-c", "import pysph, pysph.examples.dam_break_3d; print(pysph.__version__)"],
                                   capture_output=True, text=True)
            if probe.returncode == 0:
                return c
    return None


def version(py: Path) -> str:
    return subprocess.run([str(py), "-c", "import pysph; print(pysph.__version__)"],
                          capture_output=True, text=True).stdout.strip()


def _command(py: Path, args: list[str], nice: int) -> list[str]:
    cmd = [str(py), "-m", EXAMPLE] + args
    return (["nice", "-n", str(nice)] + cmd) if nice else cmd


def _env(threads: int) -> dict:
    return dict(os.environ, OMP_NUM_THREADS=str(threads))


def _case_args(dx: float, kernel: str, hdx: float, threads: int) -> list[str]:
    args = ["--dx", str(dx), "--kernel", kernel, "--hdx", str(hdx)]
    return args + (["--openmp"] if threads > 1 else [])


def compile_once(py: Path, kernel: str, hdx: float, threads: int, nice: int) -> float:
    """One step at a coarse dx, so PySPH generates and compiles (and caches) its code before timing."""
    key = (str(py), kernel, threads > 1)
    if key in _compiled:
        return 0.0
    with tempfile.TemporaryDirectory(prefix="pysph_compile_") as tmp:
        t0 = time.perf_counter()
        proc = subprocess.run(_command(py, _case_args(0.08, kernel, hdx, threads)
                                       + ["--max-steps", "1", "--disable-output", "-d", tmp], nice),
                              env=_env(threads), capture_output=True, text=True, cwd=tmp)
        if proc.returncode != 0:
            raise RuntimeError(f"PySPH compile run failed (rc={proc.returncode}):\n{proc.stdout[-2000:]}"
                               f"\n{proc.stderr[-2000:]}")
    _compiled.add(key)
    return time.perf_counter() - t0


_GEOMETRY_SCRIPT = r"""
import sys, numpy as np
from pysph.examples._db_geometry import DamBreak3DGeometry
from pysph.examples import dam_break_3d as ex
dx, hdx, out = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
g = DamBreak3DGeometry(dx=dx, nboundary_layers=ex.nboundary_layers, hdx=hdx, rho0=ex.ro)
arrays = {pa.name: np.c_[pa.x, pa.y, pa.z] for pa in g.create_particles()}
np.savez(out, **arrays)
"""


def initial_neighbours(py: Path, dx: float, hdx: float) -> dict:
    """Full-list neighbours within 2h (self excluded) of the fluid particles at t = 0."""
    with tempfile.TemporaryDirectory(prefix="pysph_geom_") as tmp:
        out = Path(tmp) / "geom.npz"
        subprocess.run([str(py), "-c", _GEOMETRY_SCRIPT, str(dx), str(hdx), str(out)], check=True,
                       capture_output=True, text=True)
        arrays = dict(np.load(out))
    fluid = arrays["fluid"]
    others = [v for k, v in arrays.items() if k != "fluid"]
    allpos = np.concatenate([fluid] + others)
    rc = 2.0 * hdx * dx
    ff = count_neighbours(fluid, rc)
    fa = count_neighbours(allpos, rc)[:len(fluid)]
    return {"fluid_fluid_in_support_mean": float(ff.mean()), "fluid_all_in_support_mean": float(fa.mean()),
            "support_radius": rc, "counts": {k: int(len(v)) for k, v in arrays.items()}}


def _profile(path: Path) -> dict:
    """{function: (calls, seconds)} from PySPH's profile_info.csv (rank 0)."""
    out = {}
    if path.exists():
        with open(path) as fh:
            for row in csv.DictReader(fh):
                out[row["function"]] = (int(row["calls"]), float(row["time"]))
    return out


# --------------------------------------------------------------------------- PySPH on our tank

# Ours: studies/dam_break/scene.json. Column a x W x 2a, tank 4a long; rho0, c0, alpha as ours.
SAME_TANK = {"a": 0.2, "W": 0.1, "H": 0.4, "L": 0.8, "tank_height": 0.45, "rho0": 1000.0, "c0": 30.0,
             "alpha": 0.1, "gamma": 7.0, "g": 9.81, "boundary_layers": 3, "front_interval": 0.005}


def _same_tank_app(argv: list[str]) -> int:
    """The PySPH application for our tank; runs inside PySPH's environment."""
    from pysph.base.kernels import CubicSpline
    from pysph.base.utils import get_particle_array_wcsph
    from pysph.solver.application import Application
    from pysph.sph.integrator import EPECIntegrator
    from pysph.sph.scheme import WCSPHScheme

    c = SAME_TANK

    class SameTank(Application):
        def add_user_options(self, group):
            group.add_argument("--dx", type=float, default=0.01)
            group.add_argument("--hdx", type=float, default=1.2)
            group.add_argument("--t-end", type=float, default=0.3)
            group.add_argument("--front-json", default=None)

        def consume_user_options(self):
            o = self.options
            self.dx, self.hdx, self.h0 = o.dx, o.hdx, o.hdx * o.dx
            self.front, self.next_front = [], 0.0

        def create_scheme(self):
            return WCSPHScheme(["fluid"], ["boundary"], dim=3, rho0=c["rho0"], c0=c["c0"], h0=0.012, hdx=1.2,
                               gz=-c["g"], alpha=c["alpha"], beta=0.0, gamma=c["gamma"], hg_correction=True,
                               tensile_correction=False)

        def configure_scheme(self):
            self.scheme.configure(h0=self.h0, hdx=self.hdx)
            self.scheme.configure_solver(kernel=CubicSpline(dim=3), integrator_cls=EPECIntegrator,
                                         tf=self.options.t_end, dt=0.25 * self.h0 / (1.1 * c["c0"]),
                                         adaptive_timestep=True, pfreq=10 ** 9)

        def create_particles(self):
            # Our lattice: points at (i + 1/2) dx from the tank's corner (walls x = 0, L; y = 0, W; z = 0).
            # Fluid: the points inside the column; boundary: the points outside the tank interior
            # within `boundary_layers` layers of a wall, up to the tank height.
            dx, nl = self.dx, c["boundary_layers"]
            ix = np.arange(-nl, int(np.ceil(c["L"] / dx)) + nl)
            iy = np.arange(-nl, int(np.ceil(c["W"] / dx)) + nl)
            iz = np.arange(-nl, int(np.ceil(c["tank_height"] / dx)))
            x, y, z = (v.ravel() for v in np.meshgrid((ix + 0.5) * dx, (iy + 0.5) * dx, (iz + 0.5) * dx,
                                                       indexing="ij"))
            inside = (x > 0) & (x < c["L"]) & (y > 0) & (y < c["W"]) & (z > 0)
            near = (x > -nl * dx) & (x < c["L"] + nl * dx) & (y > -nl * dx) & (y < c["W"] + nl * dx)
            fluid = (x < c["a"]) & (y < c["W"]) & (z < c["H"]) & inside
            wall = near & ~inside
            rho0, g, H = c["rho0"], c["g"], c["H"]
            B = rho0 * c["c0"] ** 2 / c["gamma"]
            arrays = []
            for name, sel in (("fluid", fluid), ("boundary", wall)):
                depth = np.clip(H - z[sel], 0.0, None)
                if name == "boundary":  # the walls beside and under the column carry its pressure
                    depth[x[sel] > c["a"]] = 0.0
                rho = rho0 * (1.0 + rho0 * g * depth / B) ** (1.0 / c["gamma"])  # hydrostatic (inverse Tait)
                arrays.append(get_particle_array_wcsph(name=name, x=x[sel], y=y[sel], z=z[sel], rho=rho,
                                                       m=rho0 * dx ** 3, h=self.h0))
            return arrays

        def post_step(self, solver):
            if solver.t >= self.next_front * (1 - 1e-9):
                # fluid edge = outermost centre + dx/2, as ours (the wall face is at x = 0)
                self.front.append([float(solver.t), float(self.particles[0].x.max()) + 0.5 * self.dx,
                                   int(solver.count)])
                self.next_front += c["front_interval"]

    app = SameTank(fname="same_tank")
    app.run(argv)
    if app.options.front_json:
        fluid = app.particles[0]
        Path(app.options.front_json).write_text(json.dumps({
            "front": app.front, "steps": int(app.solver.count), "t": float(app.solver.t),
            "n_fluid": int(fluid.get_number_of_particles()),
            "n_boundary": int(sum(pa.get_number_of_particles() for pa in app.particles[1:])),
            "positions_end": np.c_[fluid.x, fluid.y, fluid.z].tolist() if len(fluid.x) < 200_000 else None}))
    return 0


def same_tank_front_error(front: list, dx: float) -> dict:
    """Front (largest fluid x + dx/2) against Martin & Moyce, as sphdem.analysis.dam_break does for ours."""
    sys.path.insert(0, str(HERE.parent / "sph_module" / "python"))
    from sphdem.analysis import dam_break

    a, g = SAME_TANK["a"], SAME_TANK["g"]
    hist = np.array([(t * (2 * g / a) ** 0.5, x / a) for t, x, _ in front])
    cmp = dam_break.compare(hist, dam_break.load_reference())
    return {"front_max_abs_relative_error": cmp["max_abs_relative_error"],
            "front_mean_abs_dZ": float(np.mean(np.abs(np.array(cmp["Z_simulated"]) - np.array(cmp["Z_reference"])))),
            "front_nondim": hist.tolist(), "martin_moyce": cmp}


def run_same_tank(dx: float = 0.01, max_steps: int | None = 300, *, t_end: float = 0.3, hdx: float = 1.2,
                  threads: int = 1, nice: int = 0, timeout: float | None = None) -> dict:
    """PySPH on our tank at our dx: `max_steps` timing steps, or (max_steps None) the full run to t_end
    with the front error against Martin & Moyce."""
    py = python_exe()
    if py is None:
        return not_installed()
    work = Path(tempfile.mkdtemp(prefix="pysph_same_tank_"))
    try:
        def once(steps: int | None) -> tuple[list[str], subprocess.CompletedProcess, float]:
            args = ["--dx", str(dx), "--hdx", str(hdx), "--t-end", str(t_end), "--disable-output", "-d", str(work),
                    "--front-json", str(work / "front.json")] + (["--openmp"] if threads > 1 else [])
            if steps:
                args += ["--max-steps", str(steps)]
            cmd = [str(py), str(Path(__file__).resolve()), "--same-tank-app"] + args
            cmd = (["nice", "-n", str(nice)] + cmd) if nice else cmd
            t0 = time.perf_counter()
            proc = subprocess.run(cmd, env=_env(threads), capture_output=True, text=True, cwd=work, timeout=timeout)
            if proc.returncode != 0:
                raise RuntimeError(f"PySPH same-tank run failed (rc={proc.returncode}):\n{proc.stdout[-2000:]}\n"
                                   f"{proc.stderr[-3000:]}")
            return cmd, proc, time.perf_counter() - t0
        key = (str(py), "same_tank", threads > 1)
        compile_s = 0.0
        if key not in _compiled:  # generate and compile its code before timing
            _, _, compile_s = once(1)
            _compiled.add(key)
        load_before = os.getloadavg()[0]
        cmd, proc, process_wall = once(max_steps)
        info = json.loads((work / "same_tank.info").read_text())
        prof = _profile(work / "profile_info.csv")
        out = json.loads((work / "front.json").read_text())
    finally:
        shutil.rmtree(work, ignore_errors=True)
    steps, wall = out["steps"], float(info["cpu_time"])
    n_fluid, n_boundary = out["n_fluid"], out["n_boundary"]
    evals = prof.get("acceleration_eval_0", (0, 0.0))[0]
    pos = np.array(out["positions_end"]) if out["positions_end"] else None
    result = {
        "code": CODE_NAME, "version": version(py), "case": "same_tank", "dx": dx, "kernel": "CubicSpline", "hdx": hdx,
        "h": hdx * dx, "threads": threads, "n_fluid": n_fluid, "n_boundary": n_boundary, "steps": steps,
        "t_end": out["t"], "mean_dt": out["t"] / steps if steps else None, "wall_s": wall,
        "us_per_fluid_particle_step": 1e6 * wall / (steps * n_fluid),
        "us_per_particle_step_incl_boundary": 1e6 * wall / (steps * (n_fluid + n_boundary)),
        "force_evaluations_per_step": evals / steps if steps else None,
        "compile_run_s": compile_s, "process_wall_s": process_wall,
        "load_average_1min": [load_before, os.getloadavg()[0]],
        "loop_seconds": {k.split(".")[1]: v[1] for k, v in prof.items() if k.endswith(".loop")},
        "neighbours_within_support_mean": (float(count_neighbours(pos, 2 * hdx * dx).mean())
                                           if pos is not None else None),
        "neighbours_note": "last state, fluid particles only, full list within 2h, self excluded (as ours)",
        "geometry": {"case": "our dam break tank and lattice, PySPH boundary particles", **SAME_TANK},
        "settings": {"scheme": f"WCSPH (continuity density, Tait gamma 7, c0 = {SAME_TANK['c0']} m/s, Monaghan "
                               f"alpha {SAME_TANK['alpha']}, XSPH, hg_correction), hydrostatic start",
                     "integrator": "EPEC, adaptive dt", "command": " ".join(cmd)},
    }
    if max_steps is None and out["front"]:
        result.update(same_tank_front_error(out["front"], dx))
    return result


def not_installed() -> dict:
    return {"code": CODE_NAME, "error": f"pysph not installed: {INSTALL}"}


def run(dx: float = 0.04, max_steps: int = 300, *, kernel: str = "CubicSpline", hdx: float = 1.2,
        threads: int = 1, nice: int = 0, neighbours: bool = True, timeout: float | None = None) -> dict:
    """Time `max_steps` steps of PySPH's dam_break_3d at spacing dx; returns the benchmark record."""
    py = python_exe()
    if py is None:
        return not_installed()
    compile_s = compile_once(py, kernel, hdx, threads, nice)
    work = Path(tempfile.mkdtemp(prefix="pysph_run_"))
    try:
        args = _case_args(dx, kernel, hdx, threads) + ["--max-steps", str(max_steps), "--disable-output",
                                                        "-d", str(work)]
        cmd = _command(py, args, nice)
        load_before = os.getloadavg()[0]
        cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, env=_env(threads), capture_output=True, text=True, cwd=work, timeout=timeout)
        process_wall = time.perf_counter() - t0
        cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        if proc.returncode != 0:
            raise RuntimeError(f"PySPH failed (rc={proc.returncode}):\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")
        info = json.loads((work / "dam_break_3d.info").read_text())
        prof = _profile(work / "profile_info.csv")
        text = proc.stdout
    finally:
        shutil.rmtree(work, ignore_errors=True)
    counts = {m.group(1): int(m.group(2)) for m in re.finditer(r"^\s+(\w+): (\d+)$", text, re.M)}
    n_fluid = counts.get("fluid", 0)
    n_boundary = counts.get("boundary", 0) + counts.get("obstacle", 0)
    steps = prof.get("Integrator.stage1", (max_steps, 0.0))[0]
    wall = float(info["cpu_time"])  # PySPH's "Run took": the solver loop, wall clock
    setup = re.search(r"Setup took: ([\d.]+)", text)
    evals = prof.get("acceleration_eval_0", (0, 0.0))[0]
    loops = {k.split(".")[1]: v[1] for k, v in prof.items() if k.endswith(".loop")}
    result = {
        "code": CODE_NAME, "version": version(py), "example": EXAMPLE, "dx": dx, "kernel": kernel, "hdx": hdx,
        "h": hdx * dx, "threads": threads, "n_fluid": n_fluid, "n_boundary": n_boundary,
        "n_boundary_by_array": {k: v for k, v in counts.items() if k not in ("fluid", "Total")},
        "steps": steps, "wall_s": wall,
        "us_per_fluid_particle_step": 1e6 * wall / (steps * n_fluid),
        "us_per_particle_step_incl_boundary": 1e6 * wall / (steps * (n_fluid + n_boundary)),
        "force_evaluations_per_step": evals / steps if steps else None,
        "setup_s": float(setup.group(1)) if setup else None, "compile_run_s": compile_s,
        "process_wall_s": process_wall,
        "process_cpu_s": (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime),
        "load_average_1min": [load_before, os.getloadavg()[0]],
        "loop_seconds": loops,
        "geometry": GEOMETRY,
        "front_error": None,
        "front_error_note": ("not computed: the example's column (1.228 m wide, 0.55 m high, n^2 = 0.45, obstacle "
                             "downstream, 6 s run) is not Martin & Moyce's n^2 = 2 column"),
        "settings": {"scheme": "WCSPH (continuity density, Tait gamma 7, c0 = 32.9 m/s, Monaghan alpha 0.25, "
                               "XSPH, hg_correction)", "integrator": "EPEC, adaptive dt",
                     "command": " ".join(cmd)},
    }
    if neighbours:
        nb = initial_neighbours(py, dx, hdx)
        result["neighbours_within_support_mean"] = nb["fluid_fluid_in_support_mean"]
        result["neighbours_within_support_incl_boundary_mean"] = nb["fluid_all_in_support_mean"]
        result["neighbours_note"] = "t = 0 lattice, full list within 2h, self excluded, mean over fluid particles"
    return result


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--same-tank-app"]:  # inside PySPH's environment
        return _same_tank_app(argv[1:])
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--dx", type=float, default=0.04)
    p.add_argument("--max-steps", type=int, default=300)
    p.add_argument("--kernel", default="CubicSpline")
    p.add_argument("--hdx", type=float, default=1.2)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--nice", type=int, default=0, help="niceness for PySPH (0: none)")
    p.add_argument("--json", type=Path, default=None, help="write the result here")
    p.add_argument("--case", choices=("example", "same_tank"), default="example",
                   help="PySPH's dam_break_3d example, or PySPH on our tank (see the module doc)")
    p.add_argument("--full", action="store_true", help="same_tank: run to t = 0.3 s, with the front error")
    args = p.parse_args(argv)
    if args.case == "same_tank":
        res = run_same_tank(args.dx, None if args.full else args.max_steps, hdx=args.hdx, threads=args.threads,
                            nice=args.nice)
    else:
        res = run(args.dx, args.max_steps, kernel=args.kernel, hdx=args.hdx, threads=args.threads, nice=args.nice)
    if args.json:
        args.json.write_text(json.dumps(res, indent=1) + "\n")
    if "error" in res:
        print(res["error"])
        return 2
    print(f"{res['code']} {res['version']}: {res['n_fluid']} fluid + {res['n_boundary']} boundary, dx={res['dx']}, "
          f"{res['steps']} steps in {res['wall_s']:.2f} s: {res['us_per_fluid_particle_step']:.3f} us per fluid "
          f"particle-step ({res['us_per_particle_step_incl_boundary']:.3f} incl. boundary); neighbours in 2h "
          f"{res.get('neighbours_within_support_mean', float('nan')):.1f} fluid, "
          f"{res.get('neighbours_within_support_incl_boundary_mean') or float('nan'):.1f} incl. boundary")
    if "front_max_abs_relative_error" in res:
        print(f"  to t = {res['t_end']:.3f} s: {res['steps']} steps, mean dt {res['mean_dt']:.3g} s, front error "
              f"{100 * res['front_max_abs_relative_error']:.1f} % (max |dZ|/Z vs Martin & Moyce), "
              f"mean |dZ| {res['front_mean_abs_dZ']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
