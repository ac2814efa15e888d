"""A sphere settling through a fully periodic box of liquid: the drag calibration case without walls.

Why not the tank. The paper's settling sphere sits in a cylinder with a free surface, and its liquid is
not at rest: with dummy-particle side walls the resting liquid keeps a steady circulation (its centre
sinks at ~0.012 m/s in studies/settling_sphere, 5 % of the Stokes speed; see docs/coupling.md), which
biases any drag fitted there. A periodic box has no walls and its liquid comes to rest.

Set-up. A cube of side L holds liquid everywhere except in the sphere (its lattice points are removed),
no gravity. The sphere is pushed by the constant force of its net weight, F = (rho_s - rho_l) V g, and the
liquid by the opposite force spread over its mass (scene key body_force), so no external force acts on
the whole and the mean pressure gradient of a settling suspension is reproduced. The DEM is a Python
loop stepped as YADE's NewtonIntegrator steps (v += F/M dt, x += v dt), through the same CoupledLiquid
that both DEM backends use.

Reference. Stokes' velocity U_S = 2 (rho_s - rho_l) g R^2 / (9 mu) (eq 26), corrected for the periodic
images by Hasimoto (1959): a simple cubic array of solid fraction c = V / L^3 settles at
U = U_S (1 - 1.7601 c^(1/3) + c - 1.5593 c^2), relative to the mean liquid velocity.

    /usr/bin/python3 -m sphdem.analysis.periodic_settling [--k-visc K] [--c-kc C]
"""
from __future__ import annotations

import argparse
import math
import tempfile
import time as wallclock
from pathlib import Path

import numpy as np

from sphdem import scene as scene_mod
from sphdem.coupling.coupled_liquid import CoupledLiquid


def hasimoto_factor(solid_fraction: float) -> float:
    """U / U_Stokes of a simple cubic array of spheres at solid fraction c (Hasimoto 1959), c << 1."""
    c = solid_fraction
    return 1.0 - 1.7601 * c ** (1.0 / 3.0) + c - 1.5593 * c ** 2


def scene_for(radius: float = 0.5, spacing: float = 0.8059959770082347, cells: int = 12,
              smoothing_length_factor: float = 1.2407009817988002, kinematic_viscosity: float = 10.0,
              solid_density: float = 5000.0, liquid_density: float = 1000.0, sound_speed: float = 100.0,
              g: float = 9.81, dem_dt: float = 0.002, t_end: float = 3.0, coupling: dict | None = None) -> dict:
    """The validated scene: a periodic cube of `cells` liquid spacings with the sphere at its centre. The
    defaults are the paper's settling sphere (Table 1: R = 0.5 m, 5000 / 1000 kg/m^3, nu = 10 m^2/s, h = 1 m)
    at the spacing of studies/settling_sphere, in a box of L ~ 20 R."""
    L = cells * spacing
    volume = 4.0 / 3.0 * math.pi * radius ** 3
    liquid_mass = liquid_density * (L ** 3 - volume)
    push = (solid_density - liquid_density) * volume * g
    raw = {"name": "periodic_settling",
           "description": "sphere settling through a periodic box (sphdem.analysis.periodic_settling)",
           "liquid": {"rest_density": liquid_density, "sound_speed": sound_speed,
                      "kinematic_viscosity": kinematic_viscosity, "particle_spacing": spacing,
                      "smoothing_length_factor": smoothing_length_factor,
                      "regions": [{"box": {"lo": [0.0] * 3, "hi": [L] * 3}}]},
           "domain": {"lo": [0.0] * 3, "hi": [L] * 3, "periodic": [True, True, True]},
           "gravity": [0.0, 0.0, 0.0],
           "body_force": [0.0, 0.0, push / liquid_mass],  # the liquid carries the opposite of the push
           "solids": {"density": solid_density, "spheres": [{"center": [0.5 * L] * 3, "radius": radius}]},
           "coupling": dict(coupling or {}),
           "dem": {"dt": dem_dt},
           "time": {"end": t_end},
           "output": {"series_interval": t_end, "snapshot_interval": 0, "progress_interval": 1e9}}
    return scene_mod.validate(raw)


