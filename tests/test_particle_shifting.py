"""Particle shifting (sph_module/include/sphdem/particle_shifting.hpp; issue 16, item 1).

Each drift moves a liquid particle by dr = -D grad C, D = A h U dt. Checked here: the sums it is built
from (concentration gradient and divergence of position) on lattices where they are known; the
free-surface treatment; the coupling's share beside a sphere; and what the term is for, the
Taylor-Green vortex's energy decay at Re = 100.
"""
import math

import numpy as np
import pytest

from sphdem import scene as scene_mod, verification
from sphdem.liquid.build import make_simulation

DX = 0.01


def slab(periodic_z: bool, shifting: dict | None = None, shear: float = 0.0):
    """A 12 x 12 x 12 dx block, periodic in x and y; in z periodic too, or a free surface on both sides.
    shear [m/s]: u_x = shear sin(2 pi y / side), so D = A h U dt > 0 (a uniform motion is not shifted)."""
    side = 12 * DX
    raw = {"name": "slab",
           "liquid": {"sound_speed": 10.0, "kinematic_viscosity": 1e-3, "particle_spacing": DX,
                      "clamp_negative_pressure": False,
                      "shifting": {"enabled": True, **(shifting or {})},
                      "regions": [{"box": {"lo": [0, 0, 0], "hi": [side, side, side]}}]},
           "domain": {"lo": [0, 0, 0] if periodic_z else [0, 0, -0.05],
                      "hi": [side, side, side] if periodic_z else [side, side, side + 0.05],
                      "periodic": [True, True, periodic_z]},
           "gravity": [0, 0, 0], "time": {"end": 1.0}}
    sim, _ = make_simulation(scene_mod.validate(raw))
    if shear:
        sim.velocity[:, 0] = shear * np.sin(2 * np.pi * np.array(sim.position)[:, 1] / side)
    return sim


def test_uniform_lattice_has_no_concentration_gradient_and_divergence_three():
    sim = slab(periodic_z=True)
    sums = sim.shifting_sums
    h = 1.3 * DX
    # |grad C| of a perfect lattice: zero by symmetry (round-off ~1e-12 / h); div r the same at every
    # particle, and 3 to the lattice's quadrature error of the kernel's second moment (measured 2.9886,
    # -0.38 %, at h = 1.3 dx).
    assert np.abs(sums[:, :3]).max() * h < 1e-10
    assert np.ptp(sums[:, 3]) < 1e-12 and abs(sums[0, 3] - 3.0) < 0.015


def test_a_displaced_particle_is_shifted_back_towards_its_site():
    sim = slab(periodic_z=True)
    x = np.array(sim.position)
    centre = np.array([6, 6, 6]) * DX - 0.5 * DX
    i = int(np.argmin(np.linalg.norm(x - centre, axis=1)))
    offset = np.array([0.2, -0.1, 0.05]) * DX
    sim.position[i] += offset
    sim.refresh_rates()
    grad = np.array(sim.shifting_sums)[i, :3]
    shift = -grad  # dr = -D grad C, D > 0
    cosine = shift @ -offset / (np.linalg.norm(shift) * np.linalg.norm(offset))
    # The restoring direction is exact to first order in the offset on a cubic lattice (isotropic
    # second moment), so the shift is within a few degrees of straight back.
    assert cosine > 0.99, f"shift not back towards the site: cos = {cosine:.4f}"


def test_free_surface_particles_are_found_and_shifted_along_the_surface_only():
    # A free slab in shear (so D > 0): its surface layers have a gradient of C along z.
    sim = slab(periodic_z=False, shear=1.0)
    x0, sums = np.array(sim.position), np.array(sim.shifting_sums)
    top = x0[:, 2] > 11 * DX
    assert np.all(sums[top, 3] < 2.75) and np.all(sums[np.abs(x0[:, 2] - 6 * DX) < DX, 3] > 2.9)
    sim.step()
    dz = np.array(sim.position)[:, 2] - x0[:, 2]  # drift along z is zero here; only a shift moves z
    # The first step's drift moves particles by v dt plus the shift; the surface layer's shift along
    # the normal is removed, so its z-motion is that of the run without shifting.
    ref = slab(periodic_z=False, shear=1.0, shifting={"enabled": False})
    ref.step()
    dz_ref = np.array(ref.position)[:, 2] - x0[:, 2]
    assert np.abs(dz - dz_ref)[top].max() < 1e-12
    # Without the treatment (thresholds below any particle's div r) the same layer is pushed outwards.
    raw = slab(periodic_z=False, shear=1.0, shifting={"surface_divergence": 0.01, "isolated_divergence": 0.0})
    raw.step()
    dz_raw = np.array(raw.position)[:, 2] - x0[:, 2]
    assert (dz_raw - dz_ref)[top].min() > 1e-9


