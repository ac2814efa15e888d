"""Coupled runs through real YADE and the SPH fluid program (MPI MPMD), on the settling-sphere scene."""
import math

import h5py
import numpy as np
import pytest

from sphdem import verification
from sphdem.analysis import settling
from sphdem.coupled_run import run_coupled_scene

SCENE = verification.STUDIES / "settling_sphere" / "scene.json"


def coupled(tmp_path, name, *sets):
    out = tmp_path / f"{name}.h5"
    assert run_coupled_scene(SCENE, out, list(sets), timeout_s=300) == 0
    return out


def test_settling_sphere_reaches_stokes_with_calibrated_multiplier(tmp_path):
    # The committed calibration (studies/calibration/coupling.json) was fitted on this scene; a
    # change in the coupling physics, the exchange or the time stepping shows up as a drift from it.
    # 3 %: the calibration's own tolerance (1 %) plus the run's velocity spread over the window (~2 %).
    out = coupled(tmp_path, "settle")
    r = settling.report(out, verification.load("settling_sphere", {}))
    assert abs(r["relative_error"]) < 0.03, r


def test_denser_sphere_starts_at_buoyancy_corrected_acceleration(tmp_path):
    # Held until t = 1 s while the liquid settles around it, then released: net force
    # (rho_s - rho_l) V g, so a = (1 - rho_l/rho_s) g = 0.8 g before drag builds up. A sphere of
    # R ~ dx feels the buoyancy of an effective displaced volume that depends on how the liquid
    # lattice sits around it: 93-95 % of V in tests/test_coupling_physics.py, 121 % here (a = 0.757 g).
    # A buoyancy error e moves a by e rho_l/rho_s g = 0.2 e g; 10 % of 0.8 g allows |e| < 40 %, and
    # still fails without buoyancy (a = g) or with its sign wrong (a = 1.2 g).
    out = coupled(tmp_path, "start", "time.end=1.02", "output.series_interval=0.002")
    with h5py.File(out) as f:
        t = f["coupled/time"][()]
        vz = f["coupled/sphere_velocity"][:, 0, 2]
    after = np.flatnonzero(t >= 1.0)[:6]
    assert np.all(vz[t < 1.0] == 0.0), "the sphere moved while held"
    a = np.polyfit(t[after], vz[after], 1)[0]
    assert a == pytest.approx(-0.8 * 9.81, rel=0.10)


def test_sphere_of_liquid_density_stays_nearly_at_rest(tmp_path):
    # A neutrally buoyant sphere must not settle like the dense one. Its buoyancy is right only to
    # the effective displaced volume of a sphere of R ~ dx (see above, 5-20 %), so it may creep:
    # bound its speed at 20 % of the dense sphere's Stokes speed (measured 14 %). Without buoyancy it
    # would sink at 25 % (Stokes with rho_s - rho_l replaced by rho_s) and fail.
    out = coupled(tmp_path, "neutral", "solids.density=1000.0", "time.end=3.0")
    with h5py.File(out) as f:
        vz = f["coupled/sphere_velocity"][:, 0, 2]
        z = f["coupled/sphere_position"][:, 0, 2]
    assert np.abs(vz).max() < 0.20 * 0.218, np.abs(vz).max()
    assert abs(z[-1] - z[0]) < 0.20 * 0.218 * 2.0  # over the 2 s after release


def test_settled_sphere_force_balances_its_weight(tmp_path):
    # At terminal velocity the liquid's force on the sphere (buoyancy + drag, as sent to YADE and
    # applied there) must carry the sphere's whole weight m g; action = reaction of the exchanged
    # forces is checked to round-off in tests/test_coupling_physics.py and the C++ unit tests.
    out = coupled(tmp_path, "force", "time.end=3.0")
    with h5py.File(out) as f:
        fz = f["coupled/sphere_force"][:, 0, 2]
    weight = 5000 * 4 / 3 * math.pi * 0.5 ** 3 * 9.81
    assert np.all(np.isfinite(fz))
    # settled: liquid force (buoyancy + drag) balances the full weight m g within the speed spread
    assert np.mean(fz[len(fz) // 2:]) == pytest.approx(weight, rel=0.05)
