"""Mixer plots (paper Figs 9-17) on a small synthetic /mixer HDF5 file, and the numbers behind Figs 10/11."""
from __future__ import annotations

import math

import h5py
import numpy as np
import pytest

from sphdem.analysis import mixer_plots as mp

D = 0.010                 # solid diameter [m]
R = 0.1                   # vessel radius [m]
H_BED = 0.06              # bed height [m]
CENTER = (0.3, -0.2)      # vessel axis off the origin, so plots must use axis_center
FLOOR = 0.05              # floor height [m]
LIQUID_VOLUME = 1.0e-6    # one liquid particle [m^3] (1 g at 1000 kg/m^3)
FRAMES = 4


def _bed(rng):
    c = (np.arange(-R / D, R / D) + 0.5) * D
    z = (np.arange(round(H_BED / D)) + 0.5) * D
    x, y, zz = (a.ravel() for a in np.meshgrid(c, c, z, indexing="ij"))
    keep = np.hypot(x, y) <= R - D / 2
    pos = np.column_stack([x[keep], y[keep], zz[keep]]) + rng.uniform(-0.2 * D, 0.2 * D, (keep.sum(), 3))
    return pos + (CENTER[0], CENTER[1], FLOOR)


def write_mixer(path, stored_index: bool = False, liquid: int = 120, seed: int = 1):
    """Frame 0: species 1 on the x > axis half (segregated); later frames swap a growing share of the
    particles between places, the last frame is a full shuffle. Liquid starts as a layer on top and ends
    in the middle of the bed."""
    rng = np.random.default_rng(seed)
    sites = _bed(rng)
    n = len(sites)
    species = (sites[:, 0] > CENTER[0]).astype(np.int8)
    time = np.linspace(0.0, 3.0, FRAMES)
    solid = np.empty((FRAMES, n, 3), np.float32)
    for i, share in enumerate(np.linspace(0, 1, FRAMES)):
        order = np.arange(n)
        moved = rng.choice(n, int(share * n), replace=False)
        order[moved] = rng.permutation(moved)
        solid[i] = sites[order]
    liq = np.empty((FRAMES, liquid, 3), np.float32)
    angle = rng.uniform(0, 2 * math.pi, liquid)
    rad = R * np.sqrt(rng.uniform(0, 0.8, liquid))
    for i in range(FRAMES):
        top = FLOOR + H_BED + D - i / (FRAMES - 1) * H_BED / 2  # sinks from the top to mid-bed
        liq[i] = np.column_stack([CENTER[0] + rad * np.cos(angle), CENTER[1] + rad * np.sin(angle),
                                  np.full(liquid, top) + rng.uniform(-D, D, liquid)])
    with h5py.File(path, "w") as f:
        g = f.create_group("mixer")
        g.attrs.update(vessel_radius=R, vessel_height=0.2, axis_center=CENTER, floor_z=FLOOR, solid_diameter=D,
                       rve_size=(0.03, 0.03, 0.04), liquid_particle_volume=LIQUID_VOLUME)
        g["time"] = time
        g["solid_position"] = solid
        g["solid_species"] = species
        g["solid_radius"] = np.full(n, D / 2, np.float32)
        g["liquid_position"] = liq
        g["blade_angle"] = 10.0 * time
        if stored_index:
            g["mixing_index"] = np.linspace(1, 0.05, FRAMES)
            g["lacey_index"] = np.linspace(0, 0.95, FRAMES)
    return path


@pytest.fixture
def result(tmp_path):
    return write_mixer(tmp_path / "mixer_case.h5")


def test_make_all_and_study(tmp_path, result):
    pngs = mp.make_all(result, tmp_path / "plots")
    assert [p.name for p in pngs] == ["mixing_index.png", "height_distribution.png", "volume_fraction.png",
                                      "top_view.png"]
    other = write_mixer(tmp_path / "stored.h5", stored_index=True, liquid=0, seed=2)
    pngs.append(mp.plot_study([(result, "computed xi"), (other, "stored xi, no liquid")], tmp_path / "study.png",
                              "synthetic study"))
    pngs.append(mp.plot_top_view(other, tmp_path / "top_no_liquid.png", frames=(0, 1, -1)))
    for p in pngs:
        assert p.is_file() and p.stat().st_size > 5_000, p


