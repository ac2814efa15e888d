"""ParaView-ready views of an HDF5 result: XDMF text files that point into the .h5 (no data copied).

For RESULT.h5 this writes, beside it, whichever of these the file has data for:
  RESULT.liquid.xdmf   the liquid snapshots (/snapshots) as a time series of points with id, velocity [m/s],
                       density [kg/m^3], pressure [Pa]
  RESULT.walls.xdmf    the dummy wall particles at t = 0 (/boundary/position); moving walls (the mixer's
                       blades) are drawn at their start pose
  RESULT.mixer_solids.xdmf  the mixer frames (/mixer) of the solids: radius [m], species and, when
                       recorded, velocity [m/s]
  RESULT.mixer_liquid.xdmf  the same frames of the liquid particles, with velocity [m/s] when recorded
  RESULT.spheres.xdmf  a coupled run's tracked spheres (/coupled) at every series sample, with velocity
                       [m/s] and the liquid's force [N]
Open any of them in ParaView ("XDMF Reader" or "Xdmf3 Reader"); every point set carries a Polyvertex
topology, so "Point Gaussian" or a glyph filter draws them. The XDMF stores the .h5's name relative to
itself, so the pair can be moved together. Written at the end of every run; `sphdem xdmf RESULT.h5`
writes them for an older result.
"""
from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import h5py
import numpy as np

_NUMBER_TYPE = {"f": "Float", "i": "Int", "u": "UInt"}


def _number_type(dataset: h5py.Dataset) -> tuple[str, int]:
    kind = _NUMBER_TYPE[dataset.dtype.kind]
    if dataset.dtype.itemsize == 1:  # XDMF spells 8-bit integers Char / UChar
        kind = "Char" if kind == "Int" else "UChar"
    return kind, dataset.dtype.itemsize


def _data_item(h5_name: str, dataset: h5py.Dataset) -> str:
    """A DataItem that reads one whole dataset of the .h5."""
    dims = " ".join(str(d) for d in dataset.shape)
    kind, precision = _number_type(dataset)
    return (f'<DataItem Dimensions="{dims}" NumberType="{kind}" Precision="{precision}" '
            f'Format="HDF">{h5_name}:{dataset.name}</DataItem>')


def _attribute(name: str, item: str, components: int) -> str:
    kind = {1: "Scalar", 3: "Vector"}[components]
    return f'<Attribute Name={quoteattr(name)} AttributeType="{kind}" Center="Node">{item}</Attribute>'


VIEWS = "/xdmf"  # what the views read besides the result's own datasets (rebuilt by every write_xdmf)


class _Heavy:
    """The datasets a view reads. Each frame of a (frames, n, 3) dataset is an HDF5 virtual dataset that maps
    that slab of the original (no data copied): ParaView 5.11's Xdmf3 reader drops a grid whose geometry is
    an XDMF hyperslab, but reads virtual datasets like any other. Cells are 0 .. n-1, one vertex each
    (without a cell list ParaView's readers make points but no cells and draw nothing)."""

    def __init__(self, f: h5py.File, h5_name: str):
        self.h5 = h5_name
        if VIEWS in f:
            del f[VIEWS]
        self.views = f.create_group(VIEWS)

    def whole(self, dataset: h5py.Dataset) -> str:
        return _data_item(self.h5, dataset)

    def frame(self, dataset: h5py.Dataset, k: int) -> str:
        name = f"frames{dataset.name.replace('/', '_')}/{k:06d}"
        if name not in self.views:
            layout = h5py.VirtualLayout(shape=dataset.shape[1:], dtype=dataset.dtype)
            layout[...] = h5py.VirtualSource(".", dataset.name, shape=dataset.shape, dtype=dataset.dtype)[k]
            self.views.create_virtual_dataset(name, layout)
        return self.whole(self.views[name])

    def cells(self, n: int) -> str:
        name = f"vertices/{n}"
        if name not in self.views:
            self.views.create_dataset(name, data=np.arange(n, dtype=np.int32))
        return self.whole(self.views[name])

    def points(self, name: str, n: int, geometry_item: str, attributes: list[str], time: float | None = None) -> str:
        """One Uniform grid of n points, each its own vertex cell."""
        t = f'<Time Value="{time!r}"/>' if time is not None else ""
        return (f'<Grid Name={quoteattr(name)} GridType="Uniform">{t}'
                f'<Topology TopologyType="Polyvertex" NumberOfElements="{n}" NodesPerElement="1">{self.cells(n)}'
                f'</Topology><Geometry GeometryType="XYZ">{geometry_item}</Geometry>{"".join(attributes)}</Grid>')


