"""The walls a YADE script builds, handed to the liquid (scene key dem.walls_to_liquid; issue 15): once, before
the first exchange, YADE's side (attach.couple) sends its facets grouped by the engine that moves them
(sphdem.yade.attach.facet_groups); this side turns each group into a mesh wall of the scene, turning on the
group's RotationEngine, so the script describes its walls once. The motion of a rigid engine is followed
here from its parameters: no facet state crosses MPI after the start.

YADE facets have no liquid side: each connected piece of a group is oriented so the centre of the first
liquid region lies on its liquid side (a mill's drum and its end caps: inside)."""
from __future__ import annotations

import numpy as np

from sphdem import _core
from sphdem.scene import SceneError, validate

WALLS_TAG = 7171  # sphdem.yade.attach.WALLS_TAG (not imported: attach runs inside YADE only)


def receive_groups() -> list[dict]:
    """The facet groups YADE sends (rank 0 to this rank, once). MPI is already up: the FoamCoupling peer
    initialised it, and mpi4py attaches to it."""
    from mpi4py import MPI
    return MPI.COMM_WORLD.recv(source=0, tag=WALLS_TAG)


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


def oriented(vertices: np.ndarray, triangles: np.ndarray, liquid_point: np.ndarray) -> np.ndarray:
    """The triangles with each connected piece turned so liquid_point is on its liquid side."""
    out = triangles.copy()
    for piece in _pieces(triangles):
        mesh = _core.TriangleMesh(vertices, np.ascontiguousarray(triangles[piece]))
        if mesh.signed_distances(liquid_point[None, :])[0] < 0:
            out[piece] = triangles[piece][:, ::-1]
    return out


def with_dem_walls(scene: dict, groups: list[dict]) -> dict:
    """The scene with a mesh wall per facet group (turning groups with their rotation), validated."""
    if not groups:
        raise SceneError("dem.walls_to_liquid is set but the YADE script has no facets")
    region = scene["liquid"]["regions"][0]
    liquid_point = (0.5 * (np.array(region["box"]["lo"]) + np.array(region["box"]["hi"])) if "box" in region
                    else np.array(region["cylinder"]["center"]) + 0.5 * region["cylinder"]["length"]
                    * np.array(region["cylinder"]["axis"]))
    raw = {k: v for k, v in scene.items()}
    walls = list(scene["walls"])
    for k, group in enumerate(groups):
        vertices, triangles = weld(group["corners"])
        wall = {"name": f"dem_facets_{k}",
                "mesh": {"vertices": vertices.tolist(), "triangles": oriented(vertices, triangles, liquid_point).tolist(),
                         "liquid_side": "outside"}}  # outside = the side the (oriented) triangles face
        motion = group["motion"]
        if motion is not None:
            wall["rotation"] = {"centre": motion["centre"], "axis": motion["axis"], "omega": motion["omega"],
                                "ramp_time": 0.0, "start_time": 0.0, "stop_time": None}
        walls.append(wall)
    raw["walls"] = walls
    return validate(raw)
