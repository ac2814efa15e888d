"""Triangle meshes of mesh walls: read from an STL file (ASCII or binary) or given inline, welded into shared
vertices (an STL file repeats each vertex in every facet; the sign of a distance needs the shared edges),
scaled, moved and oriented so the triangles face the liquid, and built once into the engine's
TriangleMesh (cached: the fill, the checks and the engine configuration ask for the same mesh)."""
from __future__ import annotations

import functools
import struct
from pathlib import Path

import numpy as np

from sphdem import _core
from sphdem.scene.values import SceneError


def read_stl(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (n, 3), triangles (m, 3)) of an STL file, vertices welded where they coincide exactly; the
    facets keep the file's vertex order (counter-clockwise seen from outside, by the STL convention)."""
    data = Path(path).read_bytes()
    corners = _binary_corners(data)
    if corners is None:
        corners = _ascii_corners(data.decode("ascii", errors="replace"), path)
    if len(corners) == 0:
        raise SceneError(f"STL file {path}: no facets")
    vertices, index = np.unique(corners.reshape(-1, 3), axis=0, return_inverse=True)
    return vertices, index.reshape(-1, 3).astype(np.int32)


def write_ascii_stl(path: Path, corners, name: str = "mesh") -> None:
    """An ASCII STL file of the facets `corners` ((m, 3, 3) [m], vertex order kept), 17 significant digits
    (read_stl reads back the same doubles); the normals are left 0 (readers take the vertex order)."""
    lines = [f"solid {name}"]
    for tri in np.asarray(corners, float):
        lines += ["facet normal 0 0 0", " outer loop"] + [f"  vertex {x:.17g} {y:.17g} {z:.17g}" for x, y, z in tri]
        lines += [" endloop", "endfacet"]
    lines.append(f"endsolid {name}")
    Path(path).write_text("\n".join(lines) + "\n")


def _binary_corners(data: bytes) -> np.ndarray | None:
    # 80-byte header, uint32 facet count, then 50 bytes per facet (normal, 3 corners as float32, 2 spare).
    if len(data) < 84:
        return None
    (count,) = struct.unpack_from("<I", data, 80)
    if len(data) != 84 + 50 * count:
        return None  # not a binary STL (an ASCII one starts 'solid' and has no such length)
    records = np.frombuffer(data, dtype=np.dtype([("normal", "<f4", 3), ("corners", "<f4", (3, 3)), ("spare", "<u2")]),
                            count=count, offset=84)
    return records["corners"].astype(float)


def _ascii_corners(text: str, path) -> np.ndarray:
    values = [line.split()[1:4] for line in text.splitlines() if line.strip().startswith("vertex")]
    try:
        corners = np.array(values, dtype=float)
    except ValueError:
        raise SceneError(f"STL file {path}: a 'vertex' line without three numbers") from None
    if len(corners) % 3 != 0:
        raise SceneError(f"STL file {path}: {len(corners)} vertices, not three per facet")
    return corners.reshape(-1, 3, 3)


def mesh_arrays(spec: dict) -> tuple[np.ndarray, np.ndarray]:
    """The validated mesh spec's vertices [m] and triangles, facing the liquid."""
    if spec.get("stl"):
        vertices, triangles = read_stl(Path(spec["stl"]))  # once per mesh: engine_mesh caches what it builds
    else:
        vertices, triangles = np.asarray(spec["vertices"], float), np.asarray(spec["triangles"], np.int32)
    vertices = vertices * spec["scale"] + np.asarray(spec["offset"], float)
    # The triangles face the side their vertices run counter-clockwise around: outside a closed STL body.
    # A liquid inside it needs them turned round.
    if spec["liquid_side"] == "inside":
        triangles = triangles[:, ::-1]
    return vertices, np.ascontiguousarray(triangles)


def engine_mesh(spec: dict, where: str = "walls[].mesh") -> _core.TriangleMesh:
    """The engine's TriangleMesh of a validated mesh spec; the mesh's own errors name the scene key."""
    stl = spec.get("stl")
    key = (stl, Path(stl).stat().st_mtime_ns if stl else 0, _frozen(spec.get("vertices")),
           _frozen(spec.get("triangles")), spec["scale"], tuple(spec["offset"]), spec["liquid_side"],
           spec.get("thickness", 0.0))
    try:
        return _engine_mesh_cached(key)
    except _core.ParameterError as err:
        if isinstance(err, SceneError):
            raise
        raise SceneError(f"scene key '{where}': {err}") from None


def _frozen(value):
    return None if value is None else tuple(tuple(row) for row in value)


@functools.lru_cache(maxsize=8)
def _engine_mesh_cached(key: tuple) -> _core.TriangleMesh:
    # The key holds the whole spec (and the STL file's modification time), so the spec is rebuilt from it.
    stl, _, vertices, triangles, scale, offset, liquid_side, thickness = key
    spec = {"stl": stl, "vertices": vertices, "triangles": triangles, "scale": scale, "offset": offset,
            "liquid_side": liquid_side}
    return _core.TriangleMesh(*mesh_arrays(spec), sheet_thickness=thickness if liquid_side == "both" else 0.0)
