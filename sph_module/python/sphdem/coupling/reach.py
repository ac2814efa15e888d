"""Which DEM spheres are within reach of the liquid, so only those are exchanged with the DEM.

The fluid side writes, every few steps, the set of occupied cells of a coarse grid (cell width =
kernel support + largest sphere radius + the distance a particle can travel before the next update);
the DEM side couples the spheres whose cell or neighbouring cells hold liquid. A sphere outside
that set has no liquid particle within 2h, so its coupling force is exactly zero and leaving it out
changes nothing but the cost. The file is replaced atomically (write + rename), so a reader never
sees half of it.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np


def cell_width(smoothing_length: float, max_radius: float, v_max: float, steps: int, dt: float) -> float:
    return 2 * smoothing_length + max_radius + v_max * steps * dt


def write_occupancy(path: Path, liquid_positions: np.ndarray, width: float) -> None:
    cells = np.unique(np.floor(liquid_positions / width).astype(np.int64), axis=0)
    tmp = Path(str(path) + ".tmp.npz")
    np.savez(tmp, cells=cells, width=width)
    os.replace(tmp, path)


def spheres_in_reach(path: Path, centres: np.ndarray) -> np.ndarray | None:
    """Boolean mask over `centres`, or None when no occupancy has been written yet: a centre whose cell is
    an occupied cell or one of its 26 neighbours."""
    if not Path(path).exists():
        return None
    with np.load(path) as data:
        cells, width = data["cells"], float(data["width"])
    if len(cells) == 0 or len(centres) == 0:
        return np.zeros(len(centres), bool)
    # The occupied cells grown by one in every direction, as integer keys, then one sorted lookup per
    # centre (vectorised: the YADE side runs this every few steps over every solid).
    shifts = np.array([(dx, dy, dz) for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)])
    grown = (cells[:, None, :] + shifts[None, :, :]).reshape(-1, 3)
    own = np.floor(centres / width).astype(np.int64)
    lo = np.minimum(grown.min(axis=0), own.min(axis=0))
    span = np.maximum(grown.max(axis=0), own.max(axis=0)) - lo + 1

    def keys(c: np.ndarray) -> np.ndarray:
        c = c - lo
        return (c[:, 0] * span[1] + c[:, 1]) * span[2] + c[:, 2]
    return np.isin(keys(own), np.unique(keys(grown)))
