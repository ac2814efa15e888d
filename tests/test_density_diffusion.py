"""Continuity density with delta-SPH density diffusion (sph_module/include/sphdem/density_continuity.hpp;
issue 16, item 1): each part of d rho/dt against a field where the answer is known, the conservation the
diffusion must keep, the hydrostatic correction, and what the option is for (a still tank's single-particle
pressure within 1 %, where summation leaves 3 %), with the dam break and the impact as checks that nothing
else got worse."""
import numpy as np
import pytest

from conftest import REPO
from sphdem import scene as scene_mod, verification
from sphdem.liquid.build import make_simulation
from sphdem.liquid.output import read_series
from sphdem.liquid.run import run_scene

DX, H_FACTOR, C0, DELTA = 0.01, 1.3, 10.0, 0.1
H = H_FACTOR * DX


def block(cells, periodic, gravity=(0.0, 0.0, 0.0), hydrostatic_correction=True):
    """A lattice block of cells[a] x dx with continuity density; free surfaces on the axes not periodic."""
    side = np.array(cells) * DX
    raw = {"name": "block",
           "liquid": {"sound_speed": C0, "kinematic_viscosity": 1e-3, "particle_spacing": DX,
                      "clamp_negative_pressure": False,
                      "density": {"method": "continuity", "diffusion": DELTA,
                                  "hydrostatic_correction": hydrostatic_correction},
                      "regions": [{"box": {"lo": [0, 0, 0], "hi": side.tolist()}}]},
           "domain": {"lo": [0.0 if p else -0.05 for p in periodic],
                      "hi": [s if p else s + 0.05 for s, p in zip(side, periodic)], "periodic": list(periodic)},
           "gravity": list(gravity), "time": {"end": 1.0}}
    sim, _ = make_simulation(scene_mod.validate(raw))
    return sim


def rate_for(sim, velocity=None, density=None):
    """d rho/dt [kg/m^3/s] at the given velocities (also shown to the terms as the v(n+1) estimate) and densities."""
    if velocity is not None:
        sim.velocity[...] = velocity
        sim.viscous_velocity[...] = velocity
    if density is not None:
        sim.density[...] = density
    sim.refresh_rates()
    return np.array(sim.density_rate)


def test_rigid_motion_leaves_the_density_unchanged():
    # u = U + w x (x - c): u_ij . x_ij = (w x x_ij) . x_ij = 0 for every pair, exactly, so the rate is
    # round-off (scale rho0 |w| = 2.3e3 kg/m^3/s; measured 1.8e-12).
    sim = block((12, 12, 12), (False, False, False))
    x = np.array(sim.position)
    u = np.cross([0.3, -1.0, 2.0], x - x.mean(axis=0)) + [0.5, 0.1, -0.2]
    assert np.abs(rate_for(sim, velocity=u)).max() < 1e-9


def test_uniform_expansion_gives_minus_rho_div_u():
    # u = eps (x - c): d rho/dt = -rho0 div u = -3 eps rho0 at every particle whose support is full. On
    # the lattice the sum is -eps rho0 (div r), div r = 2.9886 at h = 1.3 dx (test_particle_shifting),
    # so -0.38 %; the bound 1 % fails for any wrong factor in the term.
    sim = block((12, 12, 12), (False, False, False))
    x = np.array(sim.position)
    c, eps = x.mean(axis=0), 0.1
    rate = rate_for(sim, velocity=eps * (x - c))
    interior = np.all(np.abs(x - c) < 6 * DX - 2 * H - 1e-9, axis=1)
    assert interior.sum() == 216
    ratio = rate[interior] / (-3.0 * eps * 1000.0)
    assert np.abs(ratio - 1.0).max() < 0.01, (ratio.min(), ratio.max())


def test_diffusion_of_a_density_wave_is_delta_h_c0_times_its_laplacian():
    # At rest, rho = rho0 (1 + a sin kx): the continuity part is zero and the diffusion is the SPH
    # Laplacian (Brookshaw's form) times delta h c0, so d rho/dt = -delta h c0 k^2 a rho0 sin kx. At
    # k h = 0.34 (24 dx per wave) the kernel's truncation error makes it 2.1 % weak (measured); 3 %.
    sim = block((24, 9, 9), (True, True, True))
    x = np.array(sim.position)
    k, a = 2 * np.pi / (24 * DX), 1e-3
    rho = 1000.0 * (1 + a * np.sin(k * x[:, 0]))
    rate = rate_for(sim, density=rho)
    expected = -DELTA * H * C0 * k * k * a * 1000.0 * np.sin(k * x[:, 0])
    assert np.abs(rate - expected).max() < 0.03 * np.abs(expected).max()
    # It moves density from dense to light without creating any: sum_i V_i d rho_i/dt = 0, since each pair's
    # exchange is antisymmetric (measured 9e-17 of the sum of magnitudes).
    volume = np.array(sim.mass) / rho
    assert abs(volume @ rate) < 1e-12 * np.abs(volume * rate).sum()


