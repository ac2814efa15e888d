"""Mixing indices of a binary granular mixture (paper section 2.6, eq 25; Lacey 1954).

Both indices bin the particles into a 3-D grid of cells (representative volume elements, RVEs) and look
at how the number fraction of species 1 scatters from cell to cell:

* the paper's local-average index xi (eq 25): 1 = fully segregated, 0 = fully (randomly) mixed;
* the Lacey index M: 0 = fully segregated, 1 = fully mixed.

Pure numpy; one pass of ``np.unique`` over the cell ids, so 20k particles take about a millisecond.
"""
from __future__ import annotations

from typing import Iterable

import numpy as np


def _as_positions(positions) -> np.ndarray:
    pos = np.asarray(positions, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise ValueError(f"positions must have shape (N, 3) [m], got {pos.shape}")
    if not np.all(np.isfinite(pos)):
        raise ValueError("positions contain NaN or infinite values")
    return pos


def _as_species(species, n: int) -> np.ndarray:
    sp = np.asarray(species)
    if sp.shape != (n,):
        raise ValueError(f"species must have shape ({n},) to match positions, got {sp.shape}")
    if sp.dtype == bool:
        return sp.astype(np.int64)
    if not np.issubdtype(sp.dtype, np.number):
        raise ValueError(f"species must be numeric 0/1 (binary mixture), got dtype {sp.dtype}")
    bad = ~np.isin(sp, (0, 1))
    if bad.any():
        raise ValueError(f"species must hold only 0 and 1 (binary mixture), found {np.unique(sp[bad])[:5].tolist()}")
    return sp.astype(np.int64)


def _as_vector3(value, name: str, positive: bool = False) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.ndim == 0:
        v = np.full(3, float(v))
    if v.shape != (3,):
        raise ValueError(f"{name} must be a scalar or 3 values (x, y, z) [m], got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be finite, got {v.tolist()}")
    if positive and np.any(v <= 0):
        raise ValueError(f"{name} must be > 0 in every axis, got {v.tolist()} m")
    return v


def _region_mask(region, pos: np.ndarray) -> np.ndarray:
    """region: None (all particles), a boolean mask (N,), or a box ((x0, y0, z0), (x1, y1, z1)) [m]."""
    if region is None:
        return np.ones(len(pos), dtype=bool)
    r = np.asarray(region)
    if r.dtype == bool:
        if r.shape != (len(pos),):
            raise ValueError(f"region mask must have shape ({len(pos)},), got {r.shape}")
        return r
    r = r.astype(float)
    if r.shape != (2, 3):
        raise ValueError("region must be a boolean mask (N,) or a box ((x0, y0, z0), (x1, y1, z1)) [m]")
    return np.all((pos >= r[0]) & (pos <= r[1]), axis=1)


def cell_counts(positions, species, rve_size, origin=None, offset=(0.0, 0.0, 0.0)):
    """Counts per occupied grid cell: (n_c total particles, k_c particles of species 1), int arrays.

    The grid has cells of size rve_size [m] and a corner at ``origin + offset`` (origin defaults to the
    particles' bounding-box minimum); cells extend in both directions as far as needed.
    """
    pos = _as_positions(positions)
    sp = _as_species(species, len(pos))
    a = _as_vector3(rve_size, "rve_size", positive=True)
    o = pos.min(axis=0) if origin is None else _as_vector3(origin, "origin")
    corner = o + _as_vector3(offset, "offset")
    ijk = np.floor((pos - corner) / a).astype(np.int64)
    ijk -= ijk.min(axis=0)  # offsets may put particles at negative indices; only relative ids matter
    dims = ijk.max(axis=0) + 1
    flat = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]
    _, cell_of = np.unique(flat, return_inverse=True)
    return np.bincount(cell_of), np.bincount(cell_of, weights=sp).astype(np.int64)


