"""Walls from LIGGGHTS (issue 15 item 3): with dem.walls_to_liquid, the `fix mesh/surface` meshes of an
ordinary LIGGGHTS script are the liquid's walls, and the liquid follows them wherever `fix move/mesh`
moves them, from the mesh's nodes (a rigid fit each step), without knowing the motion's parameters.

The check is studies/rotating_paddle under LIGGGHTS twice with the same script (the paddle an STL mesh
turned by `move/mesh rotate`): once with the liquid's paddle taken from LIGGGHTS, once with the paddle
described in the scene as a box turning at the same omega. The two liquids must be the same to round-off
(the wall is where the mesh is, with its velocity), at 1 and at 2 ranks."""
import json
import math
import subprocess
import sys

import h5py
import numpy as np
import pytest

from conftest import REPO
from sphdem.liggghts.run import environment
from sphdem.scene.mesh_file import write_ascii_stl
from test_mesh_walls import box_mesh

PADDLE_LO, PADDLE_HI = [-0.035, -0.004, 0.004], [0.035, 0.004, 0.046]  # studies/rotating_paddle
PADDLE_SCRIPT = REPO / "studies" / "rotating_paddle" / "paddle_liggghts.in"
PERIOD = math.pi  # [s]: omega = 2 rad/s
DT = 2e-4  # [s]: the liquid's own limit is 5.3e-4 s (viscous), so one liquid step per DEM step
STEPS = 600


def run_paddle(tmp_path, name: str, paddle_from_liggghts: bool, ranks: int = 1):
    raw = json.loads((REPO / "studies" / "rotating_paddle" / "scene.json").read_text())
    raw["output"] = {"series_interval": 0.02, "snapshot_interval": 0.06}
    raw["time"]["end"] = STEPS * DT
    raw["solids"] = {"density": 2500.0}
    if paddle_from_liggghts:
        raw["walls"] = raw["walls"][:3]
        raw["dem"] = {"walls_to_liquid": True}
    else:
        raw["walls"][3]["rotation"].update(omega=2 * math.pi / PERIOD, ramp_time=0.0)
    case = tmp_path / name
    case.mkdir()
    stl = case / "paddle.stl"
    v, t = box_mesh(PADDLE_LO, PADDLE_HI)
    write_ascii_stl(stl, v[t], "paddle")
    (case / "scene.json").write_text(json.dumps(raw))
    out = case / "liquid.h5"
    cmd = [sys.executable, "-m", "sphdem", "liggghts", str(PADDLE_SCRIPT), "--screen", str(case / "screen"),
           "--var", "stl", str(stl), "--var", "scene", str(case / "scene.json"), "--var", "out", str(out),
           "--var", "period", repr(PERIOD), "--var", "dt", repr(DT), "--var", "steps", str(STEPS)]
    if ranks > 1:
        cmd = ["mpirun", "-np", str(ranks), "--bind-to", "none", *cmd]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=600, env=environment())
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "completed"
        snaps = f["snapshots"]
        last = snaps[sorted(snaps, key=lambda k: snaps[k].attrs["time"])[-1]]
        order = np.argsort(last["id"][()])
        return (last.attrs["time"], last["position"][()][order], last["velocity"][()][order],
                json.loads(f.attrs["scene"])["walls"], proc.stdout + proc.stderr)


@pytest.fixture(scope="module")
def paddle_runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("liggghts_paddle")
    return {"scene": run_paddle(tmp, "scene", False), "liggghts": run_paddle(tmp, "liggghts", True)}


