"""Checkpoint and restart (sphdem/checkpoint.py): a run interrupted after a checkpoint and restarted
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
from sphdem import _core
from sphdem.output import read_series, read_snapshots
from sphdem.run import run_scene


def scene(**extra):
    return load_scene("dam_break", liquid__particle_spacing=0.02, time__end=0.12, output__checkpoint_interval=0.025,
                      output__snapshot_interval=0.02, output__series_interval=0.005, **extra)


def test_restart_continues_bit_for_bit(tmp_path):
    whole = run_scene(scene(), tmp_path / "whole.h5", quiet=True)
    assert whole["status"] == "completed"
    cut = tmp_path / "cut.h5"
    stopped = run_scene(scene(), cut, quiet=True, stop_at=0.06)  # last checkpoint at t = 0.05
    assert stopped["status"] == "stopped"
    resumed = run_scene(scene(), cut, quiet=True, restart=True)
    assert resumed["status"] == "completed" and resumed["steps"] == whole["steps"]
    # Bit for bit with one thread. With more, the pair loops' dynamic scheduling changes the summation
    # order from run to run: two uninterrupted 2-thread runs differ by ~1e-15 m and ~1e-12 m/s after
    # 0.12 s (measured), and a restart stays within that round-off, so the bounds are 1e-12 m, 1e-9 m/s.
    a, b = read_snapshots(tmp_path / "whole.h5"), read_snapshots(cut)
    assert len(a) == len(b)
    exact = os.environ.get("OMP_NUM_THREADS") == "1"
    for sa, sb in zip(a, b):
        assert sa["time"] == pytest.approx(sb["time"], rel=0 if exact else 1e-12)
        order_a, order_b = np.argsort(sa["id"]), np.argsort(sb["id"])
        for name, bound in (("position", 1e-12), ("velocity", 1e-9), ("density", 1e-9)):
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
