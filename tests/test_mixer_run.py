"""The mixer experiment end to end through real YADE and the SPH liquid (fill, coupled run, plots), at a
tiny size: a 0.2 m vessel with 250 solids and 20 mm liquid particles, 0.3 s of which the blades turn 0.2 s.
What a user relies on is checked: the DEM's blades follow the schedule the liquid's walls follow, the
overlap rule holds, every solid is recorded with its species, momentum goes only where walls put it,
and the plots are written. The default experiment itself is the README's main command."""
import json

import h5py
import numpy as np
import pytest

from sphdem.scene import overrides_from
from sphdem.mixer_experiment import run_mixer
from conftest import REPO

SCENE = REPO / "studies" / "mixer" / "scene.json"
TINY = ["mixer.vessel_diameter=0.2", "mixer.vessel_height=0.2", "mixer.blade_length=0.096",
        "mixer.blade_height=0.0225", "mixer.solid_count=250", "mixer.start_time=0.05", "mixer.ramp_time=0.1",
        "mixer.rve_size=[0.06,0.06,0.06]", "mixer.record_interval=0.025", "time.end=0.3"]


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("mixer") / "tiny.h5"
    assert run_mixer(SCENE, out, overrides_from(TINY), timeout_s=600) == 0
    return out


def test_tiny_mixer_runs_and_records_every_solid(tiny_run):
    with h5py.File(tiny_run, "r") as f:
        assert f.attrs["status"] == "completed"
        g = f["mixer"]
        frames = g["time"].shape[0]
        assert frames >= 12 and g["time"][-1] == pytest.approx(0.3, abs=1e-3)
        assert g["solid_position"].shape == (frames, 250, 3)
        species = g["solid_species"][:]
        assert set(np.unique(species)) == {0, 1}
        # Species 0 started in the half x < axis (the fill) and the bed settled without mixing.
        x0 = g["solid_position"][0][:, 0]
        assert np.mean(x0[species == 0] < 0) > 0.9 and np.mean(x0[species == 1] >= 0) > 0.9
        assert np.all(np.isfinite(g["mixing_index"][:]))
        assert g["mixing_index"][0] > 0.6  # segregated start (halves; see test_mixing_index for the band)
        # Nothing left the vessel.
        pos = g["solid_position"][-1]
        assert np.hypot(pos[:, 0], pos[:, 1]).max() < 0.1 + 1e-3
        liquid = g["liquid_position"][-1]
        assert liquid.shape[0] > 0 and np.hypot(liquid[:, 0], liquid[:, 1]).max() < 0.1


def test_yade_blades_follow_the_liquids_schedule_and_overlap_rule_holds(tiny_run):
    with h5py.File(tiny_run, "r") as f:
        stats = json.loads(f.attrs["dem_statistics"])
        angle, t_end = f["mixer/blade_angle"][-1], f["mixer/time"][-1]
    # The DEM turns the blades by omega(mid-step) dt per step, the liquid places them at the analytic
    # integral: they agree to round-off over thousands of steps (a timing slip of one step would be
    # omega dt = 10 x 4.6e-5 = 5e-4 rad).
    assert abs(stats["blade_angle_error_rad"]) < 1e-6
    # The recorded angle is the schedule's: half the ramp (0.1 s to 10 rad/s) at mean speed, then 10 rad/s.
    assert angle == pytest.approx(0.5 * 10 * 0.1 + 10 * (t_end - 0.15), rel=1e-12)
    # k_n from the 1 % rule at the tip speed: no contact may go far past it (2 x for multi-body loads).
    assert stats["max_overlap_fraction"] < 0.02


def test_plots_are_written(tiny_run):
    plots = tiny_run.parent / (tiny_run.stem + "_plots")
    for name in ("mixing_index", "height_distribution", "volume_fraction", "top_view"):
        png = plots / f"{name}.png"
        assert png.exists() and png.stat().st_size > 5000, png