def test_the_liquid_gets_the_scripts_mesh_as_a_wall(paddle_runs):
    walls, log = paddle_runs["liggghts"][3], paddle_runs["liggghts"][4]
    assert [w["name"] for w in walls] == ["floor", "lid", "vessel", "paddle"]
    assert len(walls[3]["mesh"]["triangles"]) == 12 and "rotation" not in walls[3]
    assert "walls from LIGGGHTS: paddle (12 triangles, moving)" in log
    # Oriented to keep the liquid outside the paddle, though the paddle stands at the fill's centre.
    from sphdem import _core
    mesh = _core.TriangleMesh(np.array(walls[3]["mesh"]["vertices"]), np.array(walls[3]["mesh"]["triangles"], np.int32))
    assert mesh.signed_distances(np.array([[0.0, 0.0, 0.025], [0.0, 0.03, 0.025]])).tolist() == pytest.approx([-0.004, 0.026])


def test_a_paddle_turned_by_liggghts_stirs_as_the_scenes_turning_box(paddle_runs):
    # The same liquid to round-off after 600 steps (0.12 s, 0.24 rad), where the paddle has pushed the
    # liquid near it by about 2 rad/s x 35 mm = 7 cm/s: the mesh's pose is fitted to LIGGGHTS' nodes each
    # step and its velocity taken from the screw motion between two poses, where the scene's box turns by
    # its schedule; a pose 1e-9 rad off, or the velocity's centre off the axis, shows well above 1e-9.
    t_scene, x_scene, v_scene = paddle_runs["scene"][:3]
    t_mesh, x_mesh, v_mesh = paddle_runs["liggghts"][:3]
    assert t_scene == t_mesh == pytest.approx(STEPS * DT)
    assert np.abs(v_scene).max() > 0.03  # the paddle stirs
    assert np.abs(x_scene - x_mesh).max() < 1e-11
    assert np.abs(v_scene - v_mesh).max() < 1e-9


def test_two_ranks_follow_the_mesh_as_one_does(paddle_runs, tmp_path):
    # On 2 ranks (split at x = 0: `processors * 1 1`) each owns part of the paddle's triangles, and the
    # rigid fit sums their moments across the ranks.
    import shutil
    if shutil.which("mpirun") is None:
        pytest.skip("needs mpirun")
    t, x, v, walls, log = run_paddle(tmp_path, "two_ranks", True, ranks=2)
    assert t == paddle_runs["liggghts"][0]
    assert np.abs(x - paddle_runs["liggghts"][1]).max() < 1e-11
    assert np.abs(v - paddle_runs["liggghts"][2]).max() < 1e-9


def _poses(rotation, translation, misfit=0.0, size=0.05):
    return np.concatenate([np.asarray(rotation, float).ravel(), translation, [misfit, size]])[None, :]


def test_a_deforming_mesh_is_named():
    from sphdem.coupling.followed_walls import FollowedWalls
    walls = [(3, None, "impeller")]
    with pytest.raises(ValueError, match=r"fix impeller mesh/surface deforms \(1e-05 m rms off its rigid motion"):
        FollowedWalls(walls).report(_poses(np.eye(3), np.zeros(3), misfit=1e-5), 0.1)
    FollowedWalls(walls).report(_poses(np.eye(3), [1e-3, 0, 0], misfit=1e-8), 0.1)  # rigid to the fit's round-off


