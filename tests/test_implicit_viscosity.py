"""Implicit (backward-Euler) viscosity and SPH-DEM drag (sph_module/src/implicit_viscosity.cpp): the step
follows the acoustic limit instead of 0.125 h^2/nu or the drag bound, and accuracy holds.

- Poiseuille start-up (the benchmark of test_poiseuille.py) at 12x the explicit viscous limit stays
  within the benchmark's 2 % L2 target at L/dx = 20.
- A periodic liquid with random velocities: momentum conserved to the solver tolerance (the operator's
  rows sum to zero), kinetic energy falls (the solve only dissipates).
- Liquid driven by a body force through a dense bed of fixed spheres at Phi = 0.9, where eq 19's lambda
  is 52: at 361x the explicit drag bound the liquid reaches the Darcy velocity f / Gamma (a steady state,
  which backward Euler keeps exactly), and the reaction on the spheres balances the body force.
"""
import math

import numpy as np
import pytest

from sphdem import _core, verification
from sphdem.analysis.analytic import poiseuille_startup
from sphdem.liquid.output import read_snapshots
from sphdem.liquid.run import run_scene
from test_coupling_physics import attach, periodic_block, simulation


def test_poiseuille_at_twelve_times_the_explicit_viscous_limit(tmp_path):
    gap, force, nu, layers, t_end = 1e-3, 2e-4, 1e-6, 20, 0.5
    dx = gap / layers
    side = 10 * dx
    scene = verification.load("poiseuille", {
        "liquid.particle_spacing": dx, "domain.hi": [side, side, gap],
        "liquid.regions": [{"box": {"lo": [0, 0, 0], "hi": [side, side, gap]}}], "time.end": t_end,
        "output.snapshot_interval": t_end / 5, "liquid.viscosity_solver": "implicit"})
    out = tmp_path / "p.h5"
    result = run_scene(scene, out, quiet=True)
    assert result["status"] == "completed"
    h = scene["liquid"]["smoothing_length_factor"] * dx
    explicit_limit = 0.125 * h * h / nu
    dt = t_end / result["steps"]
    assert dt > 10 * explicit_limit, f"dt {dt:.3g} s is only {dt / explicit_limit:.1f} x the explicit limit"
    last = read_snapshots(out)[-1]
    exact = poiseuille_startup(last["position"][:, 2], last["time"], force, nu, gap)
    l2 = math.sqrt(((last["velocity"][:, 0] - exact) ** 2).sum() / (exact ** 2).sum())
    # Same target as the explicit benchmark (explicit: 1.83 %; implicit at 12x: 1.92 % measured).
    assert l2 < 0.02, l2


def test_implicit_solve_conserves_momentum_and_only_dissipates():
    scene, particles, cfg = periodic_block(0.01, sound_speed=10.0, nu=2.0)
    iv = cfg.implicit_viscosity
    iv.enabled = True
    cfg.implicit_viscosity = iv
    sim = simulation(particles, cfg)
    rng = np.random.default_rng(5)
    v = np.asarray(sim.velocity)
    v[:] = rng.normal(0.0, 0.1, v.shape)
    m = np.asarray(sim.mass)
    p0 = (m[:, None] * v).sum(axis=0)
    scale = (m * np.linalg.norm(v, axis=1)).sum()
    ke = [0.5 * (m * (v ** 2).sum(axis=1)).sum()]
    for _ in range(6):
        sim.step()
        vv = np.asarray(sim.velocity)
        ke.append(0.5 * (m * (vv ** 2).sum(axis=1)).sum())
    d = sim.diagnostics()
    assert sim.dt > 10 * d["explicit_viscous_limit"]
    assert d["implicit_iterations"] > 0
    # The liquid-liquid operator is a graph Laplacian: its rows sum to zero, so momentum changes only by
    # the solve's residual, below tolerance (1e-8) x |b|. Measured ~1e-11 of sum |m v|.
    drift = np.abs((m[:, None] * np.asarray(sim.velocity)).sum(axis=0) - p0).max()
    assert drift < 1e-8 * scale, drift / scale
    # Viscosity damps the random field; the pressure waves it starts carry a little energy back and
    # forth, so "falls" is checked over the run and step by step within 1 % of the start.
    assert ke[-1] < 0.5 * ke[0]
    assert all(b < a + 0.01 * ke[0] for a, b in zip(ke, ke[1:]))


def dense_bed(implicit: bool):
    """A periodic 60 mm box: a 6 mm liquid lattice whose particles carry a tenth of the usual mass (liquid
    part of the density 0.1 rho0) and, at the centre of every lattice cell, a fixed sphere of R = 3.6 mm
    whose eq 15 solid part is 0.9 rho0. Phi = 0.9 at every liquid particle, the solid load the paper is
    built for, with the density rho0 and uniform (no pressure forces). The mixer's liquid (nu = 0.2 m^2/s,
    c0 = 30 m/s), the paper's C = 8.07e-7 m^2 and k_visc = 3.08: lambda = 52. Driven along x by a body
    force of 2 m/s^2, the liquid reaches the Darcy velocity where drag balances it."""
    dx = 0.006
    scene, particles, cfg = periodic_block(dx, size=0.06, sound_speed=30.0, nu=0.2)
    cfg.body_force = [2.0, 0.0, 0.0]
    iv = cfg.implicit_viscosity
    iv.enabled = implicit
    cfg.implicit_viscosity = iv
    sim = simulation(particles, cfg, mass_factor=0.1)
    X = (np.asarray(particles["position"]) + 0.5 * dx) % 0.06
    R = np.full(len(X), (0.9 * dx ** 3 * 3 / (4 * math.pi)) ** (1 / 3))
    params = _core.CouplingParameters.from_fluid(cfg.fluid)
    params.darcy_constant = 8.07e-7
    params.viscous_multiplier = 3.08
    coupling = _core.SphDemCoupling(params, cfg.domain)
    coupling.set_spheres(X, np.zeros_like(X), R)
    attach(sim, coupling)
    return sim, coupling


def test_darcy_flow_through_a_dense_bed_far_above_the_drag_bound():
    sim_e, coupling_e = dense_bed(False)
    phi = np.asarray(coupling_e.solid_fraction)
    assert phi.min() == pytest.approx(0.9, abs=1e-3) and phi.max() == pytest.approx(0.9, abs=1e-3)
    assert "drag bound" in sim_e.diagnostics()["dt_bound"]
    # The explicit bound is 0.5 / Gamma with Gamma = sum_s gamma_is, the same for every particle here, so
    # the steady Darcy velocity is f / Gamma = 2 f dt_bound (an explicit run reaches it: 7.1955e-7 m/s
    # measured after 5,560 steps; backward Euler: 7.1994e-7 after 16).
    drag_bound = sim_e.dt
    darcy_velocity = 2.0 / (0.5 / drag_bound)
    sim_i, coupling_i = dense_bed(True)
    assert sim_i.dt > 100 * drag_bound, (sim_i.dt, drag_bound)  # measured: 361 x
    sim_i.advance(1e-3, 10 ** 5)  # 15 steps; 1 / Gamma = 4 dt_bound, so the liquid is at steady state
    u = np.asarray(sim_i.velocity)
    assert u[:, 0].mean() == pytest.approx(darcy_velocity, rel=0.005)
    assert np.abs(u[:, 1:]).max() < 1e-3 * darcy_velocity
    # The spheres hold the liquid: their drag force balances the body force on it.
    m = np.asarray(sim_i.mass)
    assert np.asarray(coupling_i.sphere_forces)[:, 0].sum() == pytest.approx(2.0 * m.sum(), rel=1e-3)
