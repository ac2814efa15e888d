"""Signed distances of points from the scene's walls, in numpy, for the fill and the checks made before a
run; the engine has its own (WallPrimitive::signed_distance) for the liquid during it, with the same
formulas. A mesh wall's distances come from the engine's own TriangleMesh."""
from __future__ import annotations

import numpy as np

from sphdem.scene.mesh_file import engine_mesh


def box_outside_distance(points: np.ndarray, lo, hi) -> np.ndarray:
    """Exact signed distance [m] of points from an axis-aligned box, > 0 outside (the liquid side),
    < 0 inside; the same function as WallPrimitive::box_outside in the engine."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    q = np.abs(np.asarray(points, float) - 0.5 * (lo + hi)) - 0.5 * (hi - lo)
    return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)


def signed_distances(points: np.ndarray, walls: list[dict], exact_within: float = np.inf) -> np.ndarray:
    """(n_points, n_walls) signed distances [m], positive on the liquid side. `exact_within` [m]: farther from
    a closed mesh wall only the side is needed, and its distance is given as +-exact_within (much cheaper
    for the lattice points of a fill); the analytic walls are always exact."""
    from sphdem.scene.mesh_file import engine_mesh

    out = np.empty((len(points), len(walls)))
    for k, wall in enumerate(walls):
        if "plane" in wall:
            p, n = np.array(wall["plane"]["point"]), np.array(wall["plane"]["normal"])
            out[:, k] = (points - p) @ n
        elif "box_outside" in wall:
            out[:, k] = box_outside_distance(points, wall["box_outside"]["lo"], wall["box_outside"]["hi"])
        elif "mesh" in wall:
            out[:, k] = engine_mesh(wall["mesh"]).signed_distances(np.asarray(points, float), exact_within)
        else:
            c, a, R = np.array(wall["cylinder"]["center"]), np.array(wall["cylinder"]["axis"]), wall["cylinder"]["radius"]
            rel = points - c
            radial = rel - np.outer(rel @ a, a)
            out[:, k] = R - np.linalg.norm(radial, axis=1)
    return out
