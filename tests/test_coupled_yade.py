"""Coupled runs through real YADE and the SPH fluid program (MPI MPMD), on the settling-sphere scene."""
import math

import h5py
import numpy as np
import pytest

from sphdem.scene import overrides_from
from sphdem import verification
from sphdem.analysis import settling
from sphdem.yade.coupled_run import run_coupled_scene

SCENE = verification.STUDIES / "settling_sphere" / "scene.json"


def coupled(tmp_path, name, *sets):
    out = tmp_path / f"{name}.h5"
    assert run_coupled_scene(SCENE, out, overrides_from(sets), timeout_s=300) == 0
    return out


def test_settling_sphere_reaches_stokes_with_calibrated_multiplier(tmp_path):
    # The calibration (studies/calibration/coupling.json) was fitted on another case, the same sphere in a
    # periodic box (no walls, Hasimoto's correction); here it settles on the axis of the paper's cylinder,
    # whose wall slows it by Haberman & Sayre's factor 1.263. Measured: -0.08 % against that (0.1724 m/s for
    # 0.1726 m/s; -2.0 % with point spheres). 3 %: the calibration's tolerance (1 %), the run's velocity spread over the window (~2 %;
    # the tank's liquid is not at rest, see test_denser_sphere... below). (The earlier calibration was fitted
    # here against the unbounded Stokes speed, so its k_visc carried the wall's 26 % too.)
    out = coupled(tmp_path, "settle")
    r = settling.report(out, verification.load("settling_sphere", {}))
    assert abs(r["relative_error"]) < 0.03, r


@pytest.mark.xfail(strict=True, reason="open: the tank's liquid is not at rest (its dummy side walls drive a "
                   "steady circulation, the centre sinks at ~0.012 m/s), and the drag on the held sphere takes a "
                   "third of its buoyancy (docs/coupling.md, Buoyancy)")
def test_denser_sphere_starts_at_buoyancy_corrected_acceleration(tmp_path):
    # Held until t = 1 s while the liquid settles around it, then released. Its velocity over the first
    # 12 ms follows M dv/dt = (rho_s - rho_l) V g - K v with K from the terminal velocity (drag builds up
    # within tau = M V_t / F = 22 ms): a straight line through those 6 samples has the slope 0.639 g with
    # the full buoyancy (0.593 g with the added mass 0.5 rho_l V), 0.80 g with none. 5 %: half the gap to
    # a buoyancy 25 % short. Measured 0.695 g, a buoyancy of about 0.66 rho_l g V: the liquid around the
    # held sphere sinks with the tank's spurious circulation and drags it down.
    out = coupled(tmp_path, "start", "time.end=1.02", "output.series_interval=0.002")
    with h5py.File(out) as f:
        t = f["coupled/time"][()]
        vz = f["coupled/sphere_velocity"][:, 0, 2]
    after = np.flatnonzero(t >= 1.0)[:6]
    assert np.all(vz[t < 1.0] == 0.0), "the sphere moved while held"
    a = np.polyfit(t[after], vz[after], 1)[0]
    assert a == pytest.approx(-0.639 * 9.81, rel=0.05)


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
