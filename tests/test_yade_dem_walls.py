"""Walls from the DEM (issue 15 item 2): a YADE script's facets become the liquid's walls, turning with the
RotationEngine that turns them, with nothing described twice. YADE's own examples/mill.py (a bumped drum
of facets and its end caps, 2 rad/s here) with a liquid in its lower part runs through the one-command
launcher, the liquid's walls are the script's facets in their pose, and no liquid particle leaves the
drum. The grouping, welding and orientation of facets are checked without YADE too."""
import math
import re
import shutil
import subprocess
import sys

import h5py
import numpy as np
import pytest

from conftest import REPO
from sphdem.coupling.dem_walls import oriented, weld, with_dem_walls

SCRIPT = REPO / "yade_scripts" / "mill_with_liquid.py"
EXAMPLE = "/usr/share/doc/yade/examples/mill.py"


def test_facets_are_welded_and_each_piece_faces_the_liquid():
    # Two pieces, both facing away from the liquid point between them: a square (two facets, its shared
    # corners stored per facet with round-off, as YADE's pos + ori * v gives them) and a lone triangle.
    # Welding shares the square's corners; orienting turns each piece to face the point.
    square = [[[0, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 0, 0], [1, 1, 0], [1, 0, 0]]]  # faces -z
    lone = [[[0, 0, 2], [1, 0, 2], [0, 1, 2]]]  # faces +z
    corners = np.array(square + lone, float) + np.random.default_rng(6).uniform(-1e-13, 1e-13, (3, 3, 3))
    vertices, triangles = weld(corners)
    assert len(vertices) == 7 and triangles.shape == (3, 3)
    fixed = oriented(vertices, triangles, np.array([0.5, 0.5, 1.0]))
    assert np.array_equal(fixed[:2], triangles[:2, ::-1]) and np.array_equal(fixed[2], triangles[2, ::-1])
    n = np.cross(vertices[fixed[:, 1]] - vertices[fixed[:, 0]], vertices[fixed[:, 2]] - vertices[fixed[:, 0]])
    assert n[0, 2] > 0 and n[1, 2] > 0 and n[2, 2] < 0  # both face the point between them


def test_a_moving_group_becomes_a_mesh_wall_its_engines_move_and_a_wall_a_plane():
    from conftest import load_scene
    scene = load_scene("rotating_paddle")
    motion = {"velocity": [0, 0, 0], "angular_velocity": [0, 0, 2.0], "centre": [0, 0, 0], "dt": 1e-4}
    groups = [{"corners": [[[-0.03, -0.01, 0.01], [0.03, -0.01, 0.01], [0.0, 0.02, 0.01]]], "motion": motion},
              {"plane": {"point": [0, 0, 0.045], "normal": [0, 0, 1.0], "both_sides": True}, "velocity": [0.1, 0, 0]}]
    out, moving = with_dem_walls(scene, groups)
    mesh, plane = out["walls"][-2:]
    assert mesh["name"] == "dem_facets_0" and "mesh" in mesh and "rotation" not in mesh
    assert moving == [(len(scene["walls"]), "dem_facets_0", motion)]
    # A YADE Wall of sense 0 acts on both sides: the liquid's plane faces the liquid (below z = 0.045).
    assert plane["plane"]["normal"] == [0, 0, -1.0] and plane["velocity"] == [0.1, 0, 0]
    assert len(out["walls"]) == len(scene["walls"]) + 2


@pytest.mark.skipif(shutil.which("yade") is None or shutil.which("mpirun") is None
                    or not __import__("os").path.isfile(EXAMPLE), reason="needs yade, mpirun and YADE's examples")
