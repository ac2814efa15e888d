"""HDF5 layout, and an unstable run that stops within one step, says why and keeps its last good state."""
import h5py
import numpy as np

from conftest import load_scene
from sphdem.liquid.output import read_series
from sphdem.liquid.run import run_scene


def test_hdf5_layout(tmp_path):
    out = tmp_path / "hs.h5"
    run_scene(load_scene("hydrostatic", time__end=0.02, output__snapshot_interval=0.01), out, quiet=True)
    with h5py.File(out) as f:
        assert f.attrs["status"] == "completed"
        assert {"scene", "sphdem_version", "wall_time_s", "steps"} <= set(f.attrs)
        assert f["parameters"].attrs["n_liquid"] == 2000
        assert f["boundary/position"].shape[1] == 3
        snaps = sorted(f["snapshots"])
        assert len(snaps) == 3  # t = 0, 0.01, 0.02
        assert f["snapshots"][snaps[-1]]["position"].shape == (2000, 3)
    series = read_series(out)
    assert series["time"][0] == 0.0 and series["momentum"].shape == (len(series["time"]), 3)
    assert np.all(series["dt"] > 0)


def test_snapshot_interval_zero_writes_the_first_and_the_last(tmp_path):
    # As documented (output.snapshot_interval: "0 = first and last only"); the first used to be missing.
    out = tmp_path / "hs0.h5"
    run_scene(load_scene("hydrostatic", time__end=0.02, output__snapshot_interval=0), out, quiet=True)
    with h5py.File(out) as f:
        times = [f["snapshots"][k].attrs["time"] for k in sorted(f["snapshots"])]
        steps = f.attrs["steps"]
    assert len(times) == 2 and times[0] == 0.0 and abs(times[1] - 0.02) < 1e-3 and steps > 1


def test_instability_stops_and_keeps_last_good_state(tmp_path):
    # A density-ratio limit of 1.0005 is broken as soon as the collapsing column compresses 0.05 %:
    # the run must stop at that step, name the particle and the limit, and keep the state before it.
    out = tmp_path / "db.h5"
    scene = load_scene("dam_break", liquid__particle_spacing=0.02, stability__max_density_ratio=1.0005,
                       time__end=0.3)
    result = run_scene(scene, out, quiet=True)
    assert result["status"] == "unstable"
    assert "exceeds max_density_ratio 1.0005" in result["message"] and "particle id" in result["message"]
    with h5py.File(out) as f:
        assert f.attrs["status"] == "unstable"
        good = f["last_good"]
        assert good["density"][()].max() <= 1.0005 * 1000.0
        assert np.all(np.isfinite(good["position"][()]))
        assert good.attrs["time"] < 0.3 and len(f["snapshots"]) >= 1
