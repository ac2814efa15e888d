#!/usr/bin/python3
"""Reference run of LIGGGHTS 3.8's own SPH on the 3-D dam break, for comparison with sphdem.

Usage:
    /usr/bin/python3 benchmarks/run_liggghts_sph.py --dx 0.01 --t-end 0.3 --json out.json \
        [--ranks 1] [--max-steps N]

or, from another benchmark script (with benchmarks/ on sys.path):
    from run_liggghts_sph import run
    result = run(dx=0.01, t_end=0.3)

The case is Martin & Moyce (1952) with n^2 = 2: a water column x in [0, a], y in [0, W],
z in [0, 2a] (a = 0.2 m, W = 0.1 m) in a tank x in [0, 4a] with a lid at z = 0.6 m.
Particles sit on a simple cubic lattice at (i + 1/2) dx.  Numerical choices and why:

* Kernel: LIGGGHTS' cubic spline is the standard M4 spline in s = r/h with support 2h
  (sph_kernel_cubicspline_cut() returns 2), so h = 1.2 dx gives the 2.4 dx support
  radius our engine uses.  This is *not* the LAMMPS USER-SPH convention (h = support).
* Density: continuity equation + Shepard re-normalisation every 30 steps.  Summation
  (fix sph/density/summation) is available with --density summation, but LIGGGHTS cannot
  clamp negative Tait pressure: the kernel deficit at the free surface and at the
  particle-free walls gives p ~ -1e5 Pa there (-B = -1.3e5 Pa), the column snaps at the
  start and its front runs ~0.15 a ahead of the continuity run within 0.02 s.
* Walls: plain repulsive fix wall/region (9-3, purely repulsive), because LIGGGHTS
  3.8.0's fix wall/region/sph and fix wall/sph abort in init ("No sph kernel for fixes
  is set.").  The wall strength scales with rho0 g H dx^3 so the same relative
  penetration results at every resolution (a per-particle force must carry the weight
  of a column of particles whose mass scales with dx^3).
* Start: hydrostatic density from the inverse Tait law, zero velocity.
* Time step: dt = 0.1 h / c0, not 0.25 h / c0 (see DamBreakCase.cfl for why).
* Surge front: see surge_front() below.

Timing comes from LIGGGHTS' own "Loop time", minus its output time (the position dumps
are our diagnostics, not solver cost).  The machine is shared, so LIGGGHTS runs under
`nice`; the 1-minute load average before and after the run and the CPU time of the
LIGGGHTS process are recorded too, to tell solver cost from time lost to other jobs.
"""
from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import re
import resource
import shutil
import string
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
TEMPLATE = HERE / "liggghts_sph" / "dam_break.in.template"
MARTIN_MOYCE = HERE.parent / "studies" / "dam_break" / "reference" / "martin-moyce-1952-a2.25in.csv"
LIGGGHTS = "/usr/bin/liggghts"
CODE_NAME = "liggghts-3.8-sph"


