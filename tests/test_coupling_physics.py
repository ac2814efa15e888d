"""SPH-DEM coupling (coupling/, Zhu, Wu & Yin 2021 sec 2.3) at the physics level: a neutrally buoyant
sphere at rest stays at rest, the pressure force on a sphere in a hydrostatic column is its buoyancy,
and liquid + spheres conserve momentum in a coupled run driven from Python.

The spheres are moved here by the same kick-drift-kick leapfrog as the liquid, split around the
liquid's drift with Simulation.begin_step() / end_step(), so that a DEM backend's loop is mimicked:
    V += dt/2 F/M; X += dt V; sim.begin_step(); coupling.set_spheres(X, V + dt/2 F/M, R);
    sim.end_step(); V += dt/2 F_new/M
"""
import math

import numpy as np
import pytest

from conftest import load_scene
from sphdem import _core, scene as scene_mod
from sphdem.liquid.build import FLUID, make_config, make_particles

RHO0, G = 1000.0, 9.81


def attach(sim, coupling):
    """sim.add_external_term(coupling) where bindings.cpp exposes it, else coupling.attach(sim); the same
    here, as every coupling below is built with its Simulation's domain."""
    if hasattr(sim, "add_external_term"):
        sim.add_external_term(coupling)
    else:
        coupling.attach(sim)


def periodic_block(dx=0.01, size=0.1, sound_speed=10.0, nu=1e-3, alpha=0.0):
    raw = {"name": "periodic_block",
           "liquid": {"sound_speed": sound_speed, "kinematic_viscosity": nu, "artificial_viscosity": alpha,
                      "particle_spacing": dx, "regions": [{"box": {"lo": [0, 0, 0], "hi": [size] * 3}}]},
           "domain": {"lo": [0, 0, 0], "hi": [size] * 3, "periodic": [True, True, True]},
           "gravity": [0, 0, 0], "time": {"end": 1.0}}
    scene = scene_mod.validate(raw)
    particles = make_particles(scene)
    return scene, particles, make_config(scene, particles)


def simulation(particles, cfg, keep=None, mass_factor=1.0):
    keep = np.arange(len(particles["mass"])) if keep is None else keep
    return _core.Simulation(particles["position"][keep], particles["velocity"][keep],
                            particles["mass"][keep] * mass_factor, particles["kind"][keep],
                            np.arange(len(keep), dtype=np.int64), cfg)


def coupled_step(sim, coupling, X, U, R, M):
    """One leapfrog step of liquid and spheres; X, U updated in place."""
    dt = sim.dt
    U += 0.5 * dt * coupling.sphere_forces / M[:, None]
    X += dt * U
    sim.begin_step()
    coupling.set_spheres(X, U + 0.5 * dt * coupling.sphere_forces / M[:, None], R)
    sim.end_step()
    U += 0.5 * dt * coupling.sphere_forces / M[:, None]


# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("model", ["point", "finite_volume"])
@pytest.mark.parametrize("case", ["replaces_a_particle", "overlaps_the_liquid"])
def test_neutral_sphere_at_rest_stays_at_rest(case, model):
    # Fully periodic block, no gravity, masses 1 % above the lattice value so the liquid carries a
    # uniform pressure (~0.07 B) whose pair forces must cancel. The sphere sits at a point of full cubic
    # symmetry of the lattice: at a node in place of the particle it replaces (same liquid mass and
    # volume: the density field is unchanged, the liquid stays still), or at a cell centre on top of
    # the liquid (eq 15 then raises the density around it and the liquid is pushed out radially,
    # symmetrically). No vector is invariant under the cubic group, so the net force is zero up to
    # summation round-off: |F| <= 1e-12 of P_s pi R^2, the force P_s exerts on one hemisphere's
    # projected area (measured ~1e-14). Over 50 steps the sphere's velocity stays at round-off:
    # below 1e-12 of t P_s pi R^2 / M, the speed that one unbalanced hemisphere would give it. Both sphere
    # models (the finite-volume sphere changes the density around it even in place of a particle, so the
    # liquid flows there too, symmetrically).
    dx = 0.01
    scene, particles, cfg = periodic_block(dx)
    x, m = particles["position"], particles["mass"][0]
    if case == "replaces_a_particle":
        centre = np.array([0.045, 0.045, 0.045])  # a lattice node
        keep = np.flatnonzero(np.linalg.norm(x - centre, axis=1) > 1e-9)
    else:
        centre = np.array([0.05, 0.05, 0.05])  # a cell centre
        keep = None
    sim = simulation(particles, cfg, keep, mass_factor=1.01)
    V = 1.01 * m / RHO0  # the volume of one liquid particle at this density
    R = np.array([(3 * V / (4 * math.pi)) ** (1 / 3)])
    M = np.array([RHO0 * V])  # liquid density: neutrally buoyant (irrelevant here without gravity)
    params = _core.CouplingParameters.from_fluid(cfg.fluid)
    params.sphere_model = getattr(_core.SphereModel, model)
    coupling = _core.SphDemCoupling(params, cfg.domain)
    X, U = centre[None, :].copy(), np.zeros((1, 3))
    coupling.set_spheres(X, U, R)
    attach(sim, coupling)
    assert coupling.pair_count > 20
    P_s = coupling.sphere_pressure[0]
    assert P_s > 0.01 * RHO0 * cfg.fluid.sound_speed ** 2 / 7  # a real background pressure
    hemisphere = P_s * math.pi * R[0] ** 2
    assert np.abs(coupling.sphere_forces).max() < 1e-12 * hemisphere

    for _ in range(50):
        coupled_step(sim, coupling, X, U, R, M)
    v_ref = sim.time * hemisphere / M[0]
    assert np.abs(U).max() < 1e-12 * v_ref
    assert np.abs(X - centre).max() < 1e-12 * dx
    liquid_speed = sim.diagnostics()["max_speed"]
    if case == "replaces_a_particle" and model == "point":
        assert liquid_speed < 1e-10  # nothing disturbed the liquid
    elif model == "point":
        assert liquid_speed > 1e-2   # the liquid did flow (pushed out by eq 15), the sphere did not


# --------------------------------------------------------------------------------------------------
def sphere_in_hydrostatic_column(radius_over_dx=None):
    """The hydrostatic tank (0.1 x 0.1 x 0.2 m water, c0 = 20 m/s, dx = 0.01 m) pre-compressed to
    equilibrium, with a sphere at rest in place of the liquid particle nearest (0.05, 0.05, 0.1) m.
    radius None: the sphere has that particle's volume m/rho0 (R = 0.62 dx), so its eq 15 mass is the
    particle's mass and the density around it is undisturbed. Returns (sim, coupling, V, centre)."""
    scene = load_scene("hydrostatic", liquid__hydrostatic_start=True)
    dx = scene["liquid"]["particle_spacing"]
    particles = make_particles(scene)
    cfg = make_config(scene, particles)
    x, kind, m = particles["position"], particles["kind"], particles["mass"]
    liquid = np.flatnonzero(kind == FLUID)
    replaced = liquid[np.argmin(np.linalg.norm(x[liquid] - [0.05, 0.05, 0.1], axis=1))]
    X = x[replaced][None, :].copy()
    sim = simulation(particles, cfg, np.setdiff1d(np.arange(len(m)), [replaced]))
    if radius_over_dx is None:
        R = (3 * m[replaced] / RHO0 / (4 * math.pi)) ** (1 / 3)
    else:
        R = radius_over_dx * dx
    params = _core.CouplingParameters.from_fluid(cfg.fluid)
    params.sphere_model = _core.SphereModel.point  # eq 15 as printed: the premise of the t = 0 check below
    params.viscous_multiplier = 3.08  # the paper's
    coupling = _core.SphDemCoupling(params, cfg.domain)
    coupling.set_spheres(X, np.zeros((1, 3)), np.array([R]))
    attach(sim, coupling)
    return sim, coupling, 4 / 3 * math.pi * R ** 3, X[0]


