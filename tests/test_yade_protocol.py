"""YADE FoamCoupling protocol against the C++ fluid peer (coupling/yade), end to end.

Run with Debian's interpreter: /usr/bin/python3 -m pytest tests/test_yade_protocol.py
Uses build/coupling/yade/yade_constant_force_peer when the top-level build made it (and it is
newer than coupling/yade's sources), otherwise builds coupling/yade standalone into a cache
directory under the system temp dir (-j1, nice).
Needs yade and mpirun on PATH (skipped otherwise).
"""
import hashlib
import json
import os
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import pytest

from sphdem.yade import launcher

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "yade_scripts" / "protocol_check.py"
PEER_NAME = "yade_constant_force_peer"


G, DT, DENSITY = 9.81, 1e-4, 2500.0

needs_yade = pytest.mark.skipif(shutil.which("yade") is None or shutil.which("mpirun") is None,
                                reason="yade and mpirun are needed")


@pytest.fixture(scope="session")
def peer_exe():
    built = REPO / "build" / "coupling" / "yade" / PEER_NAME
    sources = list((REPO / "coupling" / "yade").glob("*.[ch]pp"))
    if built.is_file() and os.access(built, os.X_OK) and \
            built.stat().st_mtime >= max(f.stat().st_mtime for f in sources):
        return str(built)
    # not built by the top-level build, or older than its sources:
    # standalone build of coupling/yade, cached so that reruns are incremental
    key = hashlib.sha1(str(REPO).encode()).hexdigest()[:10]
    bdir = Path(tempfile.gettempdir()) / ("sphdem-yade-peer-%s-%d" % (key, os.getuid()))
    if shutil.which("cmake") is None:
        pytest.fail("%s not built and cmake not found to build it" % built)
    nice = ["nice"] if shutil.which("nice") else []
    for cmd in (nice + ["cmake", "-S", str(REPO / "coupling" / "yade"), "-B", str(bdir),
                        "-DCMAKE_BUILD_TYPE=Release"],
                nice + ["cmake", "--build", str(bdir), "-j1"]):
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            pytest.fail("building the peer failed: %s\n%s\n%s" % (" ".join(cmd), p.stdout[-3000:],
                                                                  p.stderr[-3000:]))
    return str(bdir / PEER_NAME)


def run(peer_exe, yade_args, peer_args=(), timeout_s=60, check=True, **kw):
    peer = [peer_exe, "--density", str(DENSITY), "--gravity", str(G), "--startup-timeout", "60"]
    return launcher.run_coupled(SCRIPT, peer + list(peer_args),
                                ["--density", str(DENSITY), "--gravity", str(G), "--dt", str(DT)]
                                + list(yade_args), timeout_s=timeout_s, check=check, **kw)


def load(path):
    with open(path) as f:
        return json.load(f)


def test_build_command_shape():
    cmd = launcher.build_command("s.py", ["peer", "--x", 1], ["--steps", 3])
    assert cmd[:3] == ["mpirun", "--bind-to", "none"]
    assert "OMP_WAIT_POLICY=PASSIVE" in cmd and "PYTHONUNBUFFERED=1" in cmd
    i = cmd.index(":")
    assert cmd[cmd.index("yade"):i] == ["yade", "-j1", "-n", "-x", "s.py", "--steps", "3"]
    assert cmd[i:] == [":", "-n", "1", "peer", "--x", "1"]
    assert launcher.parse_summary("a\nyade_constant_force_peer: exchanges=3 x=1.5 w=sleep\n") \
        == {"exchanges": 3, "x": 1.5, "w": "sleep"}


@needs_yade
def test_spheres_float_when_peer_cancels_gravity(peer_exe, tmp_path):
    steps = 500
    res = run(peer_exe, ["--n", "5", "--steps", steps, "--expect", "float",
                         "--result", tmp_path / "r.json"], ["--timeout", "20"])
    r = load(tmp_path / "r.json")
    # Exactly cancelling forces leave round-off only (|a| ~ 1e-15 m/s^2: ~1e-17 m after 0.05 s);
    # the force arriving one step late would already leave v = -g dt and |dz| ~ g dt t = 5e-5 m.
    # Tolerance: half of ONE unbalanced step, 0.5 g dt^2 = 4.9e-8 m and 0.5 g dt = 4.9e-4 m/s.
    assert r["steps"] == steps
    assert max(abs(d) for d in r["dz"]) <= 0.5 * G * DT ** 2, r["dz"]
    assert max(sum(c * c for c in v) ** 0.5 for v in r["vel"]) <= 0.5 * G * DT, r["vel"]
    assert r["data_exchange_interval"] == 1
    assert Path(r["attach_module"]) == REPO / "sph_module/python/sphdem/yade/attach.py"
    s = launcher.parse_summary(res.stdout)
    assert s["exchanges"] == steps and s["bodies"] == 5 and s["terminated_by"] == "sz<0", s
    assert "protocol_check: PASS" in res.stdout


