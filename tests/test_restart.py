"""Checkpoint and restart (sphdem/liquid/checkpoint.py): a run interrupted after a checkpoint and restarted
continues to the same result as an uninterrupted one (bit for bit with one thread; within the
run-to-run round-off of multi-threaded runs), and its HDF5 file holds the same series and snapshots."""
import os
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from conftest import REPO, load_scene
from sphdem.scene import overrides_from
from sphdem import _core
from sphdem.liquid.output import read_series, read_snapshots
from sphdem.liquid.run import run_scene


def scene(**extra):
    return load_scene("dam_break", liquid__particle_spacing=0.02, time__end=0.12, output__checkpoint_interval=0.025,
                      output__snapshot_interval=0.02, output__series_interval=0.005, **extra)


@pytest.mark.parametrize("sets", [{}, {"liquid__shifting__enabled": True}, {"liquid__density__method": "continuity"}],
                         ids=["plain", "shifting", "continuity"])
def test_restart_continues_bit_for_bit(tmp_path, sets):
    # With particle shifting the restart rebuilds its sums from the checkpoint's positions, as the
    # uninterrupted run had them from the step before: the two must stay identical. With continuity
    # density the density is state, and its rate (the next half-kick's) comes from the checkpoint.
    whole = run_scene(scene(**sets), tmp_path / "whole.h5", quiet=True)
    assert whole["status"] == "completed"
    cut = tmp_path / "cut.h5"
    stopped = run_scene(scene(**sets), cut, quiet=True, stop_at=0.06)  # last checkpoint at t = 0.05
    assert stopped["status"] == "stopped"
    resumed = run_scene(scene(**sets), cut, quiet=True, restart=True)
    assert resumed["status"] == "completed" and resumed["steps"] == whole["steps"]
    # Bit for bit with one thread. With more, the pair loops' dynamic scheduling changes the summation
    # order from run to run: two uninterrupted 2-thread runs differ by ~1e-15 m and ~1e-12 m/s after
    # 0.12 s (measured), with particle shifting, which feeds the round-off back into the positions, by
    # 1.5e-13 to 1.1e-12 m (8 pairs, 2026-12-21; a CI run's restart gave 1.19e-12 m). A restart stays
    # within that round-off, so the bounds are 1e-11 m, 1e-9 m/s: a restart that lost or repeated any
    # state would be off by far more than 1e-9 of the spacing (2e-11 m).
    a, b = read_snapshots(tmp_path / "whole.h5"), read_snapshots(cut)
    assert len(a) == len(b)
    exact = os.environ.get("OMP_NUM_THREADS") == "1"
    for sa, sb in zip(a, b):
        assert sa["time"] == pytest.approx(sb["time"], rel=0 if exact else 1e-12)
        order_a, order_b = np.argsort(sa["id"]), np.argsort(sb["id"])
        for name, bound in (("position", 1e-11), ("velocity", 1e-9), ("density", 1e-9)):
            diff = np.abs(sa[name][order_a] - sb[name][order_b]).max()
            assert diff <= (0.0 if exact else bound), (name, sa["time"], diff)
    sa, sb = read_series(tmp_path / "whole.h5"), read_series(cut)
    for name in ("time", "kinetic_energy"):
        np.testing.assert_allclose(sa[name], sb[name], rtol=0 if exact else 1e-9, atol=0)


def test_restart_refuses_another_scene_and_a_missing_checkpoint(tmp_path):
    out = tmp_path / "r.h5"
    run_scene(scene(), out, quiet=True, stop_at=0.03)
    with pytest.raises(_core.ParameterError, match="another scene"):
        run_scene(scene(liquid__sound_speed=40.0), out, quiet=True, restart=True)
    with pytest.raises(_core.ParameterError, match="no checkpoint"):
        run_scene(scene(), tmp_path / "never.h5", quiet=True, restart=True)