def test_mixing_series_computed_and_stored(tmp_path, result):
    t, xi, lacey = mp.mixing_series(result)
    assert t.shape == xi.shape == lacey.shape == (FRAMES,)
    # Segregated halves: one column of 30 mm cells straddles the interface, 2 ax / (pi R) = 0.19 of the
    # cells; with the 1.5 safety of test_mixing_index: xi >= (sqrt(1 - 0.29) - 1/6) / (5/6) = 0.81,
    # Lacey <= 0.29 / (1 - 1/36) = 0.30.
    assert xi[0] > 0.75 and lacey[0] < 0.35
    # Full shuffle: ~50 cells of ~36 particles, xi sd ~ r / (1 - r) / sqrt(2 C) = 0.02; allow ~7 sd.
    assert abs(xi[-1]) < 0.15 and lacey[-1] > 0.9
    assert np.all(np.diff(xi) < 0.05)              # mixing progresses
    stored = write_mixer(tmp_path / "stored.h5", stored_index=True)
    assert mp.mixing_series(stored)[1] == pytest.approx(np.linspace(1, 0.05, FRAMES))


def test_height_distribution_hand_case():
    edges = np.array([0.0, 0.01, 0.02, 0.03, 0.04])
    frac = mp.height_distribution([0.005, 0.015, 0.015, 0.035], edges)
    assert frac == pytest.approx([0.25, 0.5, 0.0, 0.25])
    assert mp.height_distribution([], edges) == pytest.approx(np.zeros(4))


def test_volume_fraction_hand_case():
    edges = np.array([0.0, 0.01, 0.02, 0.03])
    frac = mp.volume_fraction_by_height(
        [np.array([0.005, 0.015]), np.array([0.005]), np.array([0.025, 0.025])],
        [np.array([1e-6, 1e-6]), 3e-6, 2e-6], edges)
    assert frac[:, 0] == pytest.approx([0.25, 0.75, 0.0])  # 1 of 4 um^3 ... 3 of 4
    assert frac[:, 1] == pytest.approx([1.0, 0.0, 0.0])
    assert frac[:, 2] == pytest.approx([0.0, 0.0, 1.0])
    empty = mp.volume_fraction_by_height([np.array([0.005])], [1e-6], np.array([0.0, 0.01, 0.02]))
    assert empty[0, 0] == 1 and np.isnan(empty[0, 1])


@pytest.mark.parametrize("frame", [0, -1])
def test_fig10_fig11_numbers_on_result(result, frame):
    d = mp.read_frame(result, frame)
    z_by_type, vol_by_type = mp._types(d)
    edges = mp._edges_for(d, z_by_type, None)
    assert np.all(np.diff(edges) == pytest.approx(2 * D))
    for z in z_by_type:
        assert z.min() >= edges[0] and z.max() <= edges[-1]
        assert mp.height_distribution(z, edges).sum() == pytest.approx(1.0)
    frac = mp.volume_fraction_by_height(z_by_type, vol_by_type, edges)
    occupied = ~np.isnan(frac[0])
    assert occupied.any()
    assert frac[:, occupied].sum(axis=0) == pytest.approx(np.ones(occupied.sum()))
    # The bed's bottom bin holds solids only (liquid starts on top): solid volume fraction 1.
    assert frac[2, 0] == 0 and frac[0, 0] + frac[1, 0] == pytest.approx(1.0)


def test_cli(tmp_path, result, capsys):
    assert mp.main([str(result)]) == 0
    out_dir = result.with_name("mixer_case_plots")
    assert sorted(p.name for p in out_dir.glob("*.png")) == ["height_distribution.png", "mixing_index.png",
                                                             "top_view.png", "volume_fraction.png"]
    assert str(out_dir) in capsys.readouterr().out
    other = tmp_path / "not_mixer.h5"
    with h5py.File(other, "w") as f:
        f["coupled/time"] = [0.0]
    with pytest.raises(SystemExit, match="no /mixer group"):
        mp.main([str(other), "--out-dir", str(tmp_path / "x")])
    with pytest.raises(SystemExit, match="no such file"):
        mp.main([str(tmp_path / "missing.h5")])