def test_between_two_poses_the_wall_takes_the_screw_motion_that_joins_them():
    # A turn about an axis off the origin and a slide along it (a helix) is followed exactly at a
    # sub-step: the point and velocity at s = 0.5 are the helix's, not a chord's.
    from sphdem.coupling.followed_walls import FollowedWalls
    from sphdem.liquid.wall_motion import rotation_matrix

    class Wall:
        pass

    class Sim:
        placed = None

        def set_wall(self, index, w):
            self.placed = (index, w.point.copy(), w.axes.copy(), w.velocity.copy(), w.angular_velocity.copy(),
                           w.rotation_centre.copy())

    pivot, axis, omega, climb, dt = np.array([0.3, -0.2, 0.0]), np.array([0.0, 0.0, 1.0]), 2.0, 0.5, 0.01
    def pose(t):  # x = R p + T for the helix about the axis through pivot
        r = rotation_matrix(axis, omega * t)
        return r, pivot - r @ pivot + climb * t * axis
    walls = FollowedWalls([(7, Wall(), "screw")])
    walls.report(_poses(*pose(0.1)), 0.1)
    walls.report(_poses(*pose(0.1 + dt)), 0.1 + dt)
    sim = Sim()
    walls.move(sim, 0.1 + 0.5 * dt)
    index, point, axes, velocity, angular, centre = sim.placed
    r, tr = pose(0.1 + 0.5 * dt)
    assert index == 7 and np.abs(axes - r).max() < 1e-14 and np.abs(point - tr).max() < 1e-14
    assert np.abs(angular - omega * axis).max() < 1e-10
    x = np.array([0.05, 0.02, 0.01])  # any point: the rigid velocity field is the helix's
    expected = climb * axis + np.cross(omega * axis, x - pivot)
    assert np.abs(velocity + np.cross(angular, x - centre) - expected).max() < 1e-10


def test_a_mesh_whose_triangles_disagree_on_their_side_is_made_consistent():
    # LIGGGHTS and YADE contacts are two-sided, so a DEM mesh may list its triangles' corners either way
    # round. A closed box with every other triangle flipped: made consistent, then oriented by the liquid's
    # points, it is the box again (the liquid inside), exactly.
    from sphdem import _core
    from sphdem.coupling.dem_walls import consistent, oriented
    v, t = box_mesh([0, 0, 0], [0.1, 0.1, 0.3])
    mixed = t.copy()
    mixed[::2] = mixed[::2, ::-1]
    assert np.array_equal(np.sort(consistent(mixed), axis=None), np.sort(t, axis=None))
    inside = np.random.default_rng(3).uniform([0.01, 0.01, 0.01], [0.09, 0.09, 0.29], (50, 3))
    fixed = _core.TriangleMesh(v, oriented(v, mixed, inside))
    reference = _core.TriangleMesh(v, t[:, ::-1])  # the box facing inwards: liquid inside
    probe = np.random.default_rng(5).uniform(-0.1, 0.4, (300, 3))
    assert np.abs(fixed.signed_distances(probe) - reference.signed_distances(probe)).max() < 1e-15


DRUM = REPO / "studies" / "mesh_drum"


def test_a_liggghts_script_with_a_turning_mesh_drum_keeps_its_liquid_inside(tmp_path):
    # studies/mesh_drum: an ordinary LIGGGHTS script (a 256-triangle STL drum with four lifters, turned by
    # move/mesh at 2 rad/s; 180 spheres falling into the liquid), run by the one command its header gives.
    # CI runs 0.05 s (500 DEM steps); the documented 0.5 s run is in docs/liggghts.md.
    out = tmp_path / "drum.h5"
    proc = subprocess.run([sys.executable, "-m", "sphdem", "liggghts", str(DRUM / "drum.in"), "--var", "time", "0.05",
                           "--var", "out", str(out), "--screen", str(tmp_path / "screen")],
                          cwd=REPO, capture_output=True, text=True, timeout=600, env=environment())
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-3000:]
    assert "walls from LIGGGHTS: drum (256 triangles, moving)" in log
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "completed"
        snaps = f["snapshots"]
        last = snaps[sorted(snaps, key=lambda k: snaps[k].attrs["time"])[-1]]
        x, t = last["position"][()], last.attrs["time"]
    assert t == pytest.approx(0.05)
    # Inside the drum (radius 0.1 m, z from 0 to 0.06 m) by at least a quarter spacing: the spring-dashpot
    # contact acts within dx/2 = 2.5 mm of the wall.
    radius = np.hypot(x[:, 0], x[:, 1])
    assert radius.max() < 0.1 - 0.25 * 0.005 and x[:, 2].min() > 0.25 * 0.005 and x[:, 2].max() < 0.06 - 0.25 * 0.005
