"""Buoyancy of a single sphere at rest in a liquid at rest (issue: the liquid must matter, item 1).

The liquid's force on a sphere held in still liquid must be its buoyancy rho_l g V (Archimedes), for sphere
radii from 0.5 to 2 particle spacings, with no fitted factor. The default finite-volume sphere
(coupling/include/sphdem/coupling/sphere_volume_kernel.hpp) enters the liquid's sums as its ball convolved
with the kernel, and the fill gives each lattice point the liquid fraction of its cell, so the liquid makes
room for exactly V. Eq 15 as printed (a point of mass rho_l V) gets 0.79 of it at R = dx (measured here).

The tank is tall and narrow (0.12 x 0.12 x 0.3 m, dx = 0.01 m, c0 = 20 m/s, 4,320 particles) and the sphere
sits 0.24 m below the surface: a resting WCSPH liquid keeps a layered odd-even pressure pattern that grows
towards its free surface (about +-60 Pa between lattice layers 0.03 m below it, +-2 Pa 0.24 m below; the
SPH core's, see docs/coupling.md), and a sphere of R ~ dx that samples a few layers reads it as a pressure
slope. 0.24 m down it is below 1 % of rho g R.

Measured (2-core VM, mean over t = 0.24-0.4 s, std < 2e-4): F / (rho_l g V) = 0.9935, 1.0122 and 0.9951 at
R = 0.5, 1 and 2 dx; -0.6 % of that is the liquid's hydrostatic compression at that depth (the sphere stands
for rho_l0 V). Tolerance 2 % (the issue's), which a missing 5 % of the force fails.
"""
import math

import numpy as np
import pytest

from sphdem import scene as scene_mod
from sphdem.liquid.build import make_simulation
from sphdem.coupling.setup import make_coupling

RHO, G, DX = 1000.0, 9.81, 0.01
SIDE, DEPTH, CENTRE_Z = 0.12, 0.3, 0.06
HOLD, END = 0.24, 0.4  # [s]: the liquid settles around the held sphere, then the force is averaged


def tank_with_sphere(radius: float, model: str = "finite_volume"):
    walls = [{"name": "floor", "plane": {"point": [0, 0, 0], "normal": [0, 0, 1]}},
             {"name": "x0", "plane": {"point": [0, 0, 0], "normal": [1, 0, 0]}},
             {"name": "x1", "plane": {"point": [SIDE, 0, 0], "normal": [-1, 0, 0]}},
             {"name": "y0", "plane": {"point": [0, 0, 0], "normal": [0, 1, 0]}},
             {"name": "y1", "plane": {"point": [0, SIDE, 0], "normal": [0, -1, 0]}}]
    centre = [SIDE / 2, SIDE / 2, CENTRE_Z]  # a lattice cell corner
    raw = {"name": "buoyancy",
           "liquid": {"rest_density": RHO, "sound_speed": 20.0, "kinematic_viscosity": 0.02,
                      "particle_spacing": DX, "smoothing_length_factor": 1.3, "hydrostatic_start": True,
                      "regions": [{"box": {"lo": [0, 0, 0], "hi": [SIDE, SIDE, DEPTH]}}]},
           "walls": walls, "wall_model": {"type": "dummy_particles", "layers": 3},
           "domain": {"lo": [0, 0, 0], "hi": [SIDE, SIDE, DEPTH + 0.05]},
           "gravity": [0, 0, -G], "time": {"end": END},
           "solids": {"spheres": [{"center": centre, "radius": radius}], "density": RHO, "fixed": True},
           "coupling": {"sphere_model": model}}
    scene = scene_mod.validate(raw)
    sim, _ = make_simulation(scene)
    coupling, _ = make_coupling(scene, sim)
    X, R = np.array([centre]), np.array([radius])
    coupling.set_spheres(X, np.zeros((1, 3)), R)
    sim.refresh_rates()
    return sim, coupling, X, R


def held_force(radius: float, model: str = "finite_volume") -> tuple[float, float]:
    """Mean and std of F_z / (rho g V) over t = HOLD..END with the sphere held at rest."""
    sim, coupling, X, R = tank_with_sphere(radius, model)
    buoyancy = RHO * G * 4 / 3 * math.pi * radius ** 3
    history = []
    while sim.time < END:
        sim.begin_step()
        coupling.set_spheres(X, np.zeros((1, 3)), R)
        sim.end_step()
        if sim.time > HOLD:
            history.append(coupling.sphere_forces[0, 2] / buoyancy)
    return float(np.mean(history)), float(np.std(history))


@pytest.mark.parametrize("radius_over_dx", [0.5, 1.0, 2.0])
def test_a_held_sphere_gets_its_buoyancy(radius_over_dx):
    ratio, spread = held_force(radius_over_dx * DX)
    assert spread < 0.005, f"the force did not settle: std {spread:.4f} of rho g V"
    assert abs(ratio - 1.0) < 0.02, f"R = {radius_over_dx} dx: F_z / (rho_l g V) = {ratio:.4f}"
    # A sphere twice the liquid's density, released from rest in the liquid at rest, starts with
    # a = g + F / M = -(1 - rho_l / rho_s) g (no drag at zero slip).
    rho_s = 2 * RHO
    a_z = -G + ratio * RHO * G / rho_s
    assert a_z / (-(1 - RHO / rho_s) * G) == pytest.approx(1.0, abs=0.02)


def test_a_neutral_sphere_stays_put():
    # Released after the liquid has settled around it, a sphere of the liquid's density must not move off:
    # its speed stays below the drift a 2 % buoyancy error would give against its drag, 0.02 rho g V / K
    # (measured at R = 0.5 dx: 0.33 of that bound, and 0.91 at R = dx where the held force is 1.2 % high;
    # eq 15 as printed drifts at 7.6x and 18x the bound). Stepped as YADE's
    # NewtonIntegrator steps (v += dt F / M, x += dt v), with the masses, step and weight handed to the
    # coupling for its relaxation factor, as sphdem/coupling/coupled_liquid.py does.
    radius = 0.5 * DX
    sim, coupling, X, R = tank_with_sphere(radius)
    V = 4 / 3 * math.pi * radius ** 3
    M = np.array([RHO * V])
    U = np.zeros((1, 3))
    while sim.time < HOLD:
        sim.begin_step()
        coupling.set_spheres(X, U, R)
        sim.end_step()
    X0 = X.copy()
    weight = np.array([[0.0, 0.0, -M[0] * G]])
    speeds = []
    while sim.time < HOLD + 0.1:
        dt = sim.dt
        U += dt * (coupling.sphere_forces + weight) / M[:, None]
        X += dt * U
        sim.begin_step()
        coupling.set_spheres(X, U, R, M)
        coupling.set_dem_time_step(dt)
        coupling.set_sphere_other_forces(weight)
        sim.end_step()
        speeds.append(abs(U[0, 2]))
    K = float(np.asarray(coupling.sphere_drag_coefficients)[0] / np.asarray(coupling.sphere_relaxation)[0])
    drift_2_percent = 0.02 * RHO * G * V / K
    late = max(speeds[len(speeds) // 2:])
    assert late < drift_2_percent, f"neutral sphere speed {late:.2e} m/s, a 2 % buoyancy error drifts at {drift_2_percent:.2e} m/s"
    assert np.abs(X - X0).max() < 0.02 * DX
