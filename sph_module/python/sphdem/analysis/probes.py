"""Kernel-weighted probes: what a pressure sensor in an SPH liquid reads.

A probe at x reads the Shepard-normalised SPH interpolation
    f(x) = sum_j f_j V_j W(x - x_j) / sum_j V_j W(x - x_j),  V_j = m_j / rho_j,
which averages out the particle-scale pressure noise of weakly compressible SPH (the 2 dx layer mode)
the way a physical sensor of kernel size would.
"""
from __future__ import annotations

import math

import numpy as np


def cubic_spline(r: np.ndarray, h: float) -> np.ndarray:
    """Eq 2 in 3-D, vectorised [1/m^3]."""
    q = r / h
    w = np.where(q < 1, 1 - 1.5 * q ** 2 + 0.75 * q ** 3, np.where(q < 2, 0.25 * (2 - q) ** 3, 0.0))
    return w / (math.pi * h ** 3)


def interpolate(probe_points: np.ndarray, positions: np.ndarray, values: np.ndarray, volumes: np.ndarray,
                h: float) -> np.ndarray:
    """Shepard-normalised kernel interpolation of `values` at each probe point (NaN where no particle is near)."""
    out = np.full(len(probe_points), np.nan)
    for k, x in enumerate(probe_points):
        r = np.linalg.norm(positions - x, axis=1)
        w = cubic_spline(r, h) * volumes
        total = w.sum()
        if total > 0:
            out[k] = (w * values).sum() / total
    return out
