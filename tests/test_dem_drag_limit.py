"""The DEM's side of the SPH-DEM drag (sphdem/dem_drag_limit.py, checked each step by sphdem/coupled_liquid.py).

The liquid can take its drag implicitly (viscosity_solver = implicit), but YADE and LIGGGHTS add the drag
force K (u - U) to a sphere explicitly, so a sphere's velocity relative to the liquid is multiplied by
1 - K dt / m per DEM step: stable for K dt / m < 2 only. The coupling reports K per sphere; these tests
check that K is the drag per unit relative velocity, that the limit is where the coupled loop really
turns unstable, and that a run beyond it stops in its first step with a diagnosis."""
import math
import re

import h5py
import numpy as np
import pytest

from sphdem import _core, scene as scene_mod
from sphdem.coupled_liquid import CoupledLiquid

R, DEM_DT = 0.006, 1e-4  # sphere radius [m], DEM step [s]


def liquid(tmp_path, solver="implicit", density=1000.0):
    """A periodic 0.1 m block of still liquid (nu = 0.05 m^2/s, 1,000 particles) with one sphere in it."""
    raw = {"name": "drag", "gravity": [0, 0, 0], "time": {"end": 1.0}, "dem": {"dt": DEM_DT},
           "liquid": {"sound_speed": 10.0, "kinematic_viscosity": 0.05, "artificial_viscosity": 0.0,
                      "particle_spacing": 0.01, "viscosity_solver": solver,
                      "regions": [{"box": {"lo": [0, 0, 0], "hi": [0.1] * 3}}]},
           "domain": {"lo": [0, 0, 0], "hi": [0.1] * 3, "periodic": [True, True, True]},
           "solids": {"spheres": [{"center": [0.05, 0.05, 0.05], "radius": R}], "density": density},
           "coupling": {"viscous_multiplier": 1.0, "darcy_constant": 0.0},
           "output": {"series_interval": 1.0, "snapshot_interval": 0}}
    return CoupledLiquid(scene_mod.validate(raw), str(tmp_path / "drag.h5"), "test")


def sphere(x, v):
    return np.array([[*x, *v, R]])


def test_drag_coefficient_is_the_force_per_unit_relative_velocity(tmp_path):
    # Explicit drag: the force on the sphere is a pressure part (the same for +v and -v, the liquid being
    # still) plus -K v. Half the difference of the two forces is therefore -K v exactly, to round-off.
    liq = liquid(tmp_path, solver="explicit")
    v = np.array([0.01, -0.004, 0.002])
    f_plus = liq.start(sphere([0.05, 0.05, 0.05], v))[0]
    k_plus = np.asarray(liq.coupling.sphere_drag_coefficients)[0]
    liq.coupling.set_spheres(np.array([[0.05, 0.05, 0.05]]), -v[None, :], np.array([R]))
    liq.sim.refresh_rates()
    f_minus = np.asarray(liq.coupling.sphere_forces)[0]
    k = np.asarray(liq.coupling.sphere_drag_coefficients)[0]
    assert k > 0 and k == k_plus  # K does not depend on the sphere's velocity
    np.testing.assert_allclose(0.5 * (f_plus - f_minus), -k * v, rtol=1e-12, atol=1e-14 * k)


def relative_velocity_history(tmp_path, ratio: float, steps: int = 40) -> np.ndarray:
    """The sphere, given 0.01 m/s in still liquid, integrated as YADE's NewtonIntegrator does (v += F/m dt,
    x += v dt) with the liquid's forces, its mass set so that K dt / m = ratio; the guard is switched off
    to see what the DEM would do. Returns the sphere's x-velocity relative to the mean liquid velocity."""
    liq = liquid(tmp_path)
    x, v = np.array([0.05, 0.05, 0.05]), np.array([0.01, 0.0, 0.0])
    f = liq.start(sphere(x, v))[0]
    k = float(np.asarray(liq.coupling.sphere_drag_coefficients)[0])
    m = k * DEM_DT / ratio
    liq._check_dem_drag = lambda dem_step: None
    history = []
    for _ in range(steps):
        v = v + f / m * DEM_DT
        x = x + v * DEM_DT
        f = liq.step(sphere(x, v), DEM_DT)[0]
        u = np.asarray(liq.sim.velocity)[np.asarray(liq.sim.kind) == 0].mean(axis=0)
        history.append(v[0] - u[0])
    return np.array(history)


@pytest.mark.parametrize("ratio", [1.9, 2.1])
def test_the_limit_is_where_the_coupled_loop_turns_unstable(tmp_path, ratio):
    # With the liquid held still, the relative velocity would be multiplied by |1 - ratio| per step:
    # 0.9^40 = 0.015 and 1.1^40 = 45 over 40 steps. The liquid around the sphere follows it a little and
    # changes the rates (measured: 0.002 and 5.7 of the start), not the side of 2 they fall on. Bounds:
    # below 0.1 and above 2, each far from the other side's behaviour.
    history = relative_velocity_history(tmp_path, ratio)
    growth = abs(history[-1]) / 0.01
    if ratio < 2:
        assert growth < 0.1, history
    else:
        assert growth > 2.0, history
        assert np.all(np.sign(history[1:]) != np.sign(history[:-1])), history  # overshoots every step


def test_a_run_beyond_the_limit_stops_in_its_first_step_with_the_diagnosis(tmp_path):
    liq = liquid(tmp_path)
    bodies = sphere([0.05, 0.05, 0.05], [0.01, 0.0, 0.0])
    liq.start(bodies)
    k = float(np.asarray(liq.coupling.sphere_drag_coefficients)[0])
    liq.scene["solids"]["density"] = k * DEM_DT / 2.5 / (4 / 3 * math.pi * R ** 3)  # K dt / m = 2.5
    with pytest.raises(_core.InstabilityError) as err:
        liq.step(bodies, DEM_DT)
    msg = str(err.value)
    assert "sphere 0 at (0.05, 0.05, 0.05) m" in msg and "K dt / m = 2.5" in msg
    # K of this step is K at the start to 1e-4 (the liquid has barely moved): the remedy is 0.8 dt.
    assert re.search(r"dem\.dt below 2 m / K = 8\.00\d*e-05 s", msg), msg


def test_a_coupled_yade_run_beyond_the_limit_stops_and_keeps_its_output(tmp_path):
    # The settling sphere made 10 x lighter than the liquid (100 kg/m^3): K = 1.1e5 kg/s on m = 52 kg, so
    # its DEM step of 2 ms gives K dt / m = 4.3 once it is released at t = 1 s (held, it cannot oscillate).
    # The run stops in that step (exit 3), says why, and the result file keeps its series (sampled every
    # 0.02 s) with status 'unstable' and the liquid's last good state.
    from sphdem import verification
    from sphdem.coupled_run import run_coupled_scene
    out = tmp_path / "light.h5"
    rc = run_coupled_scene(verification.STUDIES / "settling_sphere" / "scene.json", out,
                           ["solids.density=100.0", "time.end=1.5"], timeout_s=300)
    assert rc == 3
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "unstable"
        assert "DEM drag limit broken at t = 1" in f.attrs["message"]
        assert f["series/time"][-1] == pytest.approx(0.98, abs=1e-9) and "last_good" in f
        assert f["last_good"].attrs["time"] == pytest.approx(1.0, abs=0.0021)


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