def test_a_killed_run_restarts_from_the_command_line(tmp_path):
    """The real interruption: the process is killed (SIGKILL) once a checkpoint exists."""
    out = tmp_path / "k.h5"
    sets = ["--set", "liquid.particle_spacing=0.02", "--set", "time.end=0.12",
            "--set", "output.checkpoint_interval=0.025", "--set", "output.snapshot_interval=0.02"]
    cmd = [sys.executable, "-m", "sphdem", "run", str(REPO / "studies" / "dam_break" / "scene.json"), "--out", str(out),
           "--quiet", *sets]
    proc = subprocess.Popen(cmd, cwd=REPO)
    ckpt = tmp_path / "k.h5.checkpoint.h5"
    deadline = time.time() + 120
    while not ckpt.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    proc.kill()
    proc.wait()
    assert ckpt.exists(), "no checkpoint was written before the run ended"
    assert subprocess.run(cmd + ["--restart"], cwd=REPO).returncode == 0
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "completed"
        t = f["series/time"][:]
        assert np.all(np.diff(t) > 0) and t[-1] == pytest.approx(0.12, abs=0.005)


# --------------------------------------------------------------------------------------------------
# Coupled runs through YADE (sphdem/coupling/checkpoint.py): YADE's O.save and the liquid's checkpoint at
# the same DEM step. One thread on each side (YADE -j1, OMP_NUM_THREADS=1), so "the same result" is
# bit for bit. The mixer is chaotic: a difference of one ulp anywhere grows to millimetres within 0.05 s
# (measured: 1e-16 m/s after 10 steps, 1e-5 m after 1,000 without the writing run's reload), so an
# exact match in every frame is the only meaningful check there.

MIXER_SCENE = REPO / "studies" / "mixer" / "scene.json"
TINY_MIXER = ["mixer.vessel_diameter=0.2", "mixer.vessel_height=0.2", "mixer.blade_length=0.096",
              "mixer.blade_height=0.0225", "mixer.solid_count=250", "mixer.start_time=0.05", "mixer.ramp_time=0.1",
              "mixer.rve_size=[0.06,0.06,0.06]", "mixer.record_interval=0.025", "time.end=0.3",
              "output.checkpoint_interval=0.05"]


def assert_same_coupled_results(a, b):
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        assert fa.attrs["status"] == fb.attrs["status"] == "completed"
        for group in ("series", "coupled", "mixer"):
            if group not in fa:
                continue
            for name, ds in fa[group].items():
                assert ds.shape == fb[group][name].shape, (group, name)
                np.testing.assert_array_equal(ds[()], fb[group][name][()], err_msg=f"{group}/{name}")
        assert sorted(fa["snapshots"]) == sorted(fb["snapshots"])
        for key in fa["snapshots"]:
            np.testing.assert_array_equal(fa["snapshots"][key]["position"][()], fb["snapshots"][key]["position"][()])


@pytest.fixture
def one_thread(monkeypatch):
    monkeypatch.setenv("OMP_NUM_THREADS", "1")


def test_coupled_mixer_killed_and_restarted_matches_the_uninterrupted_run(tmp_path, one_thread):
    """The whole coupled job (mpirun, YADE, the fluid program) is killed once a checkpoint pair exists;
    `sphdem mixer --restart` continues it, and every frame, series row and snapshot equals those of the
    run that was never interrupted."""
    from sphdem.coupling import checkpoint as coupled_checkpoint
    from sphdem.coupling.jobs import kill_job
    from sphdem.mixer_experiment import run_mixer
    bed = ["mixer.packing_file=" + str(tmp_path / "bed.npz")]  # one bed for both runs
    whole = tmp_path / "whole.h5"
    assert run_mixer(MIXER_SCENE, whole, overrides_from(TINY_MIXER + bed), timeout_s=600, plots=False) == 0
    cut = tmp_path / "cut.h5"
    sets = [a for s in TINY_MIXER + bed for a in ("--set", s)]
    cmd = [sys.executable, "-m", "sphdem", "mixer", "--out", str(cut), "--no-plots", *sets]
    proc = subprocess.Popen(cmd, cwd=REPO, start_new_session=True)
    deadline = time.time() + 300
    while proc.poll() is None and time.time() < deadline:
        found = coupled_checkpoint.existing(cut)
        if set(found["liquid"]) & set(found["dem"]):
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    kill_job(proc)
    coupled_checkpoint.latest_pair(cut)  # the pair the restart will take
    with h5py.File(cut, "r") as f:
        assert f.attrs["status"] == "running"  # killed: nobody closed it
    assert subprocess.run(cmd + ["--restart"], cwd=REPO).returncode == 0
    assert_same_coupled_results(whole, cut)


