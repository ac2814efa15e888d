"""The DEM's side of the SPH-DEM drag: the relaxation factor of the coupling (coupling/include/sphdem/coupling/
darcy.hpp, relaxation_factor; handed the DEM masses, step and other forces by sphdem/coupling/coupled_liquid.py).

YADE and LIGGGHTS add the liquid's force to a sphere explicitly, v' = v + dt F / M. With the plain drag
K (u - v) that multiplies the sphere's velocity relative to the liquid by 1 - K dt / M per step: stable only
for K dt / M < 2, and a dense bed in a viscous liquid has K dt / M in the tens to thousands. The coupling
instead hands over phi K (u - v) - (1 - phi)(F_other + F_p), phi = (1 - exp(-x)) / x, x = K dt / M: the
explicit step is then the exact solution over dt of M dv/dt = F_other + F_p + K (u - v) for constant forces,
and the liquid books the opposite. These tests drive one sphere in a periodic block of still liquid with a
Python DEM loop stepped as YADE's NewtonIntegrator steps (v += F/M dt, x += v dt)."""
import math

import h5py
import numpy as np
import pytest

from sphdem import _core, scene as scene_mod
from sphdem.coupling.coupled_liquid import CoupledLiquid

R, DEM_DT = 0.006, 1e-4  # sphere radius [m], DEM step [s]


def liquid(tmp_path, solver="implicit", fixed=False, gravity=(0.0, 0.0, 0.0)):
    """A periodic 0.1 m block of still liquid (nu = 0.05 m^2/s, 1,000 particles) with one sphere in it. With
    `gravity`, the liquid carries the opposite body force (it stays at rest) and the sphere has a weight."""
    raw = {"name": "drag", "gravity": list(gravity), "body_force": [-g for g in gravity], "time": {"end": 1.0},
           "dem": {"dt": DEM_DT},
           "liquid": {"sound_speed": 10.0, "kinematic_viscosity": 0.05, "artificial_viscosity": 0.0,
                      "particle_spacing": 0.01, "viscosity_solver": solver,
                      "regions": [{"box": {"lo": [0, 0, 0], "hi": [0.1] * 3}}]},
           "domain": {"lo": [0, 0, 0], "hi": [0.1] * 3, "periodic": [True, True, True]},
           "solids": {"spheres": [{"center": [0.05, 0.05, 0.05], "radius": R}], "density": 1000.0, "fixed": fixed},
           "coupling": {"viscous_multiplier": 1.0, "kozeny_carman_multiplier": 1.0},
           "output": {"series_interval": 1.0, "snapshot_interval": 0}}
    return CoupledLiquid(scene_mod.validate(raw), str(tmp_path / "drag.h5"), "test")


def sphere(x, v):
    return np.array([[*x, *v, R]])


def test_drag_coefficient_is_the_force_per_unit_relative_velocity(tmp_path):
    # A sphere the DEM holds (no relaxation factor), explicit drag: the force is a pressure part (the same
    # for +v and -v, the liquid being still) plus -K v. Half the difference is -K v exactly, to round-off.
    liq = liquid(tmp_path, solver="explicit", fixed=True)
    v = np.array([0.01, -0.004, 0.002])
    f_plus = liq.start(sphere([0.05, 0.05, 0.05], v))[0]
    k_plus = np.asarray(liq.coupling.sphere_drag_coefficients)[0]
    liq.coupling.set_spheres(np.array([[0.05, 0.05, 0.05]]), -v[None, :], np.array([R]))
    liq.sim.refresh_rates()
    f_minus = np.asarray(liq.coupling.sphere_forces)[0]
    k = np.asarray(liq.coupling.sphere_drag_coefficients)[0]
    # K does not depend on the sphere's velocity: equal to the last bits, which the liquid's density sum on two
    # OpenMP threads (dynamic schedule) may change between two evaluations (measured: 2 ulp).
    assert k > 0 and k == pytest.approx(k_plus, rel=1e-14)
    np.testing.assert_allclose(0.5 * (f_plus - f_minus), -k * v, rtol=1e-12, atol=1e-14 * k)


