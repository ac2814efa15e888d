"""Darcy permeability that the SPH-DEM coupling gives to a fixed bed of spheres.

Set-up. A fully periodic cube of liquid (no walls) holds spheres fixed (velocity 0) on a simple cubic
('sc', Phi = (4/3) pi R^3 / a^3) or body-centred cubic ('bcc', Phi = 2 (4/3) pi R^3 / a^3) lattice of
constant a, chosen from the target solid fraction Phi. The liquid lattice points that the spheres displace
are removed by the scene machinery (scene key solids.lattices, sphdem/build.py `_outside_solids`), so the
liquid fills the pore space only. The liquid is driven along x by a uniform body force g_x (scene gravity
[g_x, 0, 0]); drag and viscosity use the implicit solve (liquid.viscosity_solver = 'implicit'), so the
strong drag of a dense bed does not hold the step below the acoustic one.

Darcy with a body force. In a periodic box there is no mean pressure gradient (the pressure is periodic);
the body force on the liquid stands in for it: Darcy's q = (k / mu) (rho g - dP/dx) becomes

    q = k g_x / nu    ->    k = q nu / g_x    [m^2],

with q the superficial velocity, q = (1 - Phi) <u_x>, and <u_x> the interstitial mean, total liquid
x-momentum / liquid mass. Reported against Kozeny-Carman,

    k_KC = R^2 (1 - Phi)^3 / (45 Phi^2) = d^2 (1 - Phi)^3 / (180 Phi^2).

Steady state. The total liquid momentum changes only by the body force and the coupling forces (liquid
pairs exchange momentum in equal and opposite parts), so <u_x> relaxes at the drag rate; the run stops when
the mean of <u_x> over a window of steps differs from the previous window's by less than `tolerance`
(relative), and the force on the spheres then balances the body force on the liquid (reported as
force_balance = sum F_x / (M g_x)). The particles move by a small fraction of h during the run, so the
measurement is at the initial liquid lattice.

Numbers. Stokes flow and weak compressibility are set by two dimensionless targets: the Reynolds number
Re = q R / nu and the Mach number Ma = <u_x> / c0. The body force and the sound speed follow from them and
from the bed's mean drag rate Gamma = sum_s K_s / M (K_s: drag coefficient of sphere s, M: liquid mass),
read from the coupling at t = 0: a uniform interstitial velocity u has a drag of M Gamma u, so
g_x = Gamma u with u = Re nu / ((1 - Phi) R), and c0 = u / Ma. Both are checked after the run (the
reported Reynolds number is the measured one, and the Mach number is reported for the fastest particle).
The box is the smallest holding an integer number of lattice cells and at least 6h per axis (the
coupling needs 4h, the liquid's neighbour list 3 x 2h, see MIN_BOX_OVER_H); the liquid spacing is then set so that the box holds an integer
number of liquid layers (dx within a few % of the requested one; the actual dx is reported).

    /usr/bin/python3 -m sphdem.analysis.permeability --phi 0.4 0.5 0.6 --dx-over-r 1 1.5 2
    /usr/bin/python3 -m sphdem.analysis.permeability --phi 0.5 --darcy-constant 8.07e-7 --json out.json
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time as wallclock

import numpy as np

from sphdem import _core, scene as scene_mod
from sphdem.build import FLUID, make_config, make_particles
from sphdem.coupling_setup import make_coupling
from sphdem.solids import sphere_list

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
              viscous_multiplier="calibrated", darcy_constant="calibrated", overrides: dict | None = None) -> dict:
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
           "coupling": {"viscous_multiplier": viscous_multiplier, "darcy_constant": darcy_constant},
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


def _simulation(scene: dict, state: dict | None = None):
    """(Simulation, coupling, coupling values, particles) of the scene, the spheres set and the rates computed
    with them; `state` (arrays position, mass, kind, id) replaces the scene's liquid lattice, at rest."""
    particles = make_particles(scene)
    cfg = make_config(scene, particles)
    cfg.neighbour_skin = neighbour_skin(scene)
    src = particles if state is None else state
    sim = _core.Simulation(src["position"], np.zeros_like(src["position"]), src["mass"], src["kind"], src["id"], cfg)
    coupling, values = make_coupling(scene, sim)
    X, R = spheres(scene)
    coupling.set_spheres(X, np.zeros_like(X), R)
    sim.refresh_rates()  # eq 15 density and the drag with the spheres
    return sim, coupling, values, particles


