"""ParaView-ready results: every run writes XDMF views beside its HDF5, and ParaView's own Python module
(Debian's python3-paraview, installed by .ci/setup) opens them with the right points, cells, arrays and
time steps. Sums over the arrays are compared with the HDF5's, so a view that points at the wrong
snapshot, frame or dataset fails. (The mixer's and a coupled run's views: tests/test_mixer_run.py and
tests/test_liggghts.py.)"""
import subprocess
import sys

import h5py
import numpy as np
import pytest

from paraview_probe import probe
from sphdem.liquid.run import run_scene
from conftest import REPO


@pytest.fixture(scope="module")
def dam_break(tmp_path_factory):
    from conftest import load_scene
    out = tmp_path_factory.mktemp("xdmf") / "dam.h5"
    scene = load_scene("dam_break", liquid__particle_spacing=0.02, time__end=0.05,
                       output__snapshot_interval=0.01)
    assert run_scene(scene, out, quiet=True)["status"] == "completed"
    return out


def test_liquid_view_is_the_snapshots_as_a_time_series(dam_break):
    view = dam_break.with_name("dam.liquid.xdmf")
    assert view.exists()
    seen = probe(view)
    with h5py.File(dam_break, "r") as f:
        snaps = [f["snapshots"][k] for k in sorted(f["snapshots"])]
        assert seen["times"] == pytest.approx([g.attrs["time"] for g in snaps], rel=1e-12)
        for got, g in zip(seen["steps"], (snaps[0], snaps[-1])):
            (block,) = got
            n = g["position"].shape[0]
            assert block["points"] == n and block["cells"] == n  # one vertex cell per particle: drawable
            assert block["coordinate_sum"] == pytest.approx(g["position"][()].sum(), rel=1e-12)
            for name in ("id", "velocity", "density", "pressure"):
                components, total = block["arrays"][name]
                assert components == (3 if name == "velocity" else 1)
                assert total == pytest.approx(g[name][()].sum(), rel=1e-12, abs=1e-9)
    # The last step differs from the first: the view does follow time.
    assert seen["steps"][0][0]["coordinate_sum"] != seen["steps"][-1][0]["coordinate_sum"]


def test_walls_view_is_the_dummy_particles(dam_break):
    seen = probe(dam_break.with_name("dam.walls.xdmf"))
    with h5py.File(dam_break, "r") as f:
        b = f["boundary/position"][()]
    (block,) = seen["steps"][0]
    assert block["points"] == len(b) == block["cells"]
    assert block["coordinate_sum"] == pytest.approx(b.sum(), rel=1e-12)


def test_views_of_an_older_result_by_command(dam_break, tmp_path):
    for view in dam_break.parent.glob("dam.*.xdmf"):
        view.unlink()
    run = subprocess.run([sys.executable, "-m", "sphdem", "xdmf", str(dam_break)], capture_output=True,
                         text=True, cwd=REPO)
    assert run.returncode == 0, run.stderr
    assert sorted(p.rsplit("/", 1)[-1] for p in run.stdout.split()) == ["dam.liquid.xdmf", "dam.walls.xdmf"]
    missing = subprocess.run([sys.executable, "-m", "sphdem", "xdmf", str(tmp_path / "none.h5")],
                             capture_output=True, text=True, cwd=REPO)
    assert missing.returncode == 2 and "results" in missing.stderr and "Traceback" not in missing.stderr