def dem_loop(tmp_path, ratio: float, steps: int = 40, relax: bool = True, push=(0.0, 0.0, 0.0), solver="implicit",
             gravity=(0.0, 0.0, 0.0)):
    """The sphere, given 0.01 m/s in still liquid (and a constant DEM force `push` [N] besides the liquid's),
    its mass set so that K dt / M = ratio with the plain drag coefficient K. relax=False withholds the masses
    from the coupling (the plain explicit drag). Returns (relative x-velocities, total momenta, K, M); the
    momenta at the step's instant: the liquid's after its closing kick, the sphere's leapfrog velocity
    v(n+1/2) advanced by the half kick dt/2 (F + push)/M that the next step opens with."""
    liq = liquid(tmp_path, solver=solver, gravity=gravity)
    x, v = np.array([0.05, 0.05, 0.05]), np.array([0.01, 0.0, 0.0])
    liq.coupling.set_spheres(x[None, :], v[None, :], np.array([R]))
    liq.sim.refresh_rates()
    k = float(np.asarray(liq.coupling.sphere_drag_coefficients)[0])  # without the factor
    m = k * DEM_DT / ratio
    liq.scene["solids"]["density"] = m / (4 / 3 * math.pi * R ** 3)
    f = liq.start(sphere(x, v))[0]
    if not relax:
        liq.sphere_mass = np.zeros(0)  # the coupling then gets no masses: no factor
    push = np.asarray(push, float) + m * np.asarray(gravity, float)  # the DEM applies the weight
    liquid_mask = np.asarray(liq.sim.kind) == 0
    history, momentum = [], []
    for _ in range(steps):
        v = v + (f + push) / m * DEM_DT
        x = x + v * DEM_DT
        f = liq.step(sphere(x, v), DEM_DT)[0]
        mv = np.asarray(liq.sim.mass)[liquid_mask, None] * np.asarray(liq.sim.velocity)[liquid_mask]
        u = mv.sum(axis=0) / np.asarray(liq.sim.mass)[liquid_mask].sum()
        history.append(v[0] - u[0])
        momentum.append(mv.sum(axis=0) + m * v + 0.5 * DEM_DT * (f + push))
    return np.array(history), np.array(momentum), k, m


@pytest.mark.parametrize("ratio", [1.9, 2.5])
def test_without_the_factor_the_explicit_drag_turns_unstable_above_two(tmp_path, ratio):
    # Why the factor is needed: with the plain drag the relative velocity is multiplied by |1 - ratio| per
    # step with the liquid held still: 0.9^40 = 0.015 and 1.5^40 = 1e7 over 40 steps. The implicit liquid
    # around the sphere follows it and lowers the effective ratio (at 2.1 the flips still decay slowly,
    # measured 0.09 after 40 steps; at 2.5 they grow). Bounds: below 0.1 and above 2.
    try:
        history, _, _, _ = dem_loop(tmp_path, ratio, relax=False)
    except _core.InstabilityError:  # the liquid around the sphere blew up first
        assert ratio > 2
        return
    growth = abs(history[-1]) / 0.01
    if ratio < 2:
        assert growth < 0.1, history
    else:
        assert growth > 2.0, history
        assert np.all(np.sign(history[1:]) != np.sign(history[:-1])), history  # overshoots every step


@pytest.mark.parametrize("ratio", [0.5, 10.0, 1000.0])
def test_relaxed_drag_is_monotone_and_exchanges_momentum_exactly(tmp_path, ratio):
    # With the factor the sphere's velocity relative to the liquid falls within one step to exp(-ratio) of
    # its start (bounded here by exp(-ratio/2): the liquid's own response slows it at ratio 0.5) and then
    # settles to the small slip that the lattice's pressure force on the moving sphere sustains (~1e-2 of
    # the start divided by the ratio); it never overshoots into an oscillation and never grows. It is
    # measured against the block's mean liquid velocity. Total momentum of liquid + sphere is conserved to
    # round-off (measured 3e-18 kg m/s); the liquid's drag is explicit here, so both sides
    # take every force in the same two half kicks. (With the implicit solver the liquid takes the drag in its
    # end-of-step solve and the DEM one step later: a momentum sum at one instant holds a step's drag in flight.)
    history, momentum, _, m = dem_loop(tmp_path, ratio, steps=20, solver="explicit")
    v0 = 0.01
    assert abs(history[0]) <= v0 * max(math.exp(-0.5 * ratio), 1e-6), history[:3]
    assert np.abs(history).max() < v0, history
    big = history[np.abs(history) > 1e-3 * v0]
    assert np.all(np.sign(big) == np.sign(big[0])) if len(big) else True, history  # no oscillation
    # Round-off scale: the 1,000 liquid momenta summed, each at most m_i v0 (1 kg of liquid in all); the
    # sphere's own momentum at ratio 1000 is 1e-6 of that, so it cannot set the scale.
    scale = 1.0 * v0 + m * v0
    assert np.abs(momentum - momentum[0]).max() < 1e-15 * scale, momentum


