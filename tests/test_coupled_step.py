"""The coupled liquid's C++ per-step path (sphdem._core.CoupledStepper, issue 13 item 1) is its Python
path: the same sub-steps, turning walls, spheres within reach and averaged forces, so a run gives the same
numbers either way (SPHDEM_PYTHON_STEP=1 keeps every step in Python; the C++ path's runs take most steps
in the fix's step loop, without entering Python)."""
import json
import math

import h5py
import numpy as np
import pytest

from conftest import REPO
from sphdem import _core
from sphdem.mixer_experiment import run_mixer
from sphdem.scene import overrides_from
from sphdem.scene.rotation_schedule import BladeSchedule

MIXER = REPO / "studies" / "mixer" / "scene.json"
TINY = ["mixer.vessel_diameter=0.2", "mixer.vessel_height=0.2", "mixer.blade_length=0.096",
        "mixer.blade_height=0.0225", "mixer.solid_count=250", "mixer.start_time=0.02", "mixer.ramp_time=0.03",
        "mixer.rve_size=[0.06,0.06,0.06]", "mixer.record_interval=0.01", "time.end=0.08"]


def test_the_stepper_turns_a_wall_as_the_python_driver_does(tmp_path):
    # The paddle of studies/rotating_paddle, given a stop and a start angle so every piece of the
    # schedule is met: placed by the Python driver (sphdem.liquid.wall_motion) and by the stepper's own
    # copy of the schedule and rotation, at times in each piece (at rest, ramp, full speed, stopped).
    from sphdem import scene as scene_mod
    from sphdem.coupling.drivers import SceneWallMotion
    from sphdem.coupling.setup import make_coupling
    from sphdem.liquid.build import make_simulation
    raw = json.loads((REPO / "studies" / "rotating_paddle" / "scene.json").read_text())
    raw["walls"][3]["rotation"] |= {"start_time": 0.05, "stop_time": 0.4}
    path = tmp_path / "paddle.json"
    path.write_text(json.dumps(raw))
    scene = scene_mod.load(path)
    py_sim, _ = make_simulation(scene)
    cpp_sim, _ = make_simulation(scene)
    driver = SceneWallMotion(scene)
    entries = driver.turning_walls(cpp_sim)
    assert len(entries) == 1
    coupling, _ = make_coupling(scene, cpp_sim)
    stepper = _core.CoupledStepper(cpp_sim, coupling, courant_ratio=1.0, reach=0.01, add_radius_to_reach=False,
                                   periodic=False, fixed=False, release_time=0.0)
    for index, w, arm, axes, pivot, axis, schedule, angle0 in entries:
        stepper.add_turning_wall(index, w, arm, axes, pivot, axis, schedule.omega, schedule.ramp_time,
                                 schedule.start_time, schedule.stop_time, schedule.initial_angle, angle0)
    turned = 0.0
    for t in (0.0, 0.05, 0.08, 0.15, 0.3, 0.4, 0.7):
        driver.move(py_sim, t)
        stepper.place_walls(t)
        a, b = py_sim.config.walls[3], cpp_sim.config.walls[3]
        assert np.max(np.abs(np.asarray(a.point) - np.asarray(b.point))) < 1e-15
        assert np.max(np.abs(np.asarray(a.axes) - np.asarray(b.axes))) < 1e-15
        assert np.max(np.abs(np.asarray(a.angular_velocity) - np.asarray(b.angular_velocity))) < 1e-15
        turned = max(turned, abs(math.atan2(np.asarray(b.axes)[1, 0], np.asarray(b.axes)[0, 0])))
    assert turned > 0.3  # it did turn (2 rad/s for 0.35 s after a 0.1 s ramp: 0.6 rad, less the ramp's half)
    assert BladeSchedule(2.0, 0.1, 0.05, 0.4).angular_velocity(0.7) == 0.0


@pytest.fixture(scope="module")
def paired_runs(tmp_path_factory):
    """The tiny mixer with the liquid in the bed (the blades sweep it; finite-volume spheres, implicit drag,
    1 liquid sub-step) and on top of it with the explicit solver (the drag bound: 2-3 sub-steps per DEM
    step), each once through the C++ path and once through the Python path, from one bed."""
    d = tmp_path_factory.mktemp("cstep")
    bed = [f"mixer.packing_file={d / 'bed.npz'}"]
    cases = {"wet": TINY + bed + ["mixer.liquid_placement=in_bed", "mixer.liquid_content=0.3"],
             "explicit": TINY + bed + ["liquid.viscosity_solver=explicit"]}
    runs = {}
    mp = pytest.MonkeyPatch()
    try:
        for name, sets in cases.items():
            for path in ("cpp", "python"):
                mp.setenv("SPHDEM_PYTHON_STEP", "1" if path == "python" else "0")
                out = d / f"{name}_{path}.h5"
                assert run_mixer(MIXER, out, overrides_from(sets), timeout_s=600, plots=False, dem="liggghts") == 0
                runs[name, path] = out
    finally:
        mp.undo()
    return runs