def local_average_index(positions, species, rve_size, origin=None, offset=(0.0, 0.0, 0.0), min_count=None,
                        region=None) -> dict:
    """The paper's local-average mixing index xi (eq 25) and the Lacey index M from one grid of RVEs.

    positions: (N, 3) particle centres [m]; species: (N,) 0/1 (bool accepted); rve_size: cell size
    (ax, ay, az) [m] (a scalar means a cube; the paper uses 30 x 30 x 40 mm, >= 5 particle diameters);
    origin: grid corner [m] (default: bounding-box minimum of the selected particles), shifted by
    offset [m]; region: None, a boolean mask (N,) or a box ((x0, y0, z0), (x1, y1, z1)) [m] selecting
    the particles to analyse.

    Which cells count: only cells holding >= min_count particles (default: half the mean count of the
    occupied cells, at least 2). Cells cut by the vessel wall, the floor or the free surface hold a few
    particles; their fraction f_c scatters binomially by ~sqrt(p(1-p)/n_c), which is noise about the
    cell's size, not segregation, and an offset of the grid would change how many such slivers exist.

    Statistic: f_c = k_c / n_c (number fraction of species 1 in cell c). Cells are weighted by their
    count n_c: the mean of f_c is then exactly p (species-1 fraction of the particles in the used cells)
    and the variance is s^2 = sum_c n_c (f_c - p)^2 / sum_c n_c (the count-weighted variance about p).
    The coefficient of variation is eta = s / p, i.e. standard deviation divided by mean. (The paper's
    text says "mean divided by standard deviation"; that would make eq 25 run the wrong way, with the
    segregated limit smallest. With std / mean the segregated limit is the largest and xi = 1 segregated,
    0 mixed, as the paper states.)

    Limits, in the same weighting so that both are exact expectations:
      fully segregated (every cell pure): s0^2 = p (1 - p), eta_s = sqrt((1 - p) / p);
      fully random (binomial scatter of each cell's own count n_c): sr^2 = sum_c w_c p(1-p)/n_c with
      w_c = n_c / sum n_c, i.e. p(1-p) / mean(n_c); eta_r = sr / p.
    xi = (eta - eta_r) / (eta_s - eta_r); xi <= 1 always, and a random mixture scatters around 0
    (slightly negative values are sampling noise).
    Lacey: M = (s0^2 - s^2) / (s0^2 - sr^2), 0 segregated, 1 mixed.

    Returns a dict: xi, eta, eta_s, eta_r, lacey, cells_used, cells_occupied, mean_count (mean n_c of
    the used cells), min_count (the threshold applied), p.
    Raises ValueError for malformed input, a single species, or fewer than 2 usable cells.
    """
    pos = _as_positions(positions)
    sp = _as_species(species, len(pos))
    keep = _region_mask(region, pos)
    pos, sp = pos[keep], sp[keep]
    if len(pos) == 0:
        raise ValueError("no particles in the selected region")
    if sp.min() == sp.max():
        raise ValueError(f"only one species present (all particles are species {sp[0]}); "
                         "a mixing index needs both species 0 and 1")

    n, k = cell_counts(pos, sp, rve_size, origin, offset)
    if min_count is None:
        min_count = max(2.0, 0.5 * n.mean())
    elif min_count < 1:
        raise ValueError(f"min_count must be >= 1, got {min_count}")
    used = n >= min_count
    if used.sum() < 2:
        raise ValueError(f"only {int(used.sum())} cell(s) hold >= {min_count:g} particles "
                         f"({len(n)} occupied cells for {len(pos)} particles): rve_size "
                         f"{np.ravel(rve_size).tolist()} m is too large (or too few particles) for an index")
    n, k = n[used], k[used]
    p = k.sum() / n.sum()
    if p in (0.0, 1.0):
        raise ValueError("only one species present in the usable cells; a mixing index needs both")

    f = k / n
    s2 = np.sum(n * (f - p) ** 2) / n.sum()
    s0_2 = p * (1 - p)
    sr2 = s0_2 * len(n) / n.sum()  # = sum_c (n_c / sum n) * p(1-p)/n_c
    eta, eta_s, eta_r = np.sqrt(s2) / p, np.sqrt(s0_2) / p, np.sqrt(sr2) / p
    return {"xi": float((eta - eta_r) / (eta_s - eta_r)), "eta": float(eta), "eta_s": float(eta_s),
            "eta_r": float(eta_r), "lacey": float((s0_2 - s2) / (s0_2 - sr2)), "cells_used": int(len(n)),
            "cells_occupied": int(used.size), "mean_count": float(n.mean()), "min_count": float(min_count),
            "p": float(p)}


def lacey_index(positions, species, rve_size, origin=None, offset=(0.0, 0.0, 0.0), min_count=None,
                region=None) -> float:
    """Lacey index M (0 segregated, 1 mixed) from the same grid as local_average_index."""
    return local_average_index(positions, species, rve_size, origin, offset, min_count, region)["lacey"]


def index_series(frames_positions: Iterable, species, rve_size, **kw) -> tuple[np.ndarray, np.ndarray]:
    """xi and Lacey M over frames: frames_positions is (F, N, 3) [m] or an iterable of (N, 3) arrays;
    species (N,) is the same for every frame; kw go to local_average_index. Returns (xi, lacey), each (F,)."""
    out = [local_average_index(pos, species, rve_size, **kw) for pos in frames_positions]
    return np.array([r["xi"] for r in out]), np.array([r["lacey"] for r in out])
