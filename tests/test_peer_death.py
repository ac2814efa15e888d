"""When one side of a YADE-coupled job dies, the user is told plainly: which program died and how (from
mpirun's own report), where the liquid's results end (time, DEM step, snapshots), and the result file is
closed with status 'interrupted' and that message, with its ParaView views. Each side is killed with
SIGKILL mid-run (no chance to clean up), the worst case."""
import os
import shutil
import signal
import subprocess
import sys
import time

import h5py
import pytest

from conftest import REPO
from sphdem.coupling.jobs import _descendants

needs_yade = pytest.mark.skipif(shutil.which("yade") is None or shutil.which("mpirun") is None,
                                reason="needs yade and mpirun")
SCENE = REPO / "studies" / "settling_sphere" / "scene.json"


def _cmdline(pid: int) -> list[str]:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return f.read().decode(errors="replace").split("\0")
    except OSError:
        return []


def _state(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "gone"


def _alive(pid: int) -> bool:
    return _state(pid) not in ("gone", "Z", "X")


def _rank_pid(launcher_pid: int, side: str) -> int | None:
    for pid in _descendants(launcher_pid):
        args = _cmdline(pid)
        if not args or args[0].endswith("mpirun"):
            continue
        if side == "yade" and any(a.endswith("coupled_scene.py") for a in args):
            return pid
        if side == "liquid" and "sphdem.yade.fluid" in args:
            return pid
    return None


@needs_yade
@pytest.mark.parametrize("side,expected", [("yade", "YADE (MPI rank 0) was killed by signal 9 (SIGKILL)"),
                                           ("liquid", "the liquid side (MPI rank 1) was killed by signal 9 (SIGKILL)")])
def test_a_killed_side_is_named_and_the_results_are_closed(tmp_path, side, expected):
    out = tmp_path / "s.h5"
    err_path = tmp_path / "stderr"
    with open(err_path, "w") as err:
        # time.end 50 s: the kill below comes 5 s after YADE starts, and the scene's own 5 s can be over by
        # then on a fast machine (a CI run found it completed before the kill).
        proc = subprocess.Popen([sys.executable, "-m", "sphdem", "coupled", str(SCENE), "--out", str(out),
                                 "--set", "time.end=50"],
                                stdout=subprocess.DEVNULL, stderr=err, cwd=tmp_path, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while "[yade] 1 spheres" not in err_path.read_text() and time.monotonic() < deadline:
            assert proc.poll() is None, err_path.read_text()[-2000:]
            time.sleep(0.2)
        time.sleep(5.0)  # a few series samples and at least one flush (output.FLUSH_INTERVAL_S = 2 s)
        ranks = {name: _rank_pid(proc.pid, name) for name in ("yade", "liquid")}
        assert None not in ranks.values(), ranks
        os.kill(ranks[side], signal.SIGKILL)
        rc = proc.wait(timeout=60)  # the job must end on its own, soon
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    stderr = err_path.read_text()
    assert rc != 0
    report = [line for line in stderr.splitlines() if line.startswith("[sphdem] coupled run failed: ")]
    assert len(report) == 1, stderr[-3000:]
    assert expected in report[0] and "status 'interrupted'" in report[0] and "series to t = " in report[0]
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "interrupted"
        assert expected in f.attrs["message"]
        t_last = f["series/time"][-1]
    assert t_last > 0 and f"series to t = {t_last:.6g} s" in report[0]
    assert out.with_name("s.liquid.xdmf").exists()
    # The survivor is gone too: mpirun ends it when its peer dies (a zombie awaiting its reaper counts as
    # gone). Measured within 1 s of the launcher's return; 10 s still tells it from the liquid side's own
    # 60 s silence timeout, which a survivor left to itself would run into.
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and [pid for pid in ranks.values() if _alive(pid)]:
        time.sleep(0.1)
    assert not [pid for pid in ranks.values() if _alive(pid)], {pid: _state(pid) for pid in ranks.values()}