def test_pressure_force_on_a_sphere_in_a_hydrostatic_column_is_its_buoyancy():
    # At t = 0, with everything at rest, the coupling force is the eq 6 pressure term only, whose
    # lattice sum approximates m_s/rho (-grad P) = rho0 V g upward (m_s = rho0 V by eq 15).
    #
    # Measured F_z / (rho0 g V) = 0.9941 at dx = 0.01 m and at dx = 0.005 m, 0.993-0.995 at depths
    # 0.06-0.14 m and with c0 = 40 m/s; the lateral force is ~1e-15 N (symmetry). The 0.6 % is the
    # SPH gradient's lattice error (it does not shrink with dx: h/dx is fixed). Tolerance 2 %.
    # (A sphere that does not displace exactly the liquid it replaces perturbs the density around it,
    # and until the liquid relaxes that pressure perturbation dominates: R = dx in place of one
    # particle gives 1.59 at t = 0 -- eq 15 needs the liquid to have made room for the solid; see the
    # relaxed test below.)
    sim, coupling, V, centre = sphere_in_hydrostatic_column()
    assert coupling.sphere_count == 1 and coupling.pair_count > 20
    assert 0.6 < (3 * V / (4 * math.pi)) ** (1 / 3) / 0.01 < 0.65  # R ~ 0.62 dx
    # The sphere carries the hydrostatic pressure of its centre (Shepard average of its neighbours).
    H = 0.2
    P_hydrostatic = RHO0 * G * (H - centre[2])
    assert abs(coupling.sphere_pressure[0] - P_hydrostatic) < 0.01 * RHO0 * G * H
    F = coupling.sphere_forces[0]
    buoyancy = RHO0 * G * V
    ratio = F[2] / buoyancy
    assert abs(ratio - 1.0) < 0.02, f"F_z / (rho0 g V) = {ratio:.4f}"
    assert np.abs(F[:2]).max() < 1e-9 * buoyancy

    # A sphere twice as dense as the liquid starts with a = g + F/M = -(1 - rho_l/rho_s) g e_z.
    rho_s = 2 * RHO0
    a_z = -G + F[2] / (rho_s * V)
    expected = -(1 - RHO0 / rho_s) * G
    assert abs(a_z / expected - 1.0) < 0.02


# The relaxed buoyancy of held and free spheres of 0.5-2 dx, with the default finite-volume sphere, is
# tested in test_buoyancy.py (2 %); the point sphere of eq 15 as printed gets 0.79 of it at R = dx.


# --------------------------------------------------------------------------------------------------
def test_coupled_run_conserves_total_momentum():
    # Periodic block with random liquid velocities (the existing momentum test's set-up), three spheres
    # overlapping the liquid at random places with random velocities and the paper's solid/liquid
    # density ratio 5, Darcy multiplier on (C = 1e-5 m^2 ~ 0.1 R^2, so lambda - 1 = O(0.1)) and
    # k_visc = 3.08. Each coupling pair gives the sphere exactly -m_i times the liquid particle's
    # acceleration contribution and the leapfrog kicks both sides with the same forces, so the total
    # momentum may change only by round-off: 1e-10 of sum |m v| (measured ~1e-15).
    dx = 0.01
    scene, particles, cfg = periodic_block(dx, sound_speed=10.0, nu=1e-3, alpha=0.1)
    sim = simulation(particles, cfg)
    rng = np.random.default_rng(3)
    v = np.asarray(sim.velocity)
    v[:] = rng.normal(0.0, 0.3, v.shape)
    m = np.asarray(sim.mass)

    R = dx * np.array([0.5, 0.6, 0.7])
    M = 5 * RHO0 * 4 / 3 * math.pi * R ** 3
    X = rng.uniform(0.0, 0.1, (3, 3))
    U = rng.normal(0.0, 0.3, (3, 3))
    params = _core.CouplingParameters.from_fluid(cfg.fluid)
    params.darcy_constant = 1e-5
    params.viscous_multiplier = 3.08
    coupling = _core.SphDemCoupling(params, cfg.domain)
    coupling.set_spheres(X, U, R)
    attach(sim, coupling)

    def momentum():
        return (m[:, None] * np.asarray(sim.velocity)).sum(axis=0) + (M[:, None] * U).sum(axis=0)

    scale = (m * np.linalg.norm(np.asarray(sim.velocity), axis=1)).sum() + (M * np.linalg.norm(U, axis=1)).sum()
    p0, U0 = momentum(), U.copy()
    work = 0.0
    for _ in range(50):
        coupled_step(sim, coupling, X, U, R, M)
        work += np.abs(coupling.sphere_forces).sum() * sim.dt
        assert coupling.pair_count > 0
    drift = np.abs(momentum() - p0).max()
    assert drift < 1e-10 * scale, f"momentum drift {drift / scale:.3g} of sum |m v|"
    # The coupling really acted: the spheres' momentum changed by a good fraction of its own scale.
    assert np.abs(M[:, None] * (U - U0)).sum() > 0.05 * (M * np.linalg.norm(U0, axis=1)).sum()
    assert work > 0
