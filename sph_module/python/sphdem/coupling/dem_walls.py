"""The walls a DEM script builds, as mesh walls of the liquid's scene (scene key dem.walls_to_liquid; issue 15),
for either backend: YADE's facets, boxes and walls grouped by the engines that move them
(sphdem/yade/dem_walls.py), LIGGGHTS' `fix mesh/surface` meshes (sphdem/liggghts/liquid.py), so a script
describes its walls once.

A group is {"name", "corners": (n, 3, 3) [m], "motion": None or {"velocity", "angular_velocity", "centre",
"dt"} (sphdem.coupling.followed_walls.KinematicWalls)}, or a plane (with_dem_walls). DEM triangles
have no liquid side, and their order of corners need not agree from one triangle to the next (LIGGGHTS
and YADE contacts are two-sided): each connected piece is first made consistent (neighbours run their
shared edge in opposite directions), then oriented so that most of the liquid's regions lie
on its liquid side (a mill's drum and its end caps: inside; an impeller amid the liquid: outside, even
where it stands at a region's centre)."""
from __future__ import annotations

import numpy as np

from sphdem import _core
from sphdem.scene import SceneError, validate


def weld(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3, 3) facet corners as shared vertices and triangles: corners that coincide to 1e-9 of the
    group's size are one vertex (YADE stores each facet's corners relative to its own centre)."""
    flat = np.asarray(corners, float).reshape(-1, 3)
    size = max(float(np.ptp(flat, axis=0).max()), 1e-300)
    keys = np.round(flat / (1e-9 * size)).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    return flat[first], inverse.reshape(-1, 3).astype(np.int32)


def _pieces(triangles: np.ndarray) -> list[np.ndarray]:
    """The triangle indices of each connected piece (triangles sharing a vertex)."""
    parent = np.arange(triangles.max() + 1)

    def root(v):
        while parent[v] != v:
            parent[v] = parent[parent[v]]
            v = parent[v]
        return v

    for a, b, c in triangles:
        ra, rb, rc = root(a), root(b), root(c)
        parent[rb] = ra
        parent[root(rc)] = ra
    roots = np.array([root(t[0]) for t in triangles])
    return [np.flatnonzero(roots == r) for r in np.unique(roots)]


def consistent(triangles: np.ndarray) -> np.ndarray:
    """The triangles with the corner order of each edge-connected piece made to agree with its first
    triangle's: across every edge shared by two triangles the two run it in opposite directions. An edge
    of three or more triangles (not a surface there) joins nothing."""
    tris = np.array(triangles, copy=True)
    edges: dict[tuple[int, int], list[int]] = {}
    for k, (a, b, c) in enumerate(tris):
        for u, v in ((a, b), (b, c), (c, a)):
            edges.setdefault((min(u, v), max(u, v)), []).append(k)
    done = np.zeros(len(tris), bool)
    for seed in range(len(tris)):
        if done[seed]:
            continue
        done[seed] = True
        stack = [seed]
        while stack:
            k = stack.pop()
            a, b, c = tris[k]
            for u, v in ((a, b), (b, c), (c, a)):
                sharing = edges[(min(u, v), max(u, v))]
                if len(sharing) != 2:
                    continue
                j = sharing[0] if sharing[1] == k else sharing[1]
                if done[j]:
                    continue
                x, y, z = tris[j]
                if (u, v) in ((x, y), (y, z), (z, x)):  # runs the edge the same way: the other side faces out
                    tris[j] = tris[j][::-1]
                done[j] = True
                stack.append(j)
    return tris


def oriented(vertices: np.ndarray, triangles: np.ndarray, liquid_points: np.ndarray) -> np.ndarray:
    """The triangles, each connected piece made consistent and turned so that most of liquid_points ((n, 3)
    or one point) lie on its liquid side."""
    points = np.atleast_2d(np.asarray(liquid_points, float))
    triangles = consistent(triangles)
    out = triangles.copy()
    for piece in _pieces(triangles):
        tris = np.ascontiguousarray(triangles[piece])
        behind = np.count_nonzero(_core.TriangleMesh(vertices, tris).signed_distances(points) < 0)
        behind_flipped = np.count_nonzero(_core.TriangleMesh(vertices, tris[:, ::-1].copy()).signed_distances(points) < 0)
        if abs(behind - behind_flipped) <= 0.02 * len(points):
            # Undecided: an open piece the liquid is in front of either way (a lone plate above it). It faces
            # where the liquid is, on average over its area.
            a, b, c = vertices[tris[:, 0]], vertices[tris[:, 1]], vertices[tris[:, 2]]
            facing = np.sum(np.cross(b - a, c - a) * (points.mean(axis=0) - (a + b + c) / 3.0))
            flip = facing < 0
        else:
            flip = behind > behind_flipped
        if flip:
            out[piece] = tris[:, ::-1]
    return out


def region_points(scene: dict, per_axis: int = 8) -> np.ndarray:
    """Points spread over the scene's liquid regions (cell centres of a per_axis^3 grid over each region's
    box; those inside a cylinder region's circle)."""
    out = []
    u = (np.arange(per_axis) + 0.5) / per_axis
    for region in scene["liquid"]["regions"]:
        if "box" in region:
            lo, hi = np.array(region["box"]["lo"], float), np.array(region["box"]["hi"], float)
            g = np.stack(np.meshgrid(u, u, u, indexing="ij"), axis=-1).reshape(-1, 3)
            out.append(lo + g * (hi - lo))
        else:
            c = region["cylinder"]
            axis = np.array(c["axis"], float) / np.linalg.norm(c["axis"])
            a = np.cross(axis, [1.0, 0, 0] if abs(axis[0]) < 0.9 else [0, 1.0, 0])
            a /= np.linalg.norm(a)
            b = np.cross(axis, a)
            x, y, z = np.meshgrid(2 * u - 1, 2 * u - 1, u, indexing="ij")
            keep = x ** 2 + y ** 2 <= 1
            out.append(np.array(c["center"], float) + c["radius"] * (x[keep, None] * a + y[keep, None] * b)
                       + c["length"] * z[keep, None] * axis)
    return np.concatenate(out)


