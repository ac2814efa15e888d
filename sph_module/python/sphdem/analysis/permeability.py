"""Darcy permeability that the SPH-DEM coupling gives to a fixed bed of spheres.

Set-up. A fully periodic cube of liquid (no walls) holds spheres fixed (velocity 0) on a simple cubic
('sc', Phi = (4/3) pi R^3 / a^3) or body-centred cubic ('bcc', Phi = 2 (4/3) pi R^3 / a^3) lattice of
constant a, chosen from the target solid fraction Phi. The liquid lattice points that the spheres displace
are removed by the scene machinery (scene key solids.lattices with solids.fixed, sphdem/liquid/build.py
`_outside_solids`), so the liquid fills the pore space only. The liquid is driven along x by a uniform body
force g_x (scene gravity [g_x, 0, 0]); drag and viscosity use the implicit solve (scene key
liquid.viscosity_solver = 'implicit'), so the strong drag of a dense bed does not hold the step below the
acoustic one. The box is the smallest holding whole lattice cells and at least 6h per axis (the coupling
needs 4h, the liquid's neighbour list 3 x 2h: MIN_BOX_OVER_H); dx is then adjusted (by a few %) so that the
box holds whole liquid layers, and the actual dx is reported.

Darcy with a body force. In a periodic box there is no mean pressure gradient (the pressure is periodic);
the body force on the liquid stands in for it: Darcy's q = (k / mu) (rho g_x - dP/dx) becomes

    q = k g_x / nu    ->    k = q nu / g_x    [m^2],

with q = (1 - Phi) <u_x> the superficial velocity and <u_x> the interstitial mean, total liquid x-momentum
/ liquid mass (Phi: the geometric solid fraction). Reported against Kozeny-Carman,

    k_KC = R^2 (1 - Phi)^3 / (45 Phi^2) = d^2 (1 - Phi)^3 / (180 Phi^2).

Also reported: k_drag = (1 - Phi) nu / Gamma, the permeability the bed would have if the liquid moved
uniformly, from the mean drag rate Gamma = sum_s K_s / M (K_s: the coupling's drag coefficient of sphere
s, M: the liquid mass), and Phi_i of eq 20 (coupling.solid_fraction) at the liquid particles.

Protocol (why it is not a fixed-lattice, small-force measurement). The coupling's drag on a liquid particle
depends strongly on where it sits between the spheres, and the liquid does not stay on its lattice: eq 15
starts it at 0.8-1.3 rho0 where the liquid and sphere lattices do not match, and it rearranges. Measured
with the coupling of d1f555f (eq 7 x lambda, k_visc = 4.34, C = 70.9 m^2): relaxing at rest changes Gamma
by -18 to +12 %, and by how much depends on how fast it relaxes; 0.15 h of flow past the spheres changes
it by up to 25 %; and under a very small drive (g a / c0^2 <= 1e-4) the flow at Phi = 0.65 stalls (the
eq 6 pressure of the spheres holds the liquid in the throats) while at 1e-2 it flows at 0.94 g / Gamma. A
linear-response measurement on the built or on the relaxed lattice is therefore not reproducible to better
than 20-50 %. Measured here instead is the statistically steady flow through the bed: driven from the
built lattice, the first `transient_h` h of displacement are discarded, then <u_x> is averaged in blocks
of one lattice constant of displacement (the period of the bed along x); steady when, over the later half
of the blocks (at least `min_blocks`), the standard error of the block means is below `tolerance`
(relative) and a trend fitted over them is below `tolerance` or not significant. The answer then does not
depend on the start (measured: the same to 5 % with and without a relaxation at rest first).

Numbers. The drive is set by two dimensionless numbers: Mach Ma = <u_x> / c0 (default 0.005; the fastest
particle, reported as mach_max, reaches 0.005-0.016) and the compressibility eps = g_x a / c0^2 (the density
change that a pressure gradient rho g_x would make over one lattice cell; default 0.005). With the Darcy
estimate <u_x> = g_x / Gamma they give c0 = Ma a Gamma / eps and g_x = eps c0^2 / a. The liquid moves
0.25 h Ma per (acoustic) step, so a measurement takes (transient_h + min_blocks a / h) / (0.25 Ma) steps or
more: 4,500-17,000 measured. Inertia: its ratio to the drag is St = <u_x> / (Gamma a) = Ma^2 / eps ~ 0.005,
so the flow is drag dominated (Stokes in the sense that matters for this model). The Reynolds number
Re = q R / nu is reported too; it is scale-free here, Re = (1 - Phi) Ma^2 a R Gamma / (eps nu) with
Gamma / nu set by the geometry and the coupling constants: 1-64 with the strong drag of d1f555f (Re < 0.1
would need Ma < 5e-4: ten times more steps, in the small-drive regime where the flow stalls), 0.1-0.6 with
the per-sphere Kozeny-Carman drag of c04ef9d. Pass `sound_speed` and `g` to set the drive directly.

    /usr/bin/python3 -m sphdem.analysis.permeability --phi 0.4 0.5 0.6 --dx-over-r 1 1.5 2 --processes 2
    OMP_NUM_THREADS=1 /usr/bin/python3 -m sphdem.analysis.permeability --phi 0.5 --darcy-constant 8.07e-7 \
        --json out.json

A bed of a few hundred particles runs fastest on one OpenMP thread (measure_many, --processes); with the
coupling of Dec 2026 a step costs 0.7 ms at dx = R and 3.5 ms at dx = 2R (the coupling's pair search and
sums are 55-65 % of it: ~45 spheres within 2h of each liquid particle there), 5-20 s per bed.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time as wallclock

import numpy as np

from sphdem import _core, scene as scene_mod
from sphdem.liquid.build import FLUID, make_config, make_particles
from sphdem.coupling.setup import make_coupling
from sphdem.scene.solids import sphere_list

SPHERES_PER_CELL = {"sc": 1, "bcc": 2}
MAX_PHI = {"sc": math.pi / 6, "bcc": math.sqrt(3) * math.pi / 8}  # touching spheres


def kozeny_carman(phi: float, radius: float) -> float:
    """k_KC = R^2 (1 - Phi)^3 / (45 Phi^2) [m^2] (Kozeny-Carman with the constant 180 on d^2)."""
    return radius ** 2 * (1 - phi) ** 3 / (45 * phi ** 2)


def lattice_constant(phi: float, radius: float, lattice: str = "bcc") -> float:
    """Cubic cell side a [m] that gives solid fraction phi with spheres of `radius` on the lattice."""
    if lattice not in SPHERES_PER_CELL:
        raise ValueError(f"lattice {lattice!r}: must be one of {sorted(SPHERES_PER_CELL)}")
    if not 0 < phi < MAX_PHI[lattice]:
        raise ValueError(f"phi = {phi}: a {lattice} lattice of non-overlapping spheres holds 0 < phi < "
                         f"{MAX_PHI[lattice]:.4f}")
    return (SPHERES_PER_CELL[lattice] * 4 / 3 * math.pi * radius ** 3 / phi) ** (1 / 3)


# Shortest periodic axis in units of h. The coupling needs 4h (one minimum image within its 2h support);
# the liquid's neighbour list needs 3 cells of 2h + skin (sph_module/src/neighbour_list.cpp), i.e. 6h
# with the skin that box() leaves (down to 0: the list is then rebuilt every step, cheap for a few
# hundred particles that move by a small fraction of h in a whole measurement).
MIN_BOX_OVER_H = 6.0


def box(a: float, dx: float, smoothing_length_factor: float) -> tuple[int, int, float]:
    """(lattice cells per axis, liquid layers per axis, actual dx [m]): the smallest box of whole lattice
    cells that is at least MIN_BOX_OVER_H h long, with dx adjusted so that it holds whole liquid layers
    (periodic axes must be multiples of dx) and is still at least that long in units of the new h."""
    need = MIN_BOX_OVER_H * smoothing_length_factor
    cells = max(1, math.ceil(need * dx / a - 1e-9))
    length = cells * a
    layers = max(round(length / dx), math.ceil(need - 1e-9))
    return cells, layers, length / layers


def neighbour_skin(scene: dict) -> float:
    """The largest skin (up to the engine's default h/4) that the box allows: L >= 3 (2h + skin)."""
    h = scene["liquid"]["smoothing_length_factor"] * scene["liquid"]["particle_spacing"]
    L = min(hi - lo for lo, hi in zip(scene["domain"]["lo"], scene["domain"]["hi"]))
    return float(min(0.25 * h, max(0.0, (L / 3 - 2 * h) * (1 - 1e-9))))


def scene_for(phi: float, radius: float, dx: float, lattice: str = "bcc", *, kinematic_viscosity: float = 0.01,
              g: float = 0.0, sound_speed: float = 1.0, smoothing_length_factor: float = 1.3,
              viscous_multiplier="calibrated", kozeny_carman_multiplier="calibrated", darcy_constant="calibrated",
              overrides: dict | None = None) -> dict:
    """The validated scene of one bed (a fully periodic cube; dx is the requested spacing, adjusted by
    box()). The second BCC sub-lattice (sphere centres at the cell corners) is written one cell wider
    than the box, so that the liquid lattice near the upper faces sees its periodic images when
    `_outside_solids` removes the displaced liquid; `spheres()` drops the duplicated images."""
    a = lattice_constant(phi, radius, lattice)
    cells, layers, dx = box(a, dx, smoothing_length_factor)
    L = cells * a
    lattices = [{"lo": [0.0] * 3, "hi": [L] * 3, "spacing": a, "radius": radius}]
    if lattice == "bcc":
        lattices.append({"lo": [-a / 2] * 3, "hi": [L + a / 2] * 3, "spacing": a, "radius": radius})
    raw = {"name": f"permeability_{lattice}_phi{phi:g}",
           "description": "fixed sphere bed in a periodic box driven by a body force (sphdem.analysis.permeability)",
           "liquid": {"sound_speed": sound_speed, "kinematic_viscosity": kinematic_viscosity, "particle_spacing": dx,
                      "smoothing_length_factor": smoothing_length_factor, "viscosity_solver": "implicit",
                      "regions": [{"box": {"lo": [0.0] * 3, "hi": [L] * 3}}]},
           "domain": {"lo": [0.0] * 3, "hi": [L] * 3, "periodic": [True, True, True]},
           "gravity": [g, 0.0, 0.0],
           "solids": {"fixed": True, "lattices": lattices},
           "coupling": {"viscous_multiplier": viscous_multiplier, "kozeny_carman_multiplier": kozeny_carman_multiplier,
                        "darcy_constant": darcy_constant},
           "time": {"end": 1.0}}
    for dotted, value in (overrides or {}).items():
        scene_mod.set_dotted(raw, dotted, value)
    return scene_mod.validate(raw)


def spheres(scene: dict) -> tuple[np.ndarray, np.ndarray]:
    """(centres, radii) of the scene's spheres wrapped into the periodic box, periodic images removed."""
    X, R = sphere_list(scene)
    lo, hi = np.array(scene["domain"]["lo"]), np.array(scene["domain"]["hi"])
    X = lo + np.mod(X - lo, hi - lo)
    key = np.rint(np.mod(X - lo, hi - lo) / (hi - lo) * 1e9).astype(np.int64) % 10 ** 9
    _, first = np.unique(key, axis=0, return_index=True)
    first = np.sort(first)
    return X[first], R[first]


def _simulation(scene: dict):
    """(Simulation, coupling, coupling values, particles) of the scene, the spheres set and the rates computed
    with them. As build.make_simulation, with the neighbour skin that the small periodic box allows."""
    particles = make_particles(scene)
    cfg = make_config(scene, particles)
    cfg.neighbour_skin = neighbour_skin(scene)
    sim = _core.Simulation(particles["position"], particles["velocity"], particles["mass"], particles["kind"],
                           particles["id"], cfg)
    coupling, values = make_coupling(scene, sim)
    X, R = spheres(scene)
    coupling.set_spheres(X, np.zeros_like(X), R)
    sim.refresh_rates()  # eq 15 density and the drag with the spheres
    return sim, coupling, values, particles


def _liquid_mass(sim) -> float:
    return float(np.asarray(sim.mass)[np.asarray(sim.kind) == FLUID].sum())


def _mean_u(sim) -> float:
    fluid = np.asarray(sim.kind) == FLUID
    m = np.asarray(sim.mass)[fluid]
    return float((m * np.asarray(sim.velocity)[fluid, 0]).sum() / m.sum())


def drag_rate(sim, coupling) -> float:
    """Mass-weighted mean drag rate of the liquid, Gamma = sum_s K_s / M [1/s] (K_s: the coupling's drag
    coefficient of sphere s, the sum over its pairs of m_i x drag rate): a uniform liquid velocity u has the
    drag M Gamma u."""
    return float(np.sum(coupling.sphere_drag_coefficients)) / _liquid_mass(sim)


def _last(blocks: list[float], at_least: int) -> list[float]:
    """The blocks that count: the later half, at least `at_least` (the earlier ones may still drift)."""
    return blocks[-max(at_least, math.ceil(len(blocks) / 2)):]


def _steady(blocks: list[float], tolerance: float) -> bool:
    """The block means scatter by less than `tolerance` (standard error of their mean, relative) and do not
    drift: a fitted trend over the blocks is below `tolerance` or within twice its own uncertainty."""
    y = np.asarray(blocks, float)
    n, mean = len(y), float(y.mean())
    if n < 3 or not mean > 0 or y.std(ddof=1) / math.sqrt(n) > tolerance * mean:
        return False
    x = np.arange(n) - (n - 1) / 2
    slope = float((x * (y - mean)).sum() / (x * x).sum())
    residual = y - mean - slope * x
    slope_error = math.sqrt((residual ** 2).sum() / (n - 2) / (x * x).sum()) if n > 2 else math.inf
    return abs(slope) * n <= tolerance * mean or abs(slope) <= 2 * slope_error


def measure(phi: float, radius: float = 0.5, spacing_over_radius: float = 1.0, lattice: str = "bcc", *,
            kinematic_viscosity: float = 0.01, g: float | None = None, sound_speed: float | None = None,
            mach: float = 0.005, compressibility: float = 0.005, smoothing_length_factor: float = 1.3,
            viscous_multiplier="calibrated", kozeny_carman_multiplier="calibrated", darcy_constant="calibrated",
            tolerance: float = 0.01,
            transient_h: float = 3.0, min_blocks: int = 3, max_shift_h: float = 30.0, chunk: int = 10,
            max_wall_s: float = 60.0, overrides: dict | None = None) -> dict:
    """Permeability of one fixed bed of spheres of `radius` [m] at solid fraction `phi`, liquid spacing
    spacing_over_radius x radius (protocol and numbers in the module docstring). g [m/s^2] and sound_speed
    [m/s] default to the drive of `mach` and `compressibility`; the coupling constants are numbers or
    'calibrated' (studies/calibration/coupling.json); `overrides` are dotted scene keys applied last.
    Returns a dict of plain numbers (JSON-ready)."""
    t0 = wallclock.perf_counter()
    dx_requested = spacing_over_radius * radius
    kw = dict(kinematic_viscosity=kinematic_viscosity, smoothing_length_factor=smoothing_length_factor,
              viscous_multiplier=viscous_multiplier, kozeny_carman_multiplier=kozeny_carman_multiplier,
              darcy_constant=darcy_constant, overrides=overrides)
    a = lattice_constant(phi, radius, lattice)

    # The built bed's drag rate sets the drive (the drag rates do not depend on c0 or g).
    probe, coupling, values, _ = _simulation(scene_for(phi, radius, dx_requested, lattice, **kw))
    gamma_start = drag_rate(probe, coupling)
    if not gamma_start > 0:
        raise ValueError("the coupling gives this bed no drag (k_visc = 0 or nu = 0): no Darcy flow to measure")
    # <u_x> = g / Gamma = Ma c0 and g = eps c0^2 / a: c0 = Ma a Gamma / eps.
    if sound_speed is None:
        sound_speed = mach * a * gamma_start / compressibility if g is None else math.sqrt(g * a / compressibility)
    if g is None:
        g = compressibility * sound_speed ** 2 / a

    scene = scene_for(phi, radius, dx_requested, lattice, g=g, sound_speed=sound_speed, **kw)
    sim, coupling, values, _ = _simulation(scene)
    fluid = np.asarray(sim.kind) == FLUID
    phi_start = np.asarray(coupling.solid_fraction)[fluid]
    dx = scene["liquid"]["particle_spacing"]
    h = smoothing_length_factor * dx
    L = scene["domain"]["hi"][0] - scene["domain"]["lo"][0]
    t_built = wallclock.perf_counter()

    # Flow: <u_x> sampled every `chunk` steps, integrated into the displacement; after the transient,
    # block means over one lattice constant of displacement each.
    shift, blocks, block_u, block_t = 0.0, [], 0.0, 0.0
    series = []
    steady, reason = False, "max_shift"
    u_prev = 0.0
    while shift < max_shift_h * h:
        t_before = sim.time
        sim.advance(math.inf, chunk)
        u_now = _mean_u(sim)
        dt = sim.time - t_before
        u_mid = 0.5 * (u_prev + u_now)
        u_prev = u_now
        shift += u_mid * dt
        series.append((float(sim.time), u_now))
        if shift > transient_h * h:
            block_u += u_mid * dt
            block_t += dt
            if block_u >= a:  # one lattice constant of displacement since the block began
                blocks.append(block_u / block_t)
                block_u = block_t = 0.0
                if len(blocks) >= min_blocks and _steady(_last(blocks, min_blocks), tolerance):
                    steady, reason = True, "steady"
                    break
        if not shift > -max_shift_h * h:
            reason = "liquid moves against the drive"
            break
        if wallclock.perf_counter() - t0 > max_wall_s:
            reason = "max_wall_s"
            break
    t_end = wallclock.perf_counter()

    used = _last(blocks, min_blocks)
    if used:
        u = float(np.mean(used))
        error = float(np.std(used, ddof=1) / math.sqrt(len(used))) / abs(u) if len(used) > 1 else float("nan")
    else:  # stopped before the transient was over: the mean of what there is
        u, error = shift / sim.time if sim.time > 0 else float("nan"), float("nan")
    q = (1 - phi) * u
    k = q * kinematic_viscosity / g
    k_kc = kozeny_carman(phi, radius)
    gamma_end = drag_rate(sim, coupling)
    phi_end = np.asarray(coupling.solid_fraction)[fluid]
    M = _liquid_mass(sim)
    speed = np.linalg.norm(np.asarray(sim.velocity)[fluid], axis=1)
    d = sim.diagnostics()
    step = max(1, len(series) // 200)
    return {
        "lattice": lattice, "phi": phi, "radius": radius, "spacing_over_radius_requested": spacing_over_radius,
        "dx": dx, "dx_over_r": dx / radius, "h": h, "h_over_dx": smoothing_length_factor,
        "lattice_constant": a, "cells_per_axis": int(round(L / a)), "box": L, "box_over_h": L / h,
        "liquid_particles": int(fluid.sum()), "spheres": int(coupling.sphere_count),
        "liquid_fraction_of_particles": float(fluid.sum() * dx ** 3 / L ** 3), "liquid_fraction": 1 - phi,
        "kinematic_viscosity": kinematic_viscosity, "g": g, "sound_speed": sound_speed,
        "drag_law": values["drag_law"], "viscous_multiplier": values["viscous_multiplier"],
        "kozeny_carman_multiplier": values["kozeny_carman_multiplier"], "darcy_constant": values["darcy_constant"],
        "coupling_source": values["viscous_multiplier_source"],
        # eq 19's lambda at the bed's Phi, or the default law's equivalent (its drag over its Stokes term)
        "lambda_at_phi": (_core.darcy_lambda(phi, values["darcy_constant"], radius) if values["drag_law"] == "paper" else
                          _core.drag_correction(phi, values["viscous_multiplier"], values["kozeny_carman_multiplier"])
                          / _core.drag_correction(phi, values["viscous_multiplier"], 0.0)),
        "steady": steady, "stop": reason, "blocks": len(blocks), "blocks_used": len(used),
        "block_means": [float(b) for b in blocks],
        "standard_error": error, "steps": int(sim.step_count), "time": float(sim.time),
        "shift_over_h": shift / h, "dt": float(sim.dt), "dt_bound": d["dt_bound"],
        "explicit_drag_limit": float(coupling.explicit_drag_limit),
        "mean_u": u, "q": q, "k": k, "k_kc": k_kc, "k_over_kc": k / k_kc, "k_over_r2": k / radius ** 2,
        "k_over_h2": k / h ** 2,
        "k_drag": (1 - phi) * kinematic_viscosity / gamma_end,
        "k_drag_start": (1 - phi) * kinematic_viscosity / gamma_start,
        "flow_efficiency": u * gamma_end / g,
        "reynolds": q * radius / kinematic_viscosity, "stokes": u / (gamma_end * a),
        "mach_mean": u / sound_speed, "mach_max": float(speed.max()) / sound_speed,
        "compressibility": g * a / sound_speed ** 2, "max_density_error": d["max_density_error"],
        "phi_i_start_mean": float(phi_start.mean()), "phi_i_mean": float(phi_end.mean()),
        "phi_i_min": float(phi_end.min()), "phi_i_max": float(phi_end.max()), "phi_i_std": float(phi_end.std()),
        "drag_rate_start": gamma_start, "drag_rate_end": gamma_end, "drag_rate_effective": g / u if u else float("nan"),
        "force_balance": float(np.asarray(coupling.sphere_forces)[:, 0].sum() / (M * g)),
        "wall_s": t_end - t0, "wall_build_s": t_built - t0, "wall_run_s": t_end - t_built,
        "stage_seconds": {key: float(v) for key, v in sim.stage_seconds().items()},
        "series_time": [t for t, _ in series[::step]], "series_u": [v for _, v in series[::step]],
    }


_CHILD = ("import json, sys\n"
          "from sphdem.analysis.permeability import measure\n"
          "print(json.dumps(measure(**json.loads(sys.argv[1]))))\n")


def measure_many(points: list[dict], processes: int | None = None, threads: int = 1,
                 timeout_s: float = 600.0) -> list[dict]:
    """measure(**point) for each point, each in its own process with OMP_NUM_THREADS = `threads`, `processes`
    at a time (default: the CPU count). A bed of a few hundred liquid particles runs about twice as fast on
    one thread as on two (the OpenMP barriers cost more than the work they split), more so on a busy
    machine, and two beds at once then use both cores. Results in the order of `points`."""
    import os
    import subprocess
    from concurrent.futures import ThreadPoolExecutor
    from pathlib import Path

    import sphdem

    package_root = str(Path(sphdem.__file__).parent.parent)  # the sphdem this process runs, for the children
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), OMP_WAIT_POLICY="PASSIVE",
               PYTHONPATH=os.pathsep.join([package_root, os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep))

    def run(point: dict) -> dict:
        done = subprocess.run([sys.executable, "-c", _CHILD, json.dumps(point)], env=env, capture_output=True,
                              text=True, timeout=timeout_s)
        if done.returncode != 0:
            raise RuntimeError(f"permeability measurement {point} failed (exit {done.returncode}):\n"
                               f"{done.stderr[-2000:]}")
        return json.loads(done.stdout.strip().splitlines()[-1])

    with ThreadPoolExecutor(max_workers=processes or os.cpu_count() or 1) as pool:
        return list(pool.map(run, points))


COLUMNS = [("lattice", "{:>7}"), ("phi", "{:5.3f}"), ("dx_over_r", "{:9.3f}"), ("radius", "{:7.4g}"),
           ("liquid_particles", "{:5d}"), ("steps", "{:6d}"), ("steady", "{!s:>6}"), ("standard_error", "{:8.1e}"),
           ("phi_i_mean", "{:6.3f}"), ("drag_rate_end", "{:9.3g}"), ("flow_efficiency", "{:6.3f}"),
           ("reynolds", "{:8.2g}"), ("mach_max", "{:8.2g}"), ("k", "{:10.4g}"), ("k_kc", "{:10.4g}"),
           ("k_over_kc", "{:9.4g}"), ("wall_s", "{:6.1f}")]
SHORT = {"liquid_particles": "N", "standard_error": "stderr", "drag_rate_end": "Gamma", "flow_efficiency": "u/(g/G)",
         "dx_over_r": "dx/R", "phi_i_mean": "Phi_i"}


def table(rows: list[dict], header: bool = True) -> str:
    cells = [[fmt.format(r[name]) for name, fmt in COLUMNS] for r in rows]
    widths = [max([len(SHORT.get(name, name))] + [len(c[i]) for c in cells]) for i, (name, _) in enumerate(COLUMNS)]
    lines = [" ".join(SHORT.get(name, name).rjust(w) for (name, _), w in zip(COLUMNS, widths))] if header else []
    lines += [" ".join(c.rjust(w) for c, w in zip(row, widths)) for row in cells]
    return "\n".join(lines)


def _number_or_calibrated(text: str):
    return text if text == "calibrated" else float(text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python3 -m sphdem.analysis.permeability", description=__doc__.split("\n")[0])
    ap.add_argument("--phi", type=float, nargs="+", default=[0.4, 0.5, 0.6], help="solid fractions")
    ap.add_argument("--dx-over-r", type=float, nargs="+", default=[1.0], help="liquid spacing / sphere radius")
    ap.add_argument("--radius", type=float, nargs="+", default=[0.5], help="sphere radius [m]")
    ap.add_argument("--lattice", choices=sorted(SPHERES_PER_CELL), nargs="+", default=["bcc"])
    ap.add_argument("--viscous-multiplier", type=_number_or_calibrated, default="calibrated")
    ap.add_argument("--kozeny-carman-multiplier", type=_number_or_calibrated, default="calibrated",
                    help="c_KC of the default drag law")
    ap.add_argument("--darcy-constant", type=_number_or_calibrated, default="calibrated",
                    help="C of eq 19 [m^2] (with --set coupling.drag_law=\"paper\")")
    ap.add_argument("--nu", type=float, default=0.01, help="kinematic viscosity [m^2/s]")
    ap.add_argument("--mach", type=float, default=0.005, help="<u_x> / c0")
    ap.add_argument("--compressibility", type=float, default=0.005, help="g a / c0^2")
    ap.add_argument("--tolerance", type=float, default=0.01, help="steady: standard error of the block means")
    ap.add_argument("--max-wall", type=float, default=60.0, help="wall-clock limit per measurement [s]")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="scene override (JSON value)")
    ap.add_argument("--processes", type=int, default=0,
                    help="run the beds in this many processes of one OpenMP thread each (0: all in this process)")
    ap.add_argument("--json", help="write the results (a list of dicts) to this file")
    args = ap.parse_args(argv)
    overrides = {}
    for item in args.set:
        key, _, value = item.partition("=")
        try:
            overrides[key] = json.loads(value)
        except json.JSONDecodeError:
            overrides[key] = value
    common = dict(kinematic_viscosity=args.nu, mach=args.mach, compressibility=args.compressibility,
                  viscous_multiplier=args.viscous_multiplier,
                  kozeny_carman_multiplier=args.kozeny_carman_multiplier, darcy_constant=args.darcy_constant,
                  tolerance=args.tolerance, max_wall_s=args.max_wall, overrides=overrides)
    points = [dict(phi=phi, radius=radius, spacing_over_radius=ratio, lattice=lattice, **common)
              for lattice in args.lattice for radius in args.radius for ratio in args.dx_over_r for phi in args.phi]
    if args.processes > 0:
        rows = measure_many(points, processes=args.processes)
        print(table(rows), flush=True)
    else:
        rows = []
        for point in points:
            rows.append(measure(**point))
            print(table(rows[-1:], header=len(rows) == 1), flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
        print(f"wrote {args.json}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