@pytest.mark.parametrize("case", ["wet", "explicit"])
def test_the_cpp_step_gives_the_python_steps_numbers(paired_runs, case):
    cpp, python = paired_runs[case, "cpp"], paired_runs[case, "python"]
    with h5py.File(cpp, "r") as a, h5py.File(python, "r") as b:
        ta, tb = dict(a["timings"].attrs), dict(b["timings"].attrs)
        # The C++ path took every coupled step but those with a record due (a series row, a mixer frame or
        # a snapshot; several may fall on one step).
        assert tb["cpp_steps"] == 0
        due = a["series/time"].shape[0] + a["mixer/time"].shape[0] + len(a["snapshots"])
        assert ta["coupled_steps"] - due <= ta["cpp_steps"] < ta["coupled_steps"], (ta, due)
        # Of them, the fix took all but those next to a visit of Python (the one after each record, and
        # those before an overlap sample) through the step loop, without entering Python.
        assert tb["loop_steps"] == 0 and ta["cpp_steps"] - 2 * due <= ta["loop_steps"] < ta["cpp_steps"], (ta, due)
        assert ta["liquid_steps"] == tb["liquid_steps"] and ta["coupled_steps"] == tb["coupled_steps"]
        if case == "explicit":  # the sub-step loop ran (the explicit drag bound)
            assert ta["liquid_steps"] > 1.5 * ta["coupled_steps"], ta
        # Same arithmetic in the same order: the liquid and the solids agree to round-off (measured: bit
        # for bit) over the run, with the blades turning through the liquid since t = 0.02 s.
        for key in ("liquid_position", "liquid_velocity", "solid_position", "solid_velocity"):
            x, y = a["mixer"][key][()], b["mixer"][key][()]
            assert x.shape == y.shape and len(x) >= 8
            assert np.max(np.abs(x - y)) <= 1e-12, key
        # The liquid's force on all spheres (recorded every series row, most of them after C++ steps).
        fa, fb = a["coupled/total_force_on_spheres"][()], b["coupled/total_force_on_spheres"][()]
        assert np.max(np.abs(fa)) > 1.0  # [N]: the liquid bears on the bed (3.8 N on top of it, 1.3 kN in it)
        assert np.max(np.abs(fa - fb)) <= 1e-12 * np.max(np.abs(fb))