def with_dem_walls(scene: dict, groups: list[dict], what: str = "the YADE script has no facets") -> tuple[dict, list]:
    """The scene with a wall per group after its own walls, validated, and the moving ones: (scene wall
    index, name, motion) for each group with a motion (sphdem.coupling.followed_walls.KinematicWalls moves
    them). A group of triangles becomes a mesh wall (a sheet if dem.wall_sheets names it); a plane group
    ({'plane': {'point', 'normal', 'both_sides'}, 'velocity'}) a plane wall, its normal turned towards most
    of the liquid where the DEM's wall acts on both sides. `what` says why there are none, if there are none."""
    if not groups:
        raise SceneError(f"dem.walls_to_liquid is set but {what}")
    liquid_points = region_points(scene)
    raw = {k: v for k, v in scene.items()}
    walls = list(scene["walls"])
    sheets = scene["dem"].get("wall_sheets", {})
    moving = []
    for k, group in enumerate(groups):
        name = group.get("name", f"dem_facets_{k}")
        if "plane" in group:
            point, normal = np.asarray(group["plane"]["point"], float), np.asarray(group["plane"]["normal"], float)
            if group["plane"].get("both_sides") and np.count_nonzero((liquid_points - point) @ normal < 0) > 0.5 * len(liquid_points):
                normal = -normal  # the DEM's wall acts on both sides: the liquid's side is where most of it is
            wall = {"name": group.get("name", f"dem_wall_{k}"), "plane": {"point": point.tolist(), "normal": normal.tolist()}}
            if group.get("velocity") is not None:
                wall["velocity"] = list(group["velocity"])
            walls.append(wall)
            continue
        vertices, triangles = weld(group["corners"])
        if name in sheets:  # a plate's mid-surface: the liquid on both sides, no orientation
            mesh = {"vertices": vertices.tolist(), "triangles": triangles.tolist(), "liquid_side": "both",
                    "thickness": sheets[name]}
        else:  # outside = the side the (oriented) triangles face
            mesh = {"vertices": vertices.tolist(), "triangles": oriented(vertices, triangles, liquid_points).tolist(),
                    "liquid_side": "outside"}
        if group.get("motion") is not None:
            moving.append((len(walls), name, group["motion"]))
        walls.append({"name": name, "mesh": mesh})
    missing = sorted(set(sheets) - {g.get("name") for g in groups})
    if missing:
        raise SceneError(f"scene key 'dem.wall_sheets' names {missing[0]!r}, which the DEM script has no mesh of "
                         f"(its meshes: {', '.join(str(g.get('name')) for g in groups)})")
    raw["walls"] = walls
    return validate(raw), moving