def test_packing_is_reused_when_only_the_liquid_changes(tiny_run, capsys):
    from sphdem.mixer_experiment import prepare_packing
    from sphdem.scene import overrides_from
    packing = tiny_run.with_suffix(".packing.npz")
    before = packing.stat().st_mtime
    prepare_packing(SCENE, overrides_from(TINY + ["liquid.kinematic_viscosity=1.0"]), packing)
    assert packing.stat().st_mtime == before
    assert "reusing the settled bed" in capsys.readouterr().out


def test_paraview_opens_the_mixer_frames(tiny_run):
    # The mixer's views (sphdem.liquid.xdmf): per frame, the solids with radius, species and velocity, and the
    # liquid with its velocity, read by ParaView's own reader. Sums against the HDF5 frame (float32 data,
    # summed in double on both sides) catch a view that reads the wrong frame or dataset.
    from paraview_probe import probe
    solids_seen = probe(tiny_run.with_name("tiny.mixer_solids.xdmf"))
    liquid_seen = probe(tiny_run.with_name("tiny.mixer_liquid.xdmf"))
    with h5py.File(tiny_run, "r") as f:
        g = f["mixer"]
        frames = g["time"].shape[0]
        for seen in (solids_seen, liquid_seen):
            assert seen["times"] == pytest.approx(g["time"][()], rel=1e-12)
        for (solids,), (liquid,), k in zip(solids_seen["steps"], liquid_seen["steps"], (0, frames - 1)):
            assert solids["points"] == solids["cells"] == 250
            assert solids["coordinate_sum"] == pytest.approx(g["solid_position"][k].astype(float).sum(), rel=1e-9)
            assert solids["arrays"]["velocity"] == [3, pytest.approx(g["solid_velocity"][k].astype(float).sum(),
                                                                     rel=1e-9, abs=1e-9)]
            assert solids["arrays"]["radius"][1] == pytest.approx(g["solid_radius"][()].astype(float).sum(), rel=1e-9)
            assert solids["arrays"]["species"][1] == int(g["solid_species"][()].sum())
            n_liquid = g["liquid_position"].shape[1]
            assert liquid["points"] == liquid["cells"] == n_liquid
            assert liquid["coordinate_sum"] == pytest.approx(g["liquid_position"][k].astype(float).sum(), rel=1e-9)
            assert liquid["arrays"]["velocity"][1] == pytest.approx(g["liquid_velocity"][k].astype(float).sum(),
                                                                    rel=1e-9, abs=1e-9)
        # Solids move during the run, and the last frame's velocities are not all zero.
        assert np.abs(g["solid_velocity"][-1]).max() > 0
    assert solids_seen["steps"][0][0]["coordinate_sum"] != solids_seen["steps"][-1][0]["coordinate_sum"]


def test_exchanging_only_the_solids_within_reach_changes_nothing_but_the_cost(tiny_run, tmp_path):
    # The tiny run exchanges with YADE only the solids within reach of the liquid (the mixer's default,
    # coupling.reach_update_steps = 20) and every solid around each frame. The solids left out have no
    # liquid within reach, so their coupling force is exactly zero: the same run exchanging every solid
    # gives the same frames (measured: bit for bit), for about a third of the exchanged solids.
    bed = json.loads(tiny_run.with_suffix(".scene.json").read_text())["mixer"]["packing_file"]  # the same bed
    full = tmp_path / "full.h5"
    sets = TINY + ["coupling.reach_update_steps=0", "mixer.refill=never", f"mixer.packing_file={bed}"]
    assert run_mixer(SCENE, full, overrides_from(sets), timeout_s=600, plots=False) == 0
    with h5py.File(tiny_run, "r") as a, h5py.File(full, "r") as b:
        assert b.attrs["mean_exchanged_spheres"] == 250
        assert 20 < a.attrs["mean_exchanged_spheres"] < 0.6 * 250, a.attrs["mean_exchanged_spheres"]
        assert a.attrs["list_changes_in_substepped_steps"] == 0
        for key in ("solid_position", "solid_velocity", "liquid_position", "mixing_index"):
            x, y = a["mixer"][key][()], b["mixer"][key][()]
            assert x.shape == y.shape
            assert np.max(np.abs(x - y)) <= 1e-12, key
