"""Mixing indices (paper section 2.6, eq 25, and Lacey) on a packing-like point set of the paper's size.

The bed: spheres d = 10 mm on a jittered cubic lattice filling a cylinder R = 0.2 m, H = 0.13 m
(about 15.5k particles, the paper's 19,440 solids are of the same order). Tolerances come from the
geometric / statistical estimates written next to each assertion, not from measured values.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from sphdem.analysis.mixing import index_series, lacey_index, local_average_index

D = 0.010        # particle diameter [m]
R = 0.2          # vessel radius [m]
H = 0.13         # bed height [m]
RVES = {"paper 30x30x40 mm": (0.030, 0.030, 0.040), "cube 50 mm": (0.050, 0.050, 0.050)}
# Grid shifts as fractions of the RVE in each axis: interfaces land at different places inside the cells.
OFFSET_FRACTIONS = [(0, 0, 0), (0.25, 0.5, 0.75), (0.5, 0.25, 0.1), (0.75, 0.75, 0.5), (0.1, 0.9, 0.3)]
SAFETY = 1.5     # rim cells dropped by min_count shorten the chords; cells are discrete


@pytest.fixture(scope="module")
def bed():
    rng = np.random.default_rng(20210301)
    c = (np.arange(-R / D, R / D) + 0.5) * D
    z = (np.arange(round(H / D)) + 0.5) * D
    x, y, zz = (a.ravel() for a in np.meshgrid(c, c, z, indexing="ij"))
    inside = np.hypot(x, y) <= R - D / 2
    pos = np.column_stack([x[inside], y[inside], zz[inside]])
    pos += rng.uniform(-0.2 * D, 0.2 * D, pos.shape)  # jitter: no lattice planes aligned with the grid
    assert 15_000 <= len(pos) <= 20_000
    return pos, rng


def offsets(rve):
    return [np.multiply(f, rve) for f in OFFSET_FRACTIONS]


def nominal(rve):
    """Nominal cell count n (lattice density 1/d^3) and number of cells C in the bed, both halved to be
    conservative (partly filled rim cells hold fewer particles; some cells are dropped)."""
    n = np.prod(rve) / D ** 3
    cells = math.pi * R ** 2 * H / np.prod(rve)
    return n / 2, cells / 2


def segregated_bounds(straddling_fraction, rve):
    """With a fraction phi of the cells straddling an interface and all other cells pure:
    s^2 = p(1-p) - sum_straddling w f(1-f) >= p(1-p) (1 - phi) for p = 1/2, so s/s0 >= sqrt(1 - phi);
    with r = sr/s0 = 1/sqrt(n): xi >= (sqrt(1 - phi) - r) / (1 - r) and Lacey <= phi / (1 - r^2)."""
    n, _ = nominal(rve)
    r = 1 / math.sqrt(n)
    phi = SAFETY * straddling_fraction
    return (math.sqrt(1 - phi) - r) / (1 - r), phi / (1 - r ** 2)


def random_sigmas(rve):
    """Sampling scatter of a random mixture: s^2 from C cells has relative sd sqrt(2/C), so s has 1/sqrt(2C).
    xi = (s - sr)/(s0 - sr) -> sd r/(1-r)/sqrt(2C); Lacey 1 - (s^2 - sr^2)/(s0^2 - sr^2) -> r^2/(1-r^2) sqrt(2/C)."""
    n, cells = nominal(rve)
    r = 1 / math.sqrt(n)
    return r / (1 - r) / math.sqrt(2 * cells), r ** 2 / (1 - r ** 2) * math.sqrt(2 / cells)


def evaluate(pos, species, rve):
    res = [local_average_index(pos, species, rve, offset=o) for o in offsets(rve)]
    return np.array([r["xi"] for r in res]), np.array([r["lacey"] for r in res]), res


@pytest.mark.parametrize("name", RVES)
def test_segregated_halves(bed, name):
    pos, _ = bed
    rve = RVES[name]
    xi, lacey, res = evaluate(pos, (pos[:, 0] > 0).astype(np.int8), rve)
    # One column of cells (width ax) straddles the x = 0 plane: a fraction ax / (mean chord) of the cells,
    # mean chord of the disc = area / diameter = pi R / 2. 30 mm: 0.095, 50 mm: 0.16.
    xi_lo, lacey_hi = segregated_bounds(rve[0] / (math.pi * R / 2), rve)
    print(f"{name}: xi {np.round(xi, 4)} lacey {np.round(lacey, 4)} bounds xi >= {xi_lo:.3f}, "
          f"lacey <= {lacey_hi:.3f}; cells used {[r['cells_used'] for r in res]}")
    assert np.all(xi <= 1 + 1e-12) and np.all(lacey >= -1e-12)  # pure cells are the extreme
    assert np.all(xi >= xi_lo), xi
    assert np.all(lacey <= lacey_hi), lacey
    # Spread over offsets: between the aligned grid (xi ~ 1) and the worst case (interface mid-cell).
    assert xi.max() - xi.min() <= 1 - xi_lo
    assert lacey.max() - lacey.min() <= lacey_hi
    assert all(abs(r["p"] - 0.5) < 0.05 for r in res)  # two halves


@pytest.mark.parametrize("name", RVES)
def test_random_mixture(bed, name):
    pos, rng = bed
    rve = RVES[name]
    species = rng.permutation((pos[:, 0] > 0).astype(np.int8))
    xi, lacey, _ = evaluate(pos, species, rve)
    sd_xi, sd_lacey = random_sigmas(rve)
    print(f"{name}: xi {np.round(xi, 4)} lacey {np.round(lacey, 4)}; 5 sd: xi {5 * sd_xi:.3f}, "
          f"lacey {5 * sd_lacey:.4f}")
    assert np.all(np.abs(xi) <= 5 * sd_xi), xi
    assert np.all(np.abs(lacey - 1) <= 5 * sd_lacey), lacey
    # Different offsets are different partitions of the same mixture: spread within +-5 sd.
    assert xi.max() - xi.min() <= 10 * sd_xi
    assert lacey.max() - lacey.min() <= 10 * sd_lacey


@pytest.mark.parametrize("name", RVES)
def test_layered_segregation(bed, name):
    pos, _ = bed
    rve = RVES[name]
    xi, lacey, _ = evaluate(pos, (pos[:, 2] > H / 2).astype(np.int8), rve)
    # A horizontal interface at mid-height crosses one layer of cells, a fraction az / H of the cells
    # (0.31 for 40 mm, 0.38 for 50 mm); same bound as for the vertical interface.
    xi_lo, lacey_hi = segregated_bounds(rve[2] / H, rve)
    print(f"{name}: xi {np.round(xi, 4)} lacey {np.round(lacey, 4)} bounds xi >= {xi_lo:.3f}, "
          f"lacey <= {lacey_hi:.3f}")
    assert np.all(xi >= xi_lo), xi
    assert np.all(lacey <= lacey_hi), lacey
    assert xi.min() > 0.5 and lacey.max() < 0.5  # clearly on the segregated side


def test_helpers_agree(bed):
    pos, rng = bed
    species = (pos[:, 0] > 0).astype(np.int8)
    rve = RVES["paper 30x30x40 mm"]
    res = local_average_index(pos, species, rve)
    assert lacey_index(pos, species, rve) == pytest.approx(res["lacey"])
    frames = np.stack([pos, pos])
    xi, lacey = index_series(frames, species, rve)
    assert xi.shape == lacey.shape == (2,) and xi[0] == pytest.approx(res["xi"])
    # eq 25 pieces: eta_s = sqrt((1-p)/p); eta_r from the mean cell count.
    p = res["p"]
    assert res["eta_s"] == pytest.approx(math.sqrt((1 - p) / p))
    assert res["eta_r"] == pytest.approx(math.sqrt((1 - p) / p / res["mean_count"]))
    assert res["cells_used"] <= res["cells_occupied"]
    # A region (box) restricts the analysis: the x > 0 half alone is one species.
    with pytest.raises(ValueError, match="only one species"):
        local_average_index(pos, species, rve, region=((0.001, -1, -1), (1, 1, 1)))
    mask = pos[:, 1] > 0  # the y > 0 half still holds both species
    assert local_average_index(pos, species, rve, region=mask)["xi"] > 0.8


def test_bad_input(bed):
    pos, _ = bed
    species = (pos[:, 0] > 0).astype(np.int8)
    rve = RVES["paper 30x30x40 mm"]
    with pytest.raises(ValueError, match=r"species must have shape"):
        local_average_index(pos, species[:-1], rve)
    with pytest.raises(ValueError, match=r"positions must have shape \(N, 3\)"):
        local_average_index(pos[:, :2], species, rve)
    with pytest.raises(ValueError, match=r"only 0 and 1.*\[2\]"):
        local_average_index(pos, np.where(species, 2, 0), rve)
    with pytest.raises(ValueError, match=r"rve_size must be > 0"):
        local_average_index(pos, species, (0.03, 0.0, 0.04))
    with pytest.raises(ValueError, match=r"rve_size must be > 0"):
        local_average_index(pos, species, -0.05)
    with pytest.raises(ValueError, match=r"only one species present"):
        local_average_index(pos, np.zeros(len(pos), int), rve)
    bad = pos.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match=r"NaN"):
        local_average_index(bad, species, rve)


def test_rve_too_large_raises(bed):
    pos, _ = bed
    species = (pos[:, 0] > 0).astype(np.int8)
    with pytest.raises(ValueError, match=r"rve_size .* too large"):
        local_average_index(pos, species, (1.0, 1.0, 1.0))  # one cell holds the whole bed