def run(scene: dict, workdir: Path, settle_fraction: float = 0.5) -> dict:
    """Settles the sphere; returns its terminal velocity relative to the liquid [m/s] (mean over the last
    1 - settle_fraction of the run), the reference and the relative error."""
    sphere = scene["solids"]["spheres"][0]
    R, rho_s, rho_l = sphere["radius"], scene["solids"]["density"], scene["liquid"]["rest_density"]
    volume = 4.0 / 3.0 * math.pi * R ** 3
    M = rho_s * volume
    dt = scene["dem"]["dt"]
    liq = CoupledLiquid(scene, str(workdir / "periodic_settling.h5"), "python")
    x = np.array(sphere["center"], float)
    v = np.zeros(3)
    start = wallclock.perf_counter()
    f = liq.start(np.array([[*x, *v, R]]))[0]
    liquid_mask = np.asarray(liq.sim.kind) == 0
    m_liquid = np.asarray(liq.sim.mass)[liquid_mask]
    # The push on the sphere is exactly minus the body force on the liquid as built: no net external force.
    push = -np.asarray(scene["body_force"], float) * m_liquid.sum()
    times, slip = [], []
    steps = scene_mod.dem_steps(scene["time"]["end"], dt)
    for _ in range(steps):
        v = v + (f + push) / M * dt
        x = x + v * dt
        f = liq.step(np.array([[*x, *v, R]]), dt)[0]
        u = (m_liquid[:, None] * np.asarray(liq.sim.velocity)[liquid_mask]).sum(axis=0) / m_liquid.sum()
        times.append(liq.sim.time)
        slip.append(u[2] - v[2])  # > 0: the sphere sinks through the liquid
    wall = wallclock.perf_counter() - start
    liq.close("completed", "periodic settling", {})
    times, slip = np.array(times), np.array(slip)
    window = times >= settle_fraction * times[-1]
    L = scene["domain"]["hi"][0] - scene["domain"]["lo"][0]
    c = volume / L ** 3
    g = float(np.linalg.norm(push)) / ((rho_s - rho_l) * volume)  # the g the push stands for
    stokes = 2 * (rho_s - rho_l) * g * R ** 2 / (9 * rho_l * scene["liquid"]["kinematic_viscosity"])
    reference = stokes * hasimoto_factor(c)
    terminal = float(slip[window].mean())
    return {"terminal_velocity": terminal, "spread": float(slip[window].std()), "stokes_velocity": stokes,
            "hasimoto_factor": hasimoto_factor(c), "reference_velocity": reference,
            "relative_error": terminal / reference - 1.0, "solid_fraction": c, "wall_s": wall,
            "liquid_particles": int(liquid_mask.sum()), "dem_steps": steps,
            "time": times.tolist(), "slip": slip.tolist()}


def measure(workdir: Path | None = None, **scene_args) -> dict:
    if workdir is None:
        with tempfile.TemporaryDirectory() as tmp:
            return run(scene_for(**scene_args), Path(tmp))
    return run(scene_for(**scene_args), Path(workdir))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--k-visc", type=float, default=None, help="coupling.viscous_multiplier (default: calibrated)")
    ap.add_argument("--c-kc", type=float, default=None, help="coupling.kozeny_carman_multiplier (default: calibrated)")
    ap.add_argument("--t-end", type=float, default=3.0)
    args = ap.parse_args(argv)
    coupling = {}
    if args.k_visc is not None:
        coupling["viscous_multiplier"] = args.k_visc
    if args.c_kc is not None:
        coupling["kozeny_carman_multiplier"] = args.c_kc
    r = measure(coupling=coupling, t_end=args.t_end)
    print(f"terminal {r['terminal_velocity']:.4f} m/s (spread {r['spread']:.2g}), Stokes {r['stokes_velocity']:.4f} x "
          f"Hasimoto {r['hasimoto_factor']:.4f} = {r['reference_velocity']:.4f} m/s: {100 * r['relative_error']:+.2f} %; "
          f"{r['liquid_particles']} liquid particles, {r['dem_steps']} DEM steps, {r['wall_s']:.1f} s wall")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
