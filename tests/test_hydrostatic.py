"""Hydrostatic tank: the pressure settles to rho0 g (H - z) with no spurious currents."""
import numpy as np

from conftest import load_scene
from sphdem.analysis.analytic import hydrostatic_pressure
from sphdem.analysis.probes import interpolate
from sphdem.output import read_snapshots
from sphdem.run import run_scene
import h5py


def test_hydrostatic_pressure_profile(tmp_path):
    # 0.5 s is 12 acoustic periods (4H/c0 = 0.04 s); the viscous decay time of the slowest mode
    # (2H/pi)^2/nu = 0.8 s, so most sloshing from the start-up is gone and the profile has settled.
    scene = load_scene("hydrostatic", time__end=0.5, liquid__hydrostatic_start=True)
    out = tmp_path / "hs.h5"
    assert run_scene(scene, out, quiet=True)["status"] == "completed"
    H, g, rho0 = 0.2, 9.81, 1000.0
    h = 1.3 * scene["liquid"]["particle_spacing"]
    last = read_snapshots(out)[-1]
    with h5py.File(out) as f:
        m = f["parameters"].attrs["particle_mass"]
    # Probes on the tank axis, at least one kernel support (2h) from the floor and the free surface.
    z = np.linspace(2 * h, H - 2 * h, 15)
    probes = np.stack([np.full_like(z, 0.05), np.full_like(z, 0.05), z], axis=1)
    p = interpolate(probes, last["position"], last["pressure"], m / last["density"], h)
    err = np.abs(p - hydrostatic_pressure(z, H, rho0, g)) / (rho0 * g * H)
    assert err.max() < 0.02, f"probe pressure error {err.max():.4f} of rho0 g H"
    # Spurious currents: below 0.1 % of the gravity-wave speed sqrt(g H) = 1.4 m/s.
    assert np.linalg.norm(last["velocity"], axis=1).max() < 1e-3 * np.sqrt(g * H)


def test_hydrostatic_start_removes_the_start_up_transient(scene_loader):
    from sphdem.build import make_simulation

    # At t = 0 the pre-compressed column already carries the hydrostatic pressure (no wave to come),
    # at least 2h from the walls: the dummy layers are not pre-compressed, so the first liquid layers
    # beside a wall start under-pressured and settle in the first acoustic periods.
    scene = scene_loader("hydrostatic", liquid__hydrostatic_start=True)
    sim, _ = make_simulation(scene)
    fluid = np.asarray(sim.kind) == 0
    x, p = np.asarray(sim.position)[fluid], np.asarray(sim.pressure)[fluid]
    two_h = 2 * 1.3 * 0.01
    interior = np.all((x > two_h) & (x < np.array([0.1, 0.1, 0.2]) - two_h), axis=1)
    assert interior.sum() > 100
    ref = hydrostatic_pressure(x[interior, 2], 0.2, 1000.0, 9.81)
    assert np.abs(p[interior] - ref).max() < 0.01 * 1000 * 9.81 * 0.2
