"""Dummy wall particles (Adami et al. 2012) behind the walls of a scene.

Plane walls (and any shape without its own rule) get the continuation of the liquid's cubic lattice
behind them. A cylinder gets rings instead: on a cubic lattice a curved wall is jagged, its dummy
layer has holes, the liquid beside it is short of density (so of pressure) and a deep column leaks
into the wall and sinks. Rings at radius R + (k + 1/2) dx with a spacing of about dx along the
circumference cover the wall evenly.
"""
from __future__ import annotations

import math

import numpy as np


def _orthonormal_basis(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(axis, e1)


def ring_fill(region: dict, lo: np.ndarray, hi: np.ndarray, origin: np.ndarray, dx: float) -> np.ndarray:
    """Liquid filling a cylinder region on concentric rings (and a centre column), so that beside a
    cylinder wall of the same radius the liquid sits at about dx/2 from the wall all round, as it
    does beside a plane."""
    cyl = region["cylinder"]
    c, a, R, length = np.array(cyl["center"]), np.array(cyl["axis"]), cyl["radius"], cyl["length"]
    e1, e2 = _orthonormal_basis(a)
    offset = ((origin - c) @ a) % dx
    levels = offset + (np.arange(math.floor(-offset / dx - 0.5), math.ceil((length - offset) / dx)) + 0.5) * dx
    levels = levels[(levels >= 0) & (levels <= length)]
    # K rings: the outermost at R - dx/2 (dx/2 from a wall of the region's radius, as beside a
    # plane), the others at spacing dr = (R - dx/2) / (K - 1/2) down to r = dr/2 (no centre column:
    # one would be crowded). Each ring holds n = 2 pi r dr / dx^2 particles, so the volume per
    # particle stays dx^3 (the stiff equation of state turns a 1 % density error into a pressure of
    # 7 % of rho0 c0^2 / 7).
    n_rings = max(1, round((R - 0.5 * dx) / dx + 0.5))
    dr = (R - 0.5 * dx) / (n_rings - 0.5)
    rings = []
    for k in range(n_rings):
        r = R - 0.5 * dx - k * dr
        n_theta = max(1, round(2 * math.pi * r * dr / dx ** 2))
        theta = (np.arange(n_theta) + 0.5 * (k % 2)) * 2 * math.pi / n_theta
        rings.append(r * (np.outer(np.cos(theta), e1) + np.outer(np.sin(theta), e2)))
    disc = np.concatenate(rings)
    pts = np.concatenate([c + s * a + disc for s in levels]) if len(levels) else np.zeros((0, 3))
    return pts[np.all((pts >= lo) & (pts <= hi), axis=1)]


def cylinder_rings(wall: dict, lo: np.ndarray, hi: np.ndarray, origin: np.ndarray, dx: float, layers: int) -> np.ndarray:
    """Ring particles behind a cylinder wall, for every lattice level along the axis inside [lo, hi]."""
    c = np.array(wall["cylinder"]["center"])
    a = np.array(wall["cylinder"]["axis"])
    R = wall["cylinder"]["radius"]
    e1, e2 = _orthonormal_basis(a)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    along = (corners - c) @ a
    # Levels aligned with the liquid lattice when the axis is a coordinate axis (origin + (j + 1/2) dx).
    offset = ((origin - c) @ a) % dx
    j0, j1 = math.floor((along.min() - offset) / dx - 0.5), math.ceil((along.max() - offset) / dx - 0.5)
    levels = offset + (np.arange(j0, j1 + 1) + 0.5) * dx
    points = []
    for k in range(layers):
        r = R + (k + 0.5) * dx
        n_theta = max(6, round(2 * math.pi * r / dx))
        theta = (np.arange(n_theta) + 0.5 * (k % 2)) * 2 * math.pi / n_theta  # stagger the layers
        ring = r * (np.outer(np.cos(theta), e1) + np.outer(np.sin(theta), e2))
        for s in levels:
            points.append(c + s * a + ring)
    pts = np.concatenate(points) if points else np.zeros((0, 3))
    return pts[np.all((pts >= lo) & (pts <= hi), axis=1)]


def dummy_particles(walls: list[dict], signed_distances, lo, hi, near_lo, near_hi, origin, dx: float,
                    layers: int, lattice) -> np.ndarray:
    """Dummy particles for all walls: within `layers` x dx behind at least one wall, never in front of
    any wall, and within [near_lo, near_hi] (where the liquid can reach them)."""
    lo, hi, origin = np.asarray(lo, float), np.asarray(hi, float), np.asarray(origin, float)
    thickness = layers * dx * (1 + 1e-9)
    cylinders = [k for k, w in enumerate(walls) if "cylinder" in w]
    others = [k for k in range(len(walls)) if k not in cylinders]

    grid = lattice(lo, hi, origin, dx)
    sd = signed_distances(grid, walls)
    depth_other = -sd[:, others].min(axis=1) if others else np.full(len(grid), -np.inf)
    inside_cyl = np.all(sd[:, cylinders] >= 0, axis=1) if cylinders else np.ones(len(grid), bool)
    # Lattice dummies: behind a non-cylinder wall, not behind any cylinder (the rings cover those),
    # and not deeper than the dummy thickness behind anything.
    keep = (depth_other > 0) & (depth_other <= thickness) & inside_cyl & (sd.min(axis=1) >= -thickness)
    parts = [grid[keep]]
    for k in cylinders:
        rings = cylinder_rings(walls[k], lo, hi, origin, dx, layers)
        if len(rings) == 0:
            continue
        sd_r = signed_distances(rings, walls)
        # Behind this cylinder, not in front of... not more than the thickness behind any other wall.
        parts.append(rings[sd_r.min(axis=1) >= -thickness])
    dummies = np.concatenate(parts)
    near = np.all((dummies >= near_lo) & (dummies <= near_hi), axis=1)
    return dummies[near]
