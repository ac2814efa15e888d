"""Hydrostatic tank: the pressure settles to rho0 g (H - z) with no spurious currents."""
import numpy as np

from sphdem import verification
from sphdem.analysis.analytic import hydrostatic_pressure
from sphdem.liquid.build import make_simulation


def test_hydrostatic_pressure_profile(tmp_path):
    # 0.5 s is 12 acoustic periods (4H/c0 = 0.04 s); the viscous decay time of the slowest mode
    # (2H/pi)^2/nu = 0.8 s, so most sloshing from the start-up is gone and the profile has settled.
    r = verification.hydrostatic(0.01, 0.5, tmp_path)
    assert r["status"] == "completed"
    # Kernel-probe pressure (what a sensor reads) within 2 % of rho0 g H (measured 0.6 %).
    assert r["probe_error_max"] < 0.02, r
    # Single particles carry the known 2 dx layer noise of weakly compressible SPH (measured 3.3 %);
    # bound it so a regression to much noisier pressure fails.
    assert r["particle_error_max"] < 0.06, r
    # Spurious currents: below 0.1 % of the gravity-wave speed sqrt(g H) = 1.4 m/s.
    assert r["max_speed"] < 1e-3 * r["speed_scale_sqrt_gH"], r


def test_hydrostatic_start_removes_the_start_up_transient():
    # At t = 0 the pre-compressed column already carries the hydrostatic pressure (no wave to come),
    # at least 2h from the walls: the dummy layers are not pre-compressed, so the first liquid layers
    # beside a wall start under-pressured and settle in the first acoustic periods.
    scene = verification.load("hydrostatic", {"liquid.hydrostatic_start": True})
    sim, _ = make_simulation(scene)
    fluid = np.asarray(sim.kind) == 0
    x, p = np.asarray(sim.position)[fluid], np.asarray(sim.pressure)[fluid]
    two_h = 2 * 1.3 * 0.01
    interior = np.all((x > two_h) & (x < np.array([0.1, 0.1, 0.2]) - two_h), axis=1)
    assert interior.sum() > 100
    ref = hydrostatic_pressure(x[interior, 2], 0.2, 1000.0, 9.81)
    assert np.abs(p[interior] - ref).max() < 0.01 * 1000 * 9.81 * 0.2
