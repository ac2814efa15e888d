"""Kernel (eq 2) normalisation and gradient; exact pairwise antisymmetry => momentum conservation."""
import math

import numpy as np
import pytest

from sphdem import _core, scene as scene_mod
from sphdem.liquid.build import make_simulation


@pytest.mark.parametrize("h", [0.01, 0.37, 2.0])
def test_kernel_integrates_to_one(h):
    # Radial Simpson quadrature of 4 pi r^2 W: exact to ~1e-10 for this piecewise cubic.
    r = np.linspace(0, 2 * h, 4001)
    w = np.array([_core.kernel_value(float(x), h) for x in r]) * 4 * math.pi * r ** 2
    integral = (r[1] - r[0]) / 3 * (w[0] + w[-1] + 4 * w[1:-1:2].sum() + 2 * w[2:-1:2].sum())
    assert integral == pytest.approx(1.0, abs=1e-9)


def test_kernel_gradient_matches_finite_difference():
    h = 0.5
    for r in np.linspace(0.01, 2 * h - 0.01, 37):
        fd = (_core.kernel_value(r + 1e-7, h) - _core.kernel_value(r - 1e-7, h)) / 2e-7
        # Central difference error ~ eps^2 W''' plus round-off ~1e-16/1e-7 relative to A = 1/(pi h^3).
        assert abs(fd - _core.kernel_derivative(r, h)) < 1e-6 / (math.pi * h ** 4)
    assert _core.kernel_value(2 * h, h) == 0.0 and _core.kernel_derivative(2 * h, h) == 0.0


def test_isolated_liquid_conserves_momentum_to_round_off():
    # A fully periodic block (no walls, no gravity) with random velocities: every pair term is
    # antisymmetric, so total momentum may change only by summation round-off.
    dx = 0.01
    raw = {"name": "periodic_block",
           "liquid": {"sound_speed": 10.0, "kinematic_viscosity": 1e-3, "artificial_viscosity": 0.1,
                      "particle_spacing": dx, "regions": [{"box": {"lo": [0, 0, 0], "hi": [0.1, 0.1, 0.1]}}]},
           "domain": {"lo": [0, 0, 0], "hi": [0.1, 0.1, 0.1], "periodic": [True, True, True]},
           "gravity": [0, 0, 0], "time": {"end": 1.0}}
    scene = scene_mod.validate(raw)
    sim, particles = make_simulation(scene)
    rng = np.random.default_rng(7)
    v = np.asarray(sim.velocity)
    v[:] = rng.normal(0.0, 0.3, v.shape)  # zero-copy view: writes go into the engine
    m = np.asarray(sim.mass)
    p0 = (m[:, None] * v).sum(axis=0)
    scale = (m * np.linalg.norm(v, axis=1)).sum()
    v_start = v[np.argsort(np.asarray(sim.id))].copy()  # by id: the engine reorders particles in space
    sim.advance(1.0, 100)
    p1 = (m[:, None] * np.asarray(sim.velocity)).sum(axis=0)
    assert np.all(np.isfinite(p1))
    assert np.abs(p1 - p0).max() < 1e-12 * scale
    # Forces really acted (velocities changed by a good fraction), so the check is not vacuous.
    v_end = np.asarray(sim.velocity)[np.argsort(np.asarray(sim.id))]
    assert np.abs(v_end - v_start).max() > 0.05