def test_taylor_green_vortex_energy_decay_at_re_100():
    """Re = 100, c0 = 10 U, L / dx = 25, t = 0.5 s (the energy falls to 0.45). Measured (2-core VM):
    decay-rate error +2.5 % with shifting (A = 4, R = 0.2; -0.05 % at L / dx = 50), +86 % without it
    from the same perturbed lattice (the particle-scale disorder that viscosity drains). The issue's
    tolerance, 5 %, is twice the measured error at this coarse resolution."""
    on = verification.taylor_green(25, 0.5)
    assert abs(on["decay_rate_error"]) < 0.05, on
    assert abs(on["energy_error_end"]) < 0.05, on
    off = verification.taylor_green(25, 0.5, {"liquid.shifting.enabled": False})
    assert off["decay_rate_error"] > 0.3, off  # the term is what makes the difference


@pytest.mark.full
@pytest.mark.skipif(not __import__("os").environ.get("SPHDEM_FULL"), reason="full validation: SPHDEM_FULL=1")
def test_taylor_green_vortex_at_finer_resolution():
    # Measured -0.05 % (rate) at L / dx = 50, 25,000 particles, ~2.5 min on one core.
    assert abs(verification.taylor_green(50, 0.5)["decay_rate_error"]) < 0.02


def test_the_liquid_beside_a_sphere_sees_the_sphere_in_its_concentration():
    """The coupling adds each sphere's share (grad B, 3 B) to the sums: without it the liquid around a
    sphere would see a hole and be shifted into the ball. Sphere of R = 1.5 dx in a periodic lattice
    with the displaced liquid removed (the fill's cell fractions); the liquid within 2h of its surface."""
    from sphdem.coupling.setup import make_coupling
    side, radius = 12 * DX, 1.5 * DX
    centre = [side / 2, side / 2, side / 2]
    raw = {"name": "sphere_in_lattice",
           "liquid": {"sound_speed": 10.0, "kinematic_viscosity": 1e-3, "particle_spacing": DX,
                      "shifting": {"enabled": True},
                      "regions": [{"box": {"lo": [0, 0, 0], "hi": [side, side, side]}}]},
           "domain": {"lo": [0, 0, 0], "hi": [side, side, side], "periodic": [True, True, True]},
           "gravity": [0, 0, 0], "time": {"end": 1.0},
           "solids": {"spheres": [{"center": centre, "radius": radius}], "density": 1000.0, "fixed": True}}
    scene = scene_mod.validate(raw)
    alone, _ = make_simulation(scene)  # the same liquid, without the sphere's term
    sim, _ = make_simulation(scene)
    coupling, _ = make_coupling(scene, sim)
    coupling.set_spheres(np.array([centre]), np.zeros((1, 3)), np.array([radius]))
    sim.refresh_rates()
    h = 1.3 * DX
    x = np.array(sim.position)
    near = np.abs(np.linalg.norm(x - centre, axis=1) - radius) < 2 * h
    assert np.allclose(np.array(alone.position), x)  # same particles in the same order
    with_sphere, liquid_only = np.array(sim.shifting_sums)[near], np.array(alone.shifting_sums)[near]
    g_with = np.linalg.norm(with_sphere[:, :3], axis=1).mean() * h
    g_alone = np.linalg.norm(liquid_only[:, :3], axis=1).mean() * h
    # Measured: the sphere's share cancels most of the hole's gradient; what is left is the fill's
    # cell-fraction masses against the ball's exact volume (a few % of the hole's).
    assert g_with < 0.25 * g_alone, (g_with, g_alone)
    assert np.abs(with_sphere[:, 3] - 3.0).max() < 0.25 < np.abs(liquid_only[:, 3] - 3.0).max()