def _document(grids: list[str], time_series: bool, name: str) -> str:
    body = "\n".join(grids)
    if time_series:
        body = f'<Grid Name={quoteattr(name)} GridType="Collection" CollectionType="Temporal">\n{body}\n</Grid>'
    return ('<?xml version="1.0" ?>\n<Xdmf Version="3.0">\n'
            f'<Domain>\n{body}\n</Domain>\n</Xdmf>\n')


def _liquid(f: h5py.File, io: _Heavy) -> str | None:
    snaps = f.get("snapshots")
    if snaps is None or len(snaps) == 0:
        return None
    grids = []
    for key in sorted(snaps):
        g = snaps[key]
        attrs = [_attribute(k, io.whole(g[k]), 3 if g[k].ndim == 2 else 1)
                 for k in ("id", "velocity", "density", "pressure") if k in g]
        grids.append(io.points(f"liquid {key}", g["position"].shape[0], io.whole(g["position"]), attrs,
                               float(g.attrs["time"])))
    return _document(grids, True, "liquid")


def _walls(f: h5py.File, io: _Heavy) -> str | None:
    b = f.get("boundary/position")
    if b is None or b.shape[0] == 0:
        return None
    return _document([io.points("walls", b.shape[0], io.whole(b), [])], False, "walls")


def _mixer_frames(f: h5py.File, io: _Heavy, solids: bool) -> str | None:
    """The mixer frames of the solids or of the liquid: two files, since ParaView 5.11's Xdmf3 reader merges
    the grids of a spatial collection into one piece, and solids and liquid carry different arrays."""
    m = f.get("mixer")
    if m is None or m["time"].shape[0] == 0:
        return None
    kind = "solid" if solids else "liquid"
    n = m[f"{kind}_position"].shape[1]
    if n == 0:
        return None
    grids = []
    for k, t in enumerate(m["time"][()]):
        attrs = ([_attribute("radius", io.whole(m["solid_radius"]), 1),
                  _attribute("species", io.whole(m["solid_species"]), 1)] if solids else [])
        if f"{kind}_velocity" in m:
            attrs.append(_attribute("velocity", io.frame(m[f"{kind}_velocity"], k), 3))
        grids.append(io.points(f"{kind} frame {k}", n, io.frame(m[f"{kind}_position"], k), attrs, float(t)))
    return _document(grids, True, f"mixer {kind}")


def _spheres(f: h5py.File, io: _Heavy) -> str | None:
    c = f.get("coupled")
    if c is None or c["time"].shape[0] == 0 or c["sphere_position"].shape[1] == 0:
        return None
    n = c["sphere_position"].shape[1]
    grids = []
    for k, t in enumerate(c["time"][()]):
        attrs = [_attribute(label, io.frame(c[name], k), 3)
                 for name, label in (("sphere_velocity", "velocity"), ("sphere_force", "liquid_force"))]
        grids.append(io.points(f"spheres {k}", n, io.frame(c["sphere_position"], k), attrs, float(t)))
    return _document(grids, True, "spheres")


def write_xdmf(h5_path) -> list[Path]:
    """Writes the XDMF views of one HDF5 result beside it (see the module docstring) and what they read
    into its /xdmf group (cell lists, virtual datasets of single frames); returns the views' paths."""
    h5_path = Path(h5_path)
    written = []
    with h5py.File(h5_path, "a") as f:
        io = _Heavy(f, h5_path.name)
        for suffix, build in (("liquid", _liquid), ("walls", _walls),
                              ("mixer_solids", lambda f, io: _mixer_frames(f, io, True)),
                              ("mixer_liquid", lambda f, io: _mixer_frames(f, io, False)), ("spheres", _spheres)):
            text = build(f, io)
            target = h5_path.with_name(f"{h5_path.stem}.{suffix}.xdmf")
            if text is None:
                target.unlink(missing_ok=True)  # a rerun with less output leaves no stale view
                continue
            target.write_text(text)
            written.append(target)
    return written