def test_the_step_loop_takes_the_steppers_steps_until_python_is_due(tmp_path):
    # Two copies of the paddle scene with three spheres in its liquid: one stepped by the stepper, as
    # CoupledLiquid._fast_step does, one by the step loop through the entry the LIGGGHTS fix calls. Same
    # forces; the loop hands a step back (0) once Python is due and fails with the message (-1).
    from sphdem import scene as scene_mod
    from sphdem.coupling.drivers import SceneWallMotion
    from sphdem.coupling.setup import make_coupling
    from sphdem.liquid.build import make_simulation
    scene = scene_mod.load(REPO / "studies" / "rotating_paddle" / "scene.json")
    steppers, sims = [], []
    for _ in range(2):
        sim, _ = make_simulation(scene)
        coupling, _ = make_coupling(scene, sim)
        st = _core.CoupledStepper(sim, coupling, courant_ratio=0.9, reach=0.05, add_radius_to_reach=False,
                                  periodic=False, fixed=False, release_time=0.0)
        for index, w, arm, axes, pivot, axis, schedule, angle0 in SceneWallMotion(scene).turning_walls(sim):
            st.add_turning_wall(index, w, arm, axes, pivot, axis, schedule.omega, schedule.ramp_time,
                                schedule.start_time, schedule.stop_time, schedule.initial_angle, angle0)
        steppers.append(st)
        sims.append(sim)
    x = np.asarray(sims[0].position)[np.asarray(sims[0].kind) == 0]
    rng = np.random.default_rng(3)
    bodies = np.zeros((3, 7))
    bodies[:, 0:3] = x[rng.choice(len(x), 3, replace=False)]
    bodies[:, 3:6] = rng.normal(0, 0.05, (3, 3))
    bodies[:, 6] = 0.004
    mass = np.full(3, 2500 * 4 / 3 * math.pi * 0.004 ** 3)
    other = np.tile([0.0, 0.0, -9.81], (3, 1)) * mass[:, None]
    dem_dt = 1e-4
    loop = _core.CoupledStepLoop(steppers[1])
    assert loop.step(np.hstack([bodies, other]), dem_dt)[0] == 0  # not armed
    loop.arm(bodies, other, mass, python_at=10 * dem_dt * (1 - 1e-12), diagnostic_at=math.inf, progress_in_s=60.0,
             logged_substeps=0, logged_bound="")
    assert loop.step(np.hstack([bodies, other])[:2], dem_dt)[0] == 0  # a changed sphere count: Python's
    start = bodies.copy()
    taken = 0
    for k in range(12):
        end = start.copy()
        end[:, 0:3] += dem_dt * end[:, 3:6]
        code, loop_forces = loop.step(np.hstack([end, other]), dem_dt)
        if code == 0:
            break
        assert code == 1
        forces, _ = steppers[0].step(start, other, end, other, mass, dem_dt)
        # Bit for bit on one thread; with two, each liquid's pair sums are added in a run-dependent order,
        # which moves the forces by round-off, 1e-16 relative per step (a stale start state or wrong other forces
        # would move them at O(1)).
        np.testing.assert_allclose(loop_forces, forces, rtol=1e-12, atol=0)
        assert np.max(np.abs(forces)) > 0
        start, taken, taken_forces = end, taken + 1, loop_forces
    assert taken == 10 and loop.steps == 10  # the step from t = 10 dt is Python's
    assert np.array_equal(loop.bodies, start) and np.array_equal(loop.forces, taken_forces)
    # The sub-step lines CoupledLiquid writes: the first step's, then one each time the bound changed.
    events = loop.log_events
    assert events and events[0][0] == pytest.approx(dem_dt) and all(e[1] >= 1 and e[3] == dem_dt for e in events)
    assert all(a[4] != b[4] for a, b in zip(events, events[1:]))
    loop.mark_read()
    assert loop.steps == 0 and not loop.armed
    # A step that would end at a diagnostic's time goes to Python; so does one past the progress deadline.
    t = sims[1].time
    loop.arm(start, other, mass, math.inf, t + 0.5 * dem_dt, 60.0, 1, "")
    assert loop.step(np.hstack([start, other]), dem_dt)[0] == 0
    loop.arm(start, other, mass, math.inf, math.inf, 0.0, 1, "")
    assert loop.step(np.hstack([start, other]), dem_dt)[0] == 0
    # A failing step: -1, the loop disarmed, the message kept for Python to raise.
    loop.arm(start, other, mass, math.inf, math.inf, 60.0, 1, "")
    code, _ = loop.step(np.hstack([start, other]), -dem_dt)
    assert code == -1 and not loop.armed and "dem_dt must be > 0" in loop.error and not loop.error_is_instability


def test_a_liquid_that_goes_unstable_in_the_fix_step_loop_stops_the_run(tmp_path):
    # The tiny mixer through LIGGGHTS with a speed limit the blades' stirring breaks (max_mach 0.004: 0.12 m/s
    # at c0 = 30 m/s) between two visits of Python: the run stops as unstable with the engine's message,
    # and the result keeps the last good state, as on the Python path.
    bed = [f"mixer.packing_file={tmp_path / 'bed.npz'}"]
    out = tmp_path / "unstable.h5"
    rc = run_mixer(MIXER, out, overrides_from(TINY + bed + ["stability.max_mach=0.004", "output.series_interval=1"]),
                   timeout_s=600, plots=False, dem="liggghts")
    assert rc != 0
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "unstable", dict(f.attrs)
        message = str(f.attrs["message"])
        assert "exceeds max_mach" in message and "Last good state restored" in message, message
        t = dict(f["timings"].attrs)
        assert t["loop_steps"] > 0, t  # the steps before it were the loop's
        last = f["snapshots"][sorted(f["snapshots"])[-1]]  # the liquid's final snapshot: the last good state
        c0 = float(f["parameters"].attrs["sound_speed"])
        assert np.max(np.linalg.norm(last["velocity"][()], axis=1)) <= 0.004 * c0
        assert f"(t = {last.attrs['time']:.6g} s)" in message and last.attrs["step"] == t["liquid_steps"]