def test_yades_mill_with_a_liquid_keeps_the_liquid_inside(tmp_path):
    out = tmp_path / "mill.h5"
    proc = subprocess.run([sys.executable, "-m", "sphdem", "yade", str(SCRIPT), "--out", str(out)],
                          capture_output=True, text=True, timeout=900, cwd=REPO,
                          env={**__import__("os").environ, "SPHDEM_MILL_TIME": "0.05"})
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-3000:]
    m = re.search(r"handing the liquid (\d+) facet\(s\) in (\d+) group\(s\)", log)
    assert m and int(m.group(1)) > 100 and int(m.group(2)) == 1, log[-2000:]  # drum and caps turn together
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "completed"
        snaps = f["snapshots"]
        last = snaps[sorted(snaps)[-1]]
        x, t = last["position"][()], last.attrs["time"]
    assert t >= 0.049
    # The drum: radius 1 m to its rim (0.93 m at the bumps' tips), x within +-0.5 m; every particle stays
    # inside by at least a quarter spacing (the spring-dashpot contact acts within dx/2 of a facet).
    radius = np.hypot(x[:, 1], x[:, 2])
    assert radius.max() < 1.0 - 0.25 * 0.05 and np.abs(x[:, 0]).max() < 0.5 - 0.25 * 0.05, (radius.max(), np.abs(x[:, 0]).max())


MOVING = REPO / "yade_scripts" / "moving_walls.py"


@pytest.mark.skipif(shutil.which("yade") is None or shutil.which("mpirun") is None, reason="needs yade and mpirun")
def test_walls_moved_by_yades_engines_are_where_yade_has_them(tmp_path):
    # yade_scripts/moving_walls.py: a facet tank, a Wall lid (both sides), a Box paddle on a
    # TranslationEngine + RotationEngine (a CombinedKinematicEngine) and a facet on a HelixEngine, 500
    # steps of 1e-4 s. The liquid moves its walls from the engines' parameters as YADE moves the bodies
    # (an exact turn, then the slide, each step); at the end its walls' vertices are YADE's corners to
    # round-off (measured: 5e-15 m), though the paddle has moved by 5 mm. A turn-and-slide integrated as
    # a smooth screw instead would be microns off (1e-5 m after 2,000 such steps: YADE's order is first-order in dt).
    import json
    out, corners = tmp_path / "walls.h5", tmp_path / "corners.json"
    proc = subprocess.run([sys.executable, "-m", "sphdem", "yade", str(MOVING), "--out", str(out)],
                          capture_output=True, text=True, timeout=900, cwd=REPO,
                          env={**__import__("os").environ, "SPHDEM_WALLS_TIME": "0.05",
                               "SPHDEM_WALLS_POSES": str(corners)})
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-3000:]
    assert "(2 moved by YADE's engines)" in log, log[-2000:]
    yade = json.loads(corners.read_text())
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "completed"
        poses = json.loads(f.attrs["dem_wall_poses"])
        walls = {w["name"]: w for w in json.loads(f.attrs["scene"])["walls"]}
        snaps = f["snapshots"]
        x = snaps[sorted(snaps, key=lambda k: snaps[k].attrs["time"])[-1]]["position"][()]
    lid = walls["dem_wall_0"]["plane"]
    assert lid["point"][2] == pytest.approx(0.2) and lid["normal"] == [0, 0, -1.0]  # turned towards the liquid
    for name, body in (("dem_facets_2", "paddle"), ("dem_facets_3", "plate")):
        pose = poses[name]
        assert pose["time"] == pytest.approx(yade["time"], rel=1e-12)
        v = np.array(walls[name]["mesh"]["vertices"])
        placed = v @ np.array(pose["axes"]).T + np.array(pose["point"])
        gap = np.linalg.norm(placed[:, None, :] - np.array(yade[body])[None, :, :], axis=2)
        assert gap.min(axis=1).max() < 1e-12, (name, gap.min(axis=1).max())
        assert np.linalg.norm(placed - v, axis=1).max() > 1e-3  # it did move
    # No liquid inside the paddle where YADE has it at the end.
    p = np.array(yade["paddle"])  # corners (+-x, +-y, +-z signs, x fastest)
    centre = p.mean(axis=0)
    axes = np.stack([p[1] - p[0], p[2] - p[0], p[4] - p[0]], axis=1)
    local = np.linalg.solve(axes, (x - p[0]).T).T
    assert not np.any(np.all((local > 0) & (local < 1), axis=1)), centre