def test_coupled_settling_sphere_restarts_across_the_release(tmp_path, one_thread):
    """yade_scripts/coupled_scene.py: the sphere is held until t = 1 s; a restart from the checkpoint at
    t = 0.6 s (before the release) and one from t = 1.2 s both reproduce the uninterrupted run."""
    import shutil
    from sphdem.coupling import checkpoint as coupled_checkpoint
    from sphdem.yade.coupled_run import run_coupled_scene
    scene = REPO / "studies" / "settling_sphere" / "scene.json"
    sets = {"time.end": 1.6, "output.checkpoint_interval": 0.6, "output.series_interval": 0.01}
    whole = tmp_path / "whole.h5"
    assert run_coupled_scene(scene, whole, sets, timeout_s=300) == 0
    found = coupled_checkpoint.existing(whole)
    assert sorted(found["liquid"]) == sorted(found["dem"]) == [300, 600]  # dem.dt = 2 ms
    for dem_iter in (300, 600):
        cut = tmp_path / f"from{dem_iter}.h5"
        shutil.copy(whole, cut)  # a result file holding more than the checkpoint: it is cut back
        for side in ("liquid", "dem"):
            src = found[side][dem_iter]
            shutil.copy(src, tmp_path / src.name.replace("whole.h5", cut.name))
        assert run_coupled_scene(scene, cut, sets, timeout_s=300, restart=True) == 0
        assert_same_coupled_results(whole, cut)


def test_coupled_restart_refusals(tmp_path):
    from sphdem.yade.coupled_run import run_coupled_scene
    from sphdem.scene import SceneError
    scene = REPO / "studies" / "settling_sphere" / "scene.json"
    with pytest.raises(_core.ParameterError, match="no coupled checkpoint"):
        run_coupled_scene(scene, tmp_path / "never.h5", {"output.checkpoint_interval": 0.5}, restart=True)
    with pytest.raises(SceneError, match="reach_update_steps"):
        run_coupled_scene(scene, tmp_path / "r.h5", {"output.checkpoint_interval": 0.5,
                                                    "coupling.reach_update_steps": 10})
    from sphdem.liggghts.run import run_coupled
    with pytest.raises(SceneError, match="YADE backend"):
        run_coupled(scene, tmp_path / "l.h5", {"output.checkpoint_interval": 0.5})


def test_a_study_resumes_an_interrupted_case_from_its_checkpoint(tmp_path, monkeypatch):
    """sphdem study: a case whose file says 'running' and which left a checkpoint pair is continued with
    --restart (its log appended to); one without a pair starts over; a completed one is kept."""
    import subprocess as sp
    from sphdem import study
    from sphdem.coupling import checkpoint as coupled_checkpoint
    calls = []
    monkeypatch.setattr(study.subprocess, "run", lambda args, **kw: calls.append(args) or sp.CompletedProcess(args, 0))
    case = {"case": "c1", "sets": {"liquid.kinematic_viscosity": 0.2}}
    h5 = tmp_path / "c1.h5"

    def result_file(status):
        with h5py.File(h5, "w") as f:
            f.attrs["status"] = status

    result_file("running")
    study.run_case(case, REPO / "studies" / "mixer" / "scene.json", tmp_path, {}, None)
    assert "--restart" not in calls[-1]  # no checkpoint: starts over
    for side in ("liquid", "dem"):
        path = coupled_checkpoint.liquid_path(h5, 500) if side == "liquid" else coupled_checkpoint.dem_path(h5, 500)
        path.write_bytes(b"")
    study.run_case(case, REPO / "studies" / "mixer" / "scene.json", tmp_path, {}, None)
    assert calls[-1][-1] == "--restart"
    result_file("completed")
    n = len(calls)
    assert study.run_case(case, REPO / "studies" / "mixer" / "scene.json", tmp_path, {}, None)["reused"]
    assert len(calls) == n