@needs_yade
def test_control_without_force_falls_freely(peer_exe, tmp_path):
    steps = 500
    run(peer_exe, ["--n", "5", "--steps", steps, "--expect", "fall",
                   "--result", tmp_path / "r.json"], ["--scale", "0", "--timeout", "20"])
    r = load(tmp_path / "r.json")
    t = steps * DT
    leapfrog = -G * DT ** 2 * steps * (steps + 1) / 2  # YADE's integrator, v updated first
    for d in r["dz"]:
        assert d == pytest.approx(leapfrog, rel=1e-9)
        assert d == pytest.approx(-0.5 * G * t ** 2, rel=1.0 / steps + 1e-9)  # g t^2 / 2
        assert abs(d) > 1e4 * 0.5 * G * DT ** 2  # far outside the float test's tolerance
    for v in r["vel"]:
        assert v[2] == pytest.approx(-G * t, rel=1e-9)


@needs_yade
def test_exchange_interval_follows_fluid_dt(peer_exe, tmp_path):
    steps = 500
    res = run(peer_exe, ["--n", "3", "--steps", steps, "--expect", "float",
                         "--result", tmp_path / "r.json"],
              ["--fluid-dt", str(5 * DT), "--timeout", "20"])
    r = load(tmp_path / "r.json")
    assert r["data_exchange_interval"] == 5
    assert max(abs(d) for d in r["dz"]) <= 0.5 * G * DT ** 2  # forces held between exchanges
    s = launcher.parse_summary(res.stdout)
    assert s["exchanges"] == steps // 5 and s["interval"] == 5, s


@needs_yade
def test_two_fluid_ranks_share_the_bodies(peer_exe, tmp_path):
    # ranks 1 and 2 each return every other body (point mode: one owner per body)
    res = run(peer_exe, ["--n", "7", "--steps", "200", "--expect", "float",
                         "--result", tmp_path / "r.json"], ["--round-robin", "--timeout", "20"],
              fluid_ranks=2, mpirun_args=["--oversubscribe"])
    assert load(tmp_path / "r.json")["ok"]
    assert launcher.parse_summary(res.stdout)["exchanges"] == 200


@needs_yade
def test_yade_dying_mid_run_stops_the_job(peer_exe):
    # YADE calls os._exit(3) at iteration 200 of 100000: mpirun must end the peer at once (the
    # peer's own 30 s timeout is far away, so a hang would show up as a timeout here).
    with pytest.raises(launcher.CoupledRunError) as ei:
        run(peer_exe, ["--steps", "100000", "--die-after", "200"], ["--timeout", "30"],
            timeout_s=40)
    t_end = time.time()
    res = ei.value.result
    assert not isinstance(ei.value, launcher.CoupledRunTimeout), str(ei.value)
    assert res.returncode != 0
    assert "Exit code:    3" in res.output, res.output[-2000:]
    m = re.search(r"protocol_check: dying at t=([0-9.]+)", res.output)
    assert m, res.output[-2000:]
    assert t_end - float(m.group(1)) < 5.0  # job gone within a few seconds of YADE's death


@needs_yade
def test_yade_hanging_hits_peer_silence_timeout(peer_exe):
    with pytest.raises(launcher.CoupledRunError) as ei:
        run(peer_exe, ["--steps", "100000", "--hang-after", "200"], ["--timeout", "2"],
            timeout_s=40)
    res = ei.value.result
    assert not isinstance(ei.value, launcher.CoupledRunTimeout), str(ei.value)
    assert "nothing from YADE for 2" in res.output and "next exchange" in res.output
    assert res.elapsed_s < 20, res.elapsed_s


@needs_yade
def test_launcher_timeout_kills_the_whole_job(peer_exe):
    # YADE hangs and the peer's silence timeout (60 s) is longer than the launcher's (5 s)
    with pytest.raises(launcher.CoupledRunTimeout) as ei:
        run(peer_exe, ["--steps", "100000", "--hang-after", "100"], ["--timeout", "60"],
            timeout_s=5)
    pids = ei.value.result.extra["killed_pids"]
    assert len(pids) >= 3  # mpirun, yade, peer
    assert not [p for p in pids if os.path.exists("/proc/%d" % p)]


@needs_yade
def test_killmpi_marker_is_taken_as_terminate(peer_exe):
    res = run(peer_exe, ["--steps", "50", "--end-with", "killmpi"],
              ["--killmpi-grace", "1", "--timeout", "20"], timeout_s=40)
    s = launcher.parse_summary(res.stdout)
    assert s["terminated_by"] == "killMPI" and s["exchanges"] == 50, s


@needs_yade
def test_non_sphere_is_refused_before_the_run(peer_exe):
    with pytest.raises(launcher.CoupledRunError) as ei:
        run(peer_exe, ["--steps", "50", "--couple-box"], ["--timeout", "20"], timeout_s=40)
    assert "only existing spheres can be coupled" in ei.value.result.output