@pytest.mark.parametrize("correction", [True, False], ids=["Fourtakas", "plain"])
def test_a_column_at_its_hydrostatic_density_is_not_diffused(correction):
    # A free column (surfaces at top and bottom, periodic sideways) at rest with the Tait density of
    # rho0 g (H - z): with the correction the diffusion sees no excess and the rate is the residual of
    # the midpoint rule for the Tait law (measured 1.7e-4 kg/m^3/s). Plain Molteni-Colagrossi diffusion
    # drives the column towards uniform density wherever a support is cut (measured 114 kg/m^3/s), the
    # drift Fourtakas et al. (2019) corrected.
    sim = block((9, 9, 20), (True, True, False), gravity=(0.0, 0.0, -9.81), hydrostatic_correction=correction)
    x = np.array(sim.position)
    stiffness = C0 ** 2 * 1000.0 / 7.0
    rho = 1000.0 * (1 + 1000.0 * 9.81 * (20 * DX - x[:, 2]) / stiffness) ** (1 / 7)
    worst = np.abs(rate_for(sim, density=rho)).max()
    if correction:
        assert worst < 1e-2
    else:
        assert worst > 10.0


def test_a_still_tank_holds_single_particle_pressure_within_one_percent(tmp_path):
    # Issue 16's single-particle target (1 %). Summation leaves the 2 dx layer mode (3.3 %, test_hydrostatic);
    # continuity removes most of it and the diffusion the rest: measured 0.30 % at t = 0.5 s (0.33 % at
    # 1 s; from a cold start 0.21 %), probe 0.32 %. The bounds, 0.6 %, fail each part taken away: plain
    # continuity (delta = 0) leaves 0.83 % per particle, diffusion without the hydrostatic correction 1.2 %
    # at the probes.
    r = verification.hydrostatic(0.01, 0.5, tmp_path, {"liquid.density.method": "continuity"})
    assert r["status"] == "completed"
    assert r["particle_error_max"] < 0.006, r
    assert r["probe_error_max"] < 0.006, r
    assert r["max_speed"] < 1e-3 * r["speed_scale_sqrt_gH"], r


def test_dam_break_and_impact_with_continuity(tmp_path):
    # The surge front stays in the Martin & Moyce band of test_dam_break (measured 12.1 % at dx = 20 mm,
    # summation 12.1 %), and the drop impact keeps its water hammer (v/c0 = 0.167; measured 0.125, the
    # diffusion smooths the peak) with an energy that never grows.
    r = verification.dam_break_front(0.02, 0.3, tmp_path, plot=False, overrides={"liquid.density.method": "continuity"})
    assert r["status"] == "completed" and r["front_max_abs_relative_error"] < 0.20, r
    assert all(e > -0.05 for e in r["front_relative_error"]), r
    scene = scene_mod.load(REPO / "studies" / "hard_cases" / "drop_impact.json", {"liquid.density.method": "continuity"})
    result = run_scene(scene, tmp_path / "drop.h5", quiet=True)
    assert result["status"] == "completed", result["message"]
    s = read_series(tmp_path / "drop.h5")
    v_over_c = 5.0 / scene["liquid"]["sound_speed"]
    assert 0.6 * v_over_c < s["max_density_error"].max() < 1.3 * v_over_c
    e = s["kinetic_energy"] + s["potential_energy"]
    assert e.max() <= e[0] * (1 + 1e-3)


def test_continuity_is_refused_with_an_external_term():
    # The coupling adds the solids to a summed density (eq 15): attaching it to a continuity liquid is
    # refused by name rather than silently double-counting the solids.
    from sphdem import _core
    sim = block((12, 12, 12), (True, True, True))
    with pytest.raises(_core.ParameterError, match="'density.method' = continuity: is not available with an external term"):
        sim.add_external_term(_core.SphDemCoupling(_core.CouplingParameters.from_fluid(sim.config.fluid), sim.config.domain))


def test_hydrostatic_start_sets_the_tait_density_of_every_particle():
    # With continuity the density is state: the fill hands each particle the Tait density of
    # rho0 g (H - z) at its uncompressed height (build.start_density), so the pressure starts hydrostatic
    # up to the free surface, where summation's kernel deficit would read zero. The compression lowers the
    # column by int (1 - rho0/rho) dz = 0.49 mm (0.25 % of H at c0 = 20 m/s), and the reference keeps
    # H = 0.2 m: measured 0.24 % of rho0 g H; 0.3 %. (Order matters: the engine sorts its particles,
    # so a density handed over by position index instead of id was 95 % off.)
    from sphdem.analysis.analytic import hydrostatic_pressure
    scene = verification.load("hydrostatic", {"liquid.hydrostatic_start": True, "liquid.density.method": "continuity"})
    sim, _ = make_simulation(scene)
    fluid = np.asarray(sim.kind) == 0
    x, p = np.asarray(sim.position)[fluid], np.asarray(sim.pressure)[fluid]
    ref = hydrostatic_pressure(x[:, 2], 0.2, 1000.0, 9.81)
    assert np.abs(p - ref).max() < 0.003 * 1000 * 9.81 * 0.2