def _state(sim) -> dict:
    return {"position": np.array(sim.position), "mass": np.array(sim.mass), "kind": np.array(sim.kind),
            "id": np.array(sim.id)}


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


def _by_id(sim, values) -> np.ndarray:
    return np.asarray(values)[np.argsort(np.asarray(sim.id))]


def measure(phi: float, radius: float = 0.5, spacing_over_radius: float = 1.0, lattice: str = "bcc", *,
            kinematic_viscosity: float = 0.01, g: float | None = None, sound_speed: float | None = None,
            mach: float = 3e-5, reynolds: float = 0.1, smoothing_length_factor: float = 1.3,
            viscous_multiplier="calibrated", darcy_constant="calibrated", tolerance: float = 1e-3,
            window: int = 25, relax_tolerance: float = 1e-4, relax_window: int = 100,
            relax_sound_factor: float = 0.5, max_relax_steps: int = 10000, max_steps: int = 5000,
            max_wall_s: float = 60.0, overrides: dict | None = None) -> dict:
    """Permeability of one fixed bed (protocol in the module docstring). sound_speed [m/s] defaults to
    relax_sound_factor x Gamma h (overdamped relaxation), g [m/s^2] to the drive whose Darcy velocity
    g / Gamma is `mach` c0, or less if that would exceed the Reynolds number `reynolds` (q R / nu);
    `overrides` are dotted scene keys applied last. Returns a dict of plain numbers (JSON-ready)."""
    t0 = wallclock.perf_counter()
    dx_requested = spacing_over_radius * radius
    kw = dict(kinematic_viscosity=kinematic_viscosity, smoothing_length_factor=smoothing_length_factor,
              viscous_multiplier=viscous_multiplier, darcy_constant=darcy_constant, overrides=overrides)
    a = lattice_constant(phi, radius, lattice)

    # 1. The lattice as built: its drag rate sets the relaxation's sound speed.
    scene0 = scene_for(phi, radius, dx_requested, lattice, g=0.0, sound_speed=1.0, **kw)
    sim, coupling, values, particles = _simulation(scene0)
    fluid0 = np.asarray(sim.kind) == FLUID
    phi_lattice = np.asarray(coupling.solid_fraction)[fluid0]
    gamma_lattice = drag_rate(sim, coupling)
    if not gamma_lattice > 0:
        raise ValueError("the coupling gives this bed no drag (k_visc = 0 or nu = 0): no Darcy flow to measure")
    dx = scene0["liquid"]["particle_spacing"]
    h = smoothing_length_factor * dx
    L = scene0["domain"]["hi"][0] - scene0["domain"]["lo"][0]

    # 2. Relaxation at rest: the liquid makes room for the solids (eq 15 starts it at 0.8-1.3 rho0 where
    # the two lattices do not match). Overdamped (c0 = relax_sound_factor Gamma h, so Gamma dt ~ 2):
    # the relaxed arrangement, and so the drag, then does not depend on c0 (measured: the same drag rate
    # to 0.2 % for c0 = 0.1-1 Gamma h); a faster, inertial relaxation (c0 = 3-10 Gamma h) scatters the
    # liquid into other arrangements with 2-14 % less drag.
    if sound_speed is None:
        sound_speed = relax_sound_factor * gamma_lattice * h
    scene_r = scene_for(phi, radius, dx_requested, lattice, g=0.0, sound_speed=sound_speed, **kw)
    sim, coupling, _, _ = _simulation(scene_r)
    gammas = [drag_rate(sim, coupling)]
    relaxed = False
    while sim.step_count < max_relax_steps:
        sim.advance(math.inf, relax_window)
        gammas.append(drag_rate(sim, coupling))
        if len(gammas) >= 3 and abs(gammas[-1] - gammas[-2]) <= relax_tolerance * gammas[-1]:
            relaxed = True
            break
    relax_steps = int(sim.step_count)
    state = _state(sim)
    gamma_relaxed = gammas[-1]
    t_relaxed = wallclock.perf_counter()

    # 3. Drive, at the same c0 (a stiffer liquid would push the relaxed arrangement out of balance again):
    # two liquids from the relaxed state, one driven and one not, stepped with the same dt; the
    # difference of their mean velocities is the response to g alone (what is left of the relaxation
    # cancels). Slow enough that the liquid moves by a negligible fraction of h (the drag depends on
    # where the liquid particles sit between the spheres: measured, 0.15 h of flow changes it by 25 %).
    u_target = min(mach * sound_speed, reynolds * kinematic_viscosity / ((1 - phi) * radius))
    if g is None:
        g = gamma_relaxed * u_target
    driven, coupling_d, values, _ = _simulation(scene_for(phi, radius, dx_requested, lattice, g=g,
                                                          sound_speed=sound_speed, **kw), state)
    still, coupling_s, _, _ = _simulation(scene_for(phi, radius, dx_requested, lattice, g=0.0,
                                                    sound_speed=sound_speed, **kw), state)
    history = [0.0]
    steady, reason = False, "max_steps"
    while driven.step_count < max_steps:
        dt = min(driven.dt, still.dt)
        driven.set_time_step(dt)
        still.set_time_step(dt)
        driven.step()
        still.step()
        history.append(_mean_u(driven) - _mean_u(still))
        n = len(history) - 1
        if n >= 3 * window and n % window == 0:
            # Three windows: the means of the last two and of the two before agree, so the start-up
            # (a rise and an overshoot) cannot pass for steady between two window means.
            m1, m2, m3 = (np.mean(history[len(history) - k * window:len(history) - (k - 1) * window])
                          for k in (3, 2, 1))
            if m3 != 0 and max(abs(m3 - m2), abs(m2 - m1)) <= tolerance * abs(m3):
                steady, reason = True, "steady"
                break
        if wallclock.perf_counter() - t0 > max_wall_s:
            reason = "max_wall_s"
            break
    t_end = wallclock.perf_counter()

    u = float(np.mean(history[-window:]))
    q = (1 - phi) * u
    k = q * kinematic_viscosity / g
    k_kc = kozeny_carman(phi, radius)
    fluid = np.asarray(driven.kind) == FLUID
    M = _liquid_mass(driven)
    phi_i = np.asarray(coupling_d.solid_fraction)[fluid]
    speed = np.linalg.norm(np.asarray(driven.velocity)[fluid], axis=1)
    rho_change = np.abs(_by_id(driven, driven.density) - _by_id(still, still.density)).max()
    force = float(np.asarray(coupling_d.sphere_forces)[:, 0].sum() - np.asarray(coupling_s.sphere_forces)[:, 0].sum())
    d = driven.diagnostics()
    stages = {key: float(v) for key, v in driven.stage_seconds().items()}
    change = (abs(np.mean(history[-window:]) - np.mean(history[-2 * window:-window])) / abs(u)
              if len(history) > 2 * window and u else float("nan"))
    return {
        "lattice": lattice, "phi": phi, "radius": radius, "spacing_over_radius_requested": spacing_over_radius,
        "dx": dx, "dx_over_r": dx / radius, "h": h, "h_over_dx": smoothing_length_factor,
        "lattice_constant": a, "cells_per_axis": int(round(L / a)), "box": L, "box_over_h": L / h,
        "liquid_particles": int(fluid.sum()), "spheres": int(coupling_d.sphere_count),
        "liquid_fraction_of_particles": float(fluid.sum() * dx ** 3 / L ** 3), "liquid_fraction": 1 - phi,
        "kinematic_viscosity": kinematic_viscosity, "g": g, "sound_speed": sound_speed,
        "viscous_multiplier": values["viscous_multiplier"], "darcy_constant": values["darcy_constant"],
        "coupling_source": values["darcy_constant_source"],
        "darcy_lambda_at_phi": 1 + values["darcy_constant"] * phi ** 2 / ((1 - phi) ** 3 * radius ** 2),
        "relaxed": relaxed, "relax_steps": relax_steps,
        "steady": steady, "stop": reason, "steps": int(driven.step_count),
        "total_steps": relax_steps + 2 * int(driven.step_count), "time": float(driven.time), "dt": float(driven.dt),
        "dt_bound": d["dt_bound"], "explicit_drag_limit": float(coupling_d.explicit_drag_limit),
        "mean_u": u, "q": q, "k": k, "k_kc": k_kc, "k_over_kc": k / k_kc, "k_over_r2": k / radius ** 2,
        "k_over_h2": k / h ** 2, "last_window_change": change,
        "reynolds": q * radius / kinematic_viscosity, "mach_mean": u / sound_speed,
        "mach_max": float(speed.max()) / sound_speed, "compressibility": g * a / sound_speed ** 2,
        "shift_over_h": u * float(driven.time) / h,
        "density_change_driven": float(rho_change / scene0["liquid"]["rest_density"]),
        "phi_i_lattice_mean": float(phi_lattice.mean()), "phi_i_mean": float(phi_i.mean()),
        "phi_i_min": float(phi_i.min()), "phi_i_max": float(phi_i.max()), "phi_i_std": float(phi_i.std()),
        "drag_rate_lattice": gamma_lattice, "drag_rate_relaxed": gamma_relaxed,
        "drag_rate_effective": g / u if u else float("nan"),
        "drag_rate_spread": float(np.std(gammas[1:]) / gamma_relaxed) if len(gammas) > 2 else float("nan"),
        "force_balance": force / (M * g), "max_density_error": d["max_density_error"],
        "wall_s": t_end - t0, "wall_relax_s": t_relaxed - t0, "wall_drive_s": t_end - t_relaxed,
        "stage_seconds_driven": stages,
        "history_u": [float(x) for x in history[:: max(1, len(history) // 200)]],
        "history_drag_rate": [float(x) for x in gammas],
    }


COLUMNS = [("lattice", "{:>4}"), ("phi", "{:5.3f}"), ("dx_over_r", "{:5.3f}"), ("radius", "{:7.4g}"),
           ("liquid_particles", "{:6d}"), ("steps", "{:6d}"), ("steady", "{!s:>6}"),
           ("phi_i_mean", "{:6.3f}"), ("drag_rate_start", "{:9.3g}"), ("reynolds", "{:8.2g}"),
           ("mach_max", "{:8.2g}"), ("force_balance", "{:7.4f}"), ("k", "{:10.4g}"), ("k_kc", "{:10.4g}"),
           ("k_over_kc", "{:9.4g}"), ("wall_s", "{:6.2f}")]


def table(rows: list[dict]) -> str:
    head = " ".join(f"{name:>{len(fmt.format(rows[0][name])) if rows else len(name)}}" for name, fmt in COLUMNS)
    lines = [head]
    for r in rows:
        lines.append(" ".join(fmt.format(r[name]) for name, fmt in COLUMNS))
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
    ap.add_argument("--darcy-constant", type=_number_or_calibrated, default="calibrated", help="C of eq 19 [m^2]")
    ap.add_argument("--nu", type=float, default=0.01, help="kinematic viscosity [m^2/s]")
    ap.add_argument("--mach", type=float, default=3e-5, help="Darcy velocity / c0")
    ap.add_argument("--reynolds", type=float, default=0.1, help="upper bound on q R / nu")
    ap.add_argument("--tolerance", type=float, default=1e-3, help="steadiness: relative change between windows")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="scene override (JSON value)")
    ap.add_argument("--json", help="write the results (list of dicts) to this file")
    args = ap.parse_args(argv)
    overrides = {}
    for item in args.set:
        key, _, value = item.partition("=")
        try:
            overrides[key] = json.loads(value)
        except json.JSONDecodeError:
            overrides[key] = value
    rows = []
    for lattice in args.lattice:
        for radius in args.radius:
            for ratio in args.dx_over_r:
                for phi in args.phi:
                    r = measure(phi, radius, ratio, lattice, kinematic_viscosity=args.nu, reynolds=args.reynolds,
                                mach=args.mach, viscous_multiplier=args.viscous_multiplier,
                                darcy_constant=args.darcy_constant, tolerance=args.tolerance, overrides=overrides)
                    rows.append(r)
                    print(table([r]).splitlines()[1 if len(rows) > 1 else 0] if len(rows) > 1 else table([r]),
                          flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
        print(f"wrote {args.json}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