def test_relaxed_drag_keeps_the_slip_of_a_sphere_pulled_by_its_weight(tmp_path):
    # The sphere's weight M g pulls it through the liquid (which carries the opposite body force and stays
    # at rest) at K dt / M = 1, where the plain explicit drag is still stable (it relaxes in one step):
    # relaxed and plain must give the same slip, because the coupling is handed the weight and hands the
    # DEM phi (F_p + M g + K (u - v)) - M g. Measured: 1.8 % apart after 50 steps, 1.7 % after 100 (the
    # sphere moving through the lattice changes K by a few %). Bound 5 %. Without the weight the relaxed
    # slip would come out M g / (phi K), 1 / phi(1) = 1.58 times too large: checked too. (Contacts are not
    # handed over: sphdem/coupling/coupled_liquid.py, _other_forces, says why.)
    (tmp_path / "probe").mkdir()
    liq = liquid(tmp_path / "probe")
    liq.coupling.set_spheres(np.array([[0.05, 0.05, 0.05]]), np.zeros((1, 3)), np.array([R]))
    liq.sim.refresh_rates()
    k = float(np.asarray(liq.coupling.sphere_drag_coefficients)[0])
    m = k * DEM_DT / 1.0
    g = (0.5 * k * 0.01 / m, 0.0, 0.0)  # a weight that gives a slip of ~5 mm/s
    slips = {}
    for name, relax in (("plain", False), ("relaxed", True)):
        (tmp_path / name).mkdir()
        history, _, _, _ = dem_loop(tmp_path / name, 1.0, steps=100, relax=relax, gravity=g)
        slips[name] = history[[49, 99]]
    np.testing.assert_allclose(slips["relaxed"], slips["plain"], rtol=0.05)

    class NoWeight(CoupledLiquid):
        def _other_forces(self, bodies):
            return np.zeros((len(bodies), 3))

    (tmp_path / "no_weight").mkdir()
    original = globals()["CoupledLiquid"]
    try:
        globals()["CoupledLiquid"] = NoWeight
        history, _, _, _ = dem_loop(tmp_path / "no_weight", 1.0, steps=100, gravity=g)
    finally:
        globals()["CoupledLiquid"] = original
    assert np.all(history[[49, 99]] > 1.3 * slips["plain"]), (history[[49, 99]], slips["plain"])


def test_momentum_is_exact_with_liquid_sub_steps(tmp_path):
    # A DEM step of 1 ms against the liquid's stable step of ~0.27 ms: the liquid takes 4 sub-steps and is
    # kicked with the coupling force F_k at the end of each (half kicks at both ends of every sub-step). The
    # DEM gets the mean of F_1..F_n, so over a DEM step the liquid loses dt mean(F) + tau/2 (F_0 - F_n) and
    # the sphere gains dt mean(F): the sum liquid + M v + dt mean(F) - tau/2 F_n is invariant, to
    # round-off. (Handing the DEM only the last sub-step's force, as before, breaks it by 1e-4 kg m/s in the
    # first step here, 1 % of the scale below and 10x the sphere's own momentum.)
    liq = liquid(tmp_path, solver="explicit")
    dt = 1e-3
    x, v = np.array([0.05, 0.05, 0.05]), np.array([0.01, 0.0, 0.0])
    m = 1000.0 * 4 / 3 * math.pi * R ** 3  # neutrally dense: K dt / M ~ 0.1
    f = liq.start(sphere(x, v))[0]
    mask = np.asarray(liq.sim.kind) == 0
    totals, subs = [], []
    for _ in range(12):
        v = v + f / m * dt
        x = x + v * dt
        f = liq.step(sphere(x, v), dt)[0]
        last = np.asarray(liq.coupling.sphere_forces)[0]
        tau = dt / liq.n_sub
        p_liquid = (np.asarray(liq.sim.mass)[mask, None] * np.asarray(liq.sim.velocity)[mask]).sum(axis=0)
        totals.append(p_liquid + m * v + dt * f - 0.5 * tau * last)
        subs.append(liq.n_sub)
    assert min(subs) >= 3, subs
    totals = np.array(totals)
    scale = 1.0 * 0.01 + m * 0.01  # the liquid's 1 kg and the sphere at the start speed
    assert np.abs(totals - totals[0]).max() < 1e-14 * scale, totals - totals[0]


def test_first_forces_include_the_drag_with_the_implicit_solver_too(tmp_path):
    # Before any step the implicit solver has not run, so the drag's reaction is booked at the current
    # velocities: the first forces a DEM gets are the explicit evaluation's, to round-off. (Without that
    # booking the sphere, moving at 0.01 m/s in still liquid, would start with the pressure part only.)
    bodies = sphere([0.05, 0.05, 0.05], [0.01, -0.004, 0.002])
    (tmp_path / "i").mkdir()
    (tmp_path / "e").mkdir()
    implicit = liquid(tmp_path / "i", solver="implicit").start(bodies)[0]
    explicit = liquid(tmp_path / "e", solver="explicit").start(bodies)[0]
    assert np.linalg.norm(explicit) > 1e3 * np.linalg.norm(explicit - implicit)
    np.testing.assert_allclose(implicit, explicit, rtol=1e-9, atol=1e-12 * np.linalg.norm(explicit))