@dataclass(frozen=True)
class DamBreakCase:
    """Physical and numerical parameters; derived quantities are properties."""

    dx: float = 0.01
    a: float = 0.2            # column base width [m]
    width: float = 0.1        # tank / column extent in y [m]
    tank_length: float = 0.8  # 4a
    lid: float = 0.6          # height of the tank lid [m]
    g: float = 9.81
    rho0: float = 1000.0
    c0: float = 30.0
    gamma: float = 7.0
    alpha: float = 0.1        # Monaghan artificial viscosity
    beta: float = 0.0
    h_over_dx: float = 1.2    # LIGGGHTS smoothing length h; support radius is 2h
    # dt = cfl * h / c0.  0.25 (1e-4 s at dx = 0.01) blows up within ~300 steps even for
    # a column at rest: fix nve/sph advances density by a full forward-Euler step, which
    # the artificial viscosity cannot damp at that size.  0.15 survives the dam break but
    # with 10 % density noise and 6 m/s particle spikes; 0.1 keeps rho within +-2 %
    # and the total energy monotonically decreasing.
    cfl: float = 0.1
    skin_over_h: float = 0.25
    shepard_every: int = 30
    # Wall strength in units of rho0 g H dx^3; 1 keeps the hydrostatic penetration of the
    # bottom layer at ~0.01 dx (column at rest, dx = 0.01).
    wall_strength: float = 1.0
    dump_interval: float = 0.02  # simulated seconds between position dumps

    @property
    def column_height(self) -> float:
        return 2.0 * self.a

    @property
    def h(self) -> float:
        return self.h_over_dx * self.dx

    @property
    def support(self) -> float:
        return 2.0 * self.h

    @property
    def B(self) -> float:
        return self.rho0 * self.c0**2 / self.gamma

    @property
    def dt(self) -> float:
        return self.cfl * self.h / self.c0

    @property
    def column_extent(self) -> tuple[float, float, float]:
        """Whole lattice cells that fit in a x W x 2a (equal to it when dx divides all three).

        A site closer than dx/2 to a wall would start inside the wall force's range and be
        shot off (at dx = 0.0046 the last y site sits 0.24 dx from the wall), so partial
        cells are left empty instead.  The 1e-9 absorbs 0.2/0.01 = 19.999...
        """
        def whole(length: float) -> float:
            return math.floor(length / self.dx + 1e-9) * self.dx
        return whole(self.a), whole(self.width), whole(self.column_height)


# --------------------------------------------------------------------------- input


class _AtTemplate(string.Template):
    # LIGGGHTS itself uses ${name}, so the Python placeholders are @{name}.
    delimiter = "@"


def _density_fixes(case: DamBreakCase, density: str) -> str:
    if density == "summation":
        return "fix             density all sph/density/summation sphkernel cubicspline"
    if density == "continuity":
        return ("fix             density all sph/density/continuity sphkernel cubicspline\n"
                f"fix             shepard all sph/density/corr shepard every {case.shepard_every}"
                " sphkernel cubicspline")
    raise ValueError(f"unknown density method {density!r}")


def particle_mass(case: DamBreakCase, density: str) -> float:
    """rho0 dx^3, corrected for summation so the lattice interior sums to exactly rho0."""
    m = case.rho0 * case.dx**3
    if density == "summation":
        # The spline summed over a cubic lattice with h = 1.2 dx is 1.0008 / dx^3, enough
        # to put ~700 Pa of spurious pressure into a fluid at rest.
        m /= _lattice_kernel_sum(case.h_over_dx)
    return m


def _lattice_kernel_sum(h_over_dx: float) -> float:
    r = np.arange(-3, 4)
    X, Y, Z = np.meshgrid(r, r, r, indexing="ij")
    s = np.sqrt(X**2 + Y**2 + Z**2) / h_over_dx
    # Same constant as LIGGGHTS' sph_kernel_cubicspline (0.079577 ~ 1/4pi).
    w = np.where(s < 1.0, (2 - s)**3 - 4 * (1 - s)**3, np.where(s < 2.0, (2 - s)**3, 0.0))
    return float(0.079577 * w.sum() / h_over_dx**3)


def build_input(case: DamBreakCase, n_steps: int, dump_file: str, density: str = "continuity",
                sort_every: int = 1000) -> str:
    dump_every = max(1, round(case.dump_interval / case.dt))
    # The 9-3 wall is purely repulsive when cut at its minimum r_c = (2/5)^(1/6) sigma.
    wall_rc = 0.5 * case.dx
    wall_sigma = wall_rc / (0.4 ** (1.0 / 6.0))
    wall_eps = case.wall_strength * case.rho0 * case.g * case.column_height * case.dx**3
    margin = 2.0 * case.dx
    col_x, col_y, col_z = case.column_extent
    values = dict(
        dx=case.dx, h=case.h, skin=case.skin_over_h * case.h, mass=particle_mass(case, density),
        rho0=case.rho0, g=case.g, B=case.B, gamma=case.gamma, c0=case.c0,
        alpha=case.alpha, beta=case.beta, eta2=0.01 * case.h**2,
        col_x=col_x, col_y=col_y, col_z=col_z, tank_x=case.tank_length,
        tank_y=case.width, tank_z=case.lid,
        box_xlo=-margin, box_xhi=case.tank_length + margin, box_ylo=-margin,
        box_yhi=case.width + margin, box_zlo=-margin, box_zhi=case.lid + margin,
        wall_eps=wall_eps, wall_sigma=wall_sigma, wall_rc=wall_rc,
        density_fixes=_density_fixes(case, density), dt=case.dt, n_steps=n_steps,
        dump_every=dump_every, dump_file=dump_file,
        thermo_every=max(1, n_steps // 10), sort_every=sort_every,
    )
    # repr keeps full float precision in the input file.
    values = {k: (repr(v) if isinstance(v, float) else str(v)) for k, v in values.items()}
    return _AtTemplate(TEMPLATE.read_text()).substitute(values)


# --------------------------------------------------------------------------- log & dumps

_FLOAT = r"([-+0-9.eE]+)"


def parse_log(text: str) -> dict:
    m = re.search(rf"Loop time of {_FLOAT} on (\d+) procs for (\d+) steps with (\d+) atoms", text)
    if not m:
        raise RuntimeError("no 'Loop time' line in the LIGGGHTS log; the run did not finish")
    out = dict(loop_time_s=float(m.group(1)), procs=int(m.group(2)), steps=int(m.group(3)),
               atoms=int(m.group(4)))
    for key, label in [("pair", "Pair"), ("neigh", "Neigh"), ("comm", "Comm"),
                       ("output", "Outpt"), ("other", "Other")]:
        mm = re.search(rf"{label}\s+time \(%\) = {_FLOAT}", text)
        out[f"{key}_s"] = float(mm.group(1)) if mm else None
    # LIGGGHTS prints the statistics once per list; the first block is the pair list.
    for key, pattern in [("total_neighbours", rf"Total # of neighbors = {_FLOAT}"),
                         ("ave_neighs_per_atom", rf"Ave neighs/atom = {_FLOAT}"),
                         ("neighbour_builds", r"Neighbor list builds = (\d+)"),
                         ("dangerous_builds", r"Dangerous builds = (\d+)")]:
        mm = re.search(pattern, text)
        out[key] = float(mm.group(1)) if mm else None
    return out


def read_dump(path: Path) -> list[tuple[int, np.ndarray]]:
    """(step, positions[N, 3]) for every frame of a LAMMPS custom dump 'id x y z'."""
    frames = []
    with open(path) as fh:
        lines = fh.read().splitlines()
    i = 0
    while i < len(lines):
        if lines[i].startswith("ITEM: TIMESTEP"):
            step = int(lines[i + 1])
            n = int(lines[i + 3])
            assert lines[i + 8].startswith("ITEM: ATOMS")
            block = lines[i + 9:i + 9 + n]
            data = np.array(" ".join(block).split(), dtype=float).reshape(n, 4)
            frames.append((step, data[:, 1:4]))
            i += 9 + n
        else:
            i += 1
    return frames


# --------------------------------------------------------------------------- analysis


def count_neighbours(pos: np.ndarray, rc: float) -> np.ndarray:
    """Full-list neighbour count within rc (self excluded) by a linked-cell sweep.

    O(N): cells of side rc, so all partners of a particle lie in the 27 cells around it.
    Each offset is one vectorised pass over (particle, candidate) pairs.
    """
    n = len(pos)
    cell = np.floor((pos - pos.min(axis=0)) / rc).astype(np.int64)
    dims = cell.max(axis=0) + 1
    key = (cell[:, 0] * dims[1] + cell[:, 1]) * dims[2] + cell[:, 2]
    order = np.argsort(key, kind="stable")
    key_s, pos_s, cell_s = key[order], pos[order], cell[order]
    n_cells = int(dims.prod())
    cell_start = np.searchsorted(key_s, np.arange(n_cells))
    cell_count = np.bincount(key_s, minlength=n_cells)
    rc2 = rc * rc
    counts = np.zeros(n, dtype=np.int64)
    for off in itertools.product((-1, 0, 1), repeat=3):
        nb = cell_s + np.array(off)
        ok = np.all((nb >= 0) & (nb < dims), axis=1)
        i_idx = np.nonzero(ok)[0]
        nb_key = (nb[i_idx, 0] * dims[1] + nb[i_idx, 1]) * dims[2] + nb[i_idx, 2]
        c = cell_count[nb_key]
        total = int(c.sum())
        if total == 0:
            continue
        rep_i = np.repeat(i_idx, c)
        within = np.arange(total) - np.repeat(np.cumsum(c) - c, c)
        j_idx = np.repeat(cell_start[nb_key], c) + within
        d2 = np.sum((pos_s[rep_i] - pos_s[j_idx])**2, axis=1)
        hit = (d2 < rc2) & (rep_i != j_idx)
        counts += np.bincount(rep_i[hit], minlength=n)
    out = np.empty(n, dtype=np.int64)
    out[order] = counts
    return out


# Front definition (documented in the JSON too): the largest x of particles that
#  - lie in the bottom layer z < max(0.1 a, 3 dx): the surge tip runs along the floor,
#    and this keeps later splash off the walls out of the measure;
#  - have at least FRONT_MIN_NEIGHBOURS neighbours within the support radius: a lone
#    particle shot ahead is not fluid (a one-layer sheet tip still has ~10);
# plus dx/2, the half spacing the fluid extends beyond its outermost particle centres,
# so that x_front(0) is the column width (a when dx divides a).
FRONT_MIN_NEIGHBOURS = 5


def surge_front(pos: np.ndarray, counts: np.ndarray, case: DamBreakCase) -> float:
    z_cut = max(0.1 * case.a, 3.0 * case.dx)
    sel = (pos[:, 2] < z_cut) & (counts >= FRONT_MIN_NEIGHBOURS)
    if not np.any(sel):
        return float("nan")
    return float(pos[sel, 0].max() + 0.5 * case.dx)


def compare_martin_moyce(front_nd: list[list[float]], csv_path: Path = MARTIN_MOYCE) -> dict:
    """Mean |Z_sim - Z_exp| at the experimental T inside the simulated time range."""
    data = np.loadtxt(csv_path, delimiter=",", skiprows=1)
    sim = np.array(front_nd)
    T_exp, Z_exp = data[:, 0], data[:, 1]
    inside = (T_exp >= sim[0, 0]) & (T_exp <= sim[-1, 0])
    Z_sim = np.interp(T_exp[inside], sim[:, 0], sim[:, 1])
    diffs = Z_sim - Z_exp[inside]
    return dict(
        reference=str(csv_path), n_points=int(inside.sum()),
        mean_abs_dZ=float(np.mean(np.abs(diffs))) if inside.any() else None,
        points=[[float(t), float(ze), float(zs)]
                for t, ze, zs in zip(T_exp[inside], Z_exp[inside], Z_sim)],
    )


# --------------------------------------------------------------------------- driver


def _command(ranks: int, input_name: str, log_name: str, nice: int) -> tuple[list[str], dict]:
    env = dict(os.environ)
    # Line-buffered stdout: on an error LIGGGHTS calls MPI_Abort, which discards a block
    # buffer, so without stdbuf the "ERROR: ..." line never reaches screen.txt.
    cmd = ["stdbuf", "-oL", "-eL", LIGGGHTS, "-in", input_name, "-log", log_name]
    if ranks > 1:
        cmd = ["mpirun", "-np", str(ranks), "--bind-to", "none"] + cmd
        if os.geteuid() == 0:
            env.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    if nice:
        cmd = ["nice", "-n", str(nice)] + cmd
    return cmd, env


def run(dx: float, t_end: float, ranks: int = 1, max_steps: int | None = None, *,
        density: str = "continuity", nice: int = 10, sort_every: int = 1000,
        workdir: str | os.PathLike | None = None, keep: bool = False,
        reference: Path | None = MARTIN_MOYCE, timeout: float | None = None) -> dict:
    """Run the dam break in LIGGGHTS and return the benchmark record (see module doc)."""
    case = DamBreakCase(dx=dx)
    n_steps = int(math.ceil(t_end / case.dt - 1e-9))
    if max_steps is not None:
        n_steps = min(n_steps, int(max_steps))

    own_dir = workdir is None
    work = Path(tempfile.mkdtemp(prefix="liggghts_sph_")) if own_dir else Path(workdir)
    work.mkdir(parents=True, exist_ok=True)
    try:
        (work / "in.dam_break").write_text(
            build_input(case, n_steps, "frames.dump", density, sort_every))
        cmd, env = _command(ranks, "in.dam_break", "log.liggghts", nice)
        load_before = os.getloadavg()[0]
        cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        # Screen output goes to a file rather than "-screen none", which has been seen to
        # crash LIGGGHTS in mesh runs.
        with open(work / "screen.txt", "w") as screen:
            proc = subprocess.run(cmd, cwd=work, env=env, stdout=screen,
                                  stderr=subprocess.STDOUT, timeout=timeout)
        process_wall = time.perf_counter() - t0
        cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        # CPU seconds of LIGGGHTS (all ranks, set-up included): on the shared 2-core box
        # this is steadier than the wall-clock loop time when another job competes.
        process_cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
        load_after = os.getloadavg()[0]
        log_text = (work / "log.liggghts").read_text() if (work / "log.liggghts").exists() else ""
        if proc.returncode != 0 or re.search(r"^ERROR", log_text, re.M):
            tail = (work / "screen.txt").read_text()[-3000:]
            raise RuntimeError(f"LIGGGHTS failed (rc={proc.returncode}) in {work}:\n{tail}")
        stats = parse_log(log_text)
        frames = read_dump(work / "frames.dump")
    finally:
        if own_dir and not keep:
            shutil.rmtree(work, ignore_errors=True)

    n = stats["atoms"]
    steps = stats["steps"]
    solver_s = stats["loop_time_s"] - (stats["output_s"] or 0.0)

    front, front_nd, front_raw, nb_means = [], [], [], []
    t_scale = math.sqrt(2.0 * case.g / case.a)
    for step, pos in frames:
        counts = count_neighbours(pos, case.support)
        nb_means.append(float(counts.mean()))
        t = step * case.dt
        xf = surge_front(pos, counts, case)
        front.append([t, xf])
        front_raw.append([t, float(pos[:, 0].max() + 0.5 * case.dx)])
        front_nd.append([t * t_scale, xf / case.a])

    half_skin = stats["ave_neighs_per_atom"]
    result = dict(
        code=CODE_NAME,
        n_particles=n,
        dx=dx,
        h_support=case.support,
        h_liggghts=case.h,
        dt=case.dt,
        steps=steps,
        t_end=steps * case.dt,
        ranks=stats["procs"],
        wall_s=stats["loop_time_s"],
        solver_s=solver_s,
        us_per_particle_step=1e6 * solver_s / (n * steps),
        us_per_particle_step_incl_output=1e6 * stats["loop_time_s"] / (n * steps),
        ms_per_step=1e3 * solver_s / steps,
        timing_breakdown_s={k: stats[f"{k}_s"]
                            for k in ("pair", "neigh", "comm", "output", "other")},
        process_wall_s=process_wall,
        process_cpu_s=process_cpu,
        cpu_us_per_particle_step=1e6 * process_cpu / (n * steps),
        load_average_1min=[load_before, load_after],
        neighbours_per_particle=dict(
            # LIGGGHTS "Ave neighs/atom": pair half list (each pair once) out to 2h + skin,
            # at the last neighbour build.
            liggghts_half_list_with_skin=half_skin,
            liggghts_as_full_list_with_skin=2.0 * half_skin if half_skin is not None else None,
            # The same scaled to the support sphere, assuming uniform density.
            liggghts_as_full_list_in_support_estimate=(
                2.0 * half_skin * (case.support / (case.support + case.skin_over_h * case.h))**3
                if half_skin is not None else None),
            # Exact full-list counts within 2h (self excluded) from the dumped positions.
            full_list_in_support_t0=nb_means[0] if nb_means else None,
            full_list_in_support_last=nb_means[-1] if nb_means else None,
            full_list_in_support_mean=float(np.mean(nb_means)) if nb_means else None,
            skin=case.skin_over_h * case.h,
        ),
        neighbour_builds=stats["neighbour_builds"],
        dangerous_builds=stats["dangerous_builds"],
        front=front,
        front_nondim=front_nd,
        front_raw_max=front_raw,  # same without the height / neighbour filter
        front_definition=(
            "x_front = max x of particles with z < max(0.1 a, 3 dx) and >= "
            f"{FRONT_MIN_NEIGHBOURS} neighbours within 2h, plus dx/2; "
            "T = t sqrt(2 g / a), Z = x_front / a, a = 0.2 m"),
        settings=dict(asdict(case), density=density, wall="fix wall/region lj93 (repulsive)",
                      B=case.B, eta2=0.01 * case.h**2, mass=particle_mass(case, density),
                      sort_every=sort_every, nice=nice, command=" ".join(cmd)),
    )
    if keep or not own_dir:
        result["workdir"] = str(work)
    if reference is not None and Path(reference).exists() and len(front_nd) > 1:
        result["martin_moyce"] = compare_martin_moyce(front_nd, Path(reference))
    return result


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--dx", type=float, default=0.01)
    p.add_argument("--t-end", type=float, default=0.3)
    p.add_argument("--ranks", type=int, default=1)
    p.add_argument("--max-steps", type=int, default=None)
    p.add_argument("--json", type=Path, default=None, help="write the result here")
    p.add_argument("--density", choices=("continuity", "summation"), default="continuity")
    p.add_argument("--nice", type=int, default=10, help="niceness for LIGGGHTS (0: none)")
    p.add_argument("--sort-every", type=int, default=1000,
                   help="LIGGGHTS spatial sort interval in steps (0: off)")
    p.add_argument("--workdir", type=Path, default=None,
                   help="run here and keep the files (default: a deleted temp dir)")
    p.add_argument("--reference", type=Path, default=MARTIN_MOYCE)
    args = p.parse_args(argv)

    res = run(args.dx, args.t_end, args.ranks, args.max_steps, density=args.density,
              nice=args.nice, sort_every=args.sort_every, workdir=args.workdir,
              reference=args.reference)
    if args.json:
        args.json.write_text(json.dumps(res, indent=1) + "\n")
    nb = res["neighbours_per_particle"]
    print(f"{res['code']}: N={res['n_particles']} dx={res['dx']} dt={res['dt']:.3g} "
          f"steps={res['steps']} ranks={res['ranks']}")
    print(f"  loop {res['wall_s']:.2f} s (solver {res['solver_s']:.2f} s): "
          f"{res['ms_per_step']:.2f} ms/step, {res['us_per_particle_step']:.3f} us/particle-step"
          f"  [load avg {res['load_average_1min'][0]:.2f} -> {res['load_average_1min'][1]:.2f}]")
    print(f"  process CPU {res['process_cpu_s']:.2f} s: "
          f"{res['cpu_us_per_particle_step']:.3f} CPU-us/particle-step (all ranks, incl. set-up)")
    print(f"  neighbours: LIGGGHTS half+skin {nb['liggghts_half_list_with_skin']}, "
          f"full in 2h: t0 {nb['full_list_in_support_t0']:.1f}, "
          f"last {nb['full_list_in_support_last']:.1f}, mean {nb['full_list_in_support_mean']:.1f}")
    for (t, x), (T, Z) in zip(res["front"], res["front_nondim"]):
        print(f"  t={t:.3f} s  x_front={x:.4f} m   T={T:.3f}  Z={Z:.3f}")
    mm = res.get("martin_moyce")
    if mm:
        if mm["mean_abs_dZ"] is None:
            print("  Martin & Moyce: no experimental T inside the simulated range")
        else:
            print(f"  Martin & Moyce (a=2.25 in): mean |dZ| = {mm['mean_abs_dZ']:.3f} "
                  f"over {mm['n_points']} points")
            for T, ze, zs in mm["points"]:
                print(f"    T={T:.3f}  Z_exp={ze:.3f}  Z_sim={zs:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
