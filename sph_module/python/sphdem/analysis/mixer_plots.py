"""Plots of a high-shear mixer result (paper section 4: Figs 9-17) from the ``/mixer`` group of an HDF5 file.

Layout read here (SI units):
  attrs    vessel_radius [m], vessel_height [m], axis_center [x, y] [m], floor_z [m], solid_diameter [m],
           rve_size [ax, ay, az] [m], liquid_particle_volume [m^3] (mass / rest density of one liquid particle)
  datasets time (F,) [s]; solid_position (F, N, 3) [m]; solid_species (N,) 0/1; solid_radius (N,) [m];
           liquid_position (F, L, 3) [m] (L may be 0); blade_angle (F,) [rad];
           optional mixing_index (F,), lacey_index (F,) (computed with sphdem.analysis.mixing if absent)

CLI: ``python3 -m sphdem.analysis.mixer_plots RESULT.h5 [--out-dir DIR]``.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import h5py
import numpy as np

from sphdem.analysis.mixing import index_series

GROUP = "mixer"
SOLID_COLORS = ("#f28c28", "#d2b48c")  # orange / tan, the paper's two solid colours
LIQUID_COLOR = "#1f5fbf"
TYPE_LABELS = ("solid, species 0", "solid, species 1", "liquid")
TYPE_COLORS = (*SOLID_COLORS, LIQUID_COLOR)
DPI = 110


# ---------------------------------------------------------------- reading

def _group(f: h5py.File, path) -> h5py.Group:
    if GROUP not in f:
        raise ValueError(f"{path}: no /{GROUP} group (not a mixer result file)")
    return f[GROUP]


def _frame_index(g: h5py.Group, frame: int) -> int:
    """Python-style frame index (negative counts from the end) checked against the number of frames."""
    count = len(g["time"])
    if not -count <= frame < count:
        raise IndexError(f"frame {frame} out of range for {count} frames")
    return frame % count


def _liquid(g: h5py.Group, i: int) -> np.ndarray:
    if "liquid_position" not in g or g["liquid_position"].shape[1] == 0:
        return np.zeros((0, 3))
    return g["liquid_position"][i].astype(float)


def read_frame(h5_path, frame: int = -1) -> dict:
    """One frame: attrs, time [s], solid positions/species/radii, liquid positions [m]."""
    with h5py.File(h5_path, "r") as f:
        g = _group(f, h5_path)
        i = _frame_index(g, frame)
        out = {k: (np.asarray(v) if np.ndim(v) else float(v)) for k, v in g.attrs.items()}
        out.update(time=float(g["time"][i]), solid_position=g["solid_position"][i].astype(float),
                   solid_species=g["solid_species"][()].astype(int), solid_radius=g["solid_radius"][()].astype(float),
                   liquid_position=_liquid(g, i))
    return out


def mixing_series(h5_path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time [s], xi, Lacey) per frame: the values written during the run, else computed from the solids
    with the run's RVE on a grid fixed to the vessel (corner at the axis minus the radius, on the floor),
    so every frame is binned the same way."""
    with h5py.File(h5_path, "r") as f:
        g = _group(f, h5_path)
        t = g["time"][()]
        xi = g["mixing_index"][()] if "mixing_index" in g else None
        lacey = g["lacey_index"][()] if "lacey_index" in g else None
        if xi is None or lacey is None:
            a = g.attrs
            origin = (a["axis_center"][0] - a["vessel_radius"], a["axis_center"][1] - a["vessel_radius"], a["floor_z"])
            xi_c, lacey_c = index_series(g["solid_position"][()].astype(float), g["solid_species"][()],
                                         a["rve_size"], origin=origin)
            xi = xi_c if xi is None else xi
            lacey = lacey_c if lacey is None else lacey
    return t, np.asarray(xi, float), np.asarray(lacey, float)


# ---------------------------------------------------------------- the numbers behind Figs 10 and 11

def height_edges(z_all: np.ndarray, floor_z: float, bin_width: float) -> np.ndarray:
    """Bin edges [m] of width bin_width from the floor (or the lowest particle) to above the highest one."""
    lo = min(floor_z, float(z_all.min())) if len(z_all) else floor_z
    hi = float(z_all.max()) if len(z_all) else lo + bin_width
    count = int(math.floor((hi - lo) / bin_width)) + 1  # the top particle falls inside the last bin
    return lo + bin_width * np.arange(count + 1)


def height_distribution(z: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Fig 10: fraction of one type's particles (centres z [m]) in each height bin; sums to 1 over the
    particles inside the edges (all zeros if the type has none there)."""
    counts = np.histogram(np.asarray(z, float), bins=edges)[0].astype(float)
    total = counts.sum()
    return counts / total if total else counts


def volume_fraction_by_height(z_by_type: Sequence[np.ndarray], volume_by_type: Sequence, edges: np.ndarray) -> np.ndarray:
    """Fig 11: (T, B) volume fraction of each type in each height bin; each occupied bin sums to 1,
    empty bins are NaN. A particle's whole volume [m^3] (scalar per type or one per particle) goes to
    the bin holding its centre; with bins >= 2 diameters the cut spheres average out."""
    vol = np.zeros((len(z_by_type), len(edges) - 1))
    for t, (z, v) in enumerate(zip(z_by_type, volume_by_type)):
        z = np.asarray(z, float)
        vol[t] = np.histogram(z, bins=edges, weights=np.broadcast_to(np.asarray(v, float), z.shape))[0]
    total = vol.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, vol / total, np.nan)


def _types(d: dict):
    """(z [m], volume per particle [m^3]) for species 0, species 1, liquid."""
    zs, sp, r = d["solid_position"][:, 2], d["solid_species"], d["solid_radius"]
    solid_volume = 4 / 3 * math.pi * r ** 3
    return ([zs[sp == 0], zs[sp == 1], d["liquid_position"][:, 2]],
            [solid_volume[sp == 0], solid_volume[sp == 1], d["liquid_particle_volume"]])


def _edges_for(d: dict, z_by_type, bins) -> np.ndarray:
    """bins: None (width 2 solid diameters), an int (equal bins floor..top) or explicit edges [m]."""
    z_all = np.concatenate(z_by_type)
    if bins is None:
        return height_edges(z_all, d["floor_z"], 2 * d["solid_diameter"])
    if np.ndim(bins) == 0:  # np.histogram closes the last bin, so the top particle is counted
        return np.linspace(min(d["floor_z"], z_all.min()), z_all.max(), int(bins) + 1)
    return np.asarray(bins, float)


def _height_profile(h5_path, frame: int, bins):
    """One frame binned by height: (frame dict, z per type, volume per type, bin edges, bin centres above
    the floor) [m, m^3]."""
    d = read_frame(h5_path, frame)
    z_by_type, vol_by_type = _types(d)
    edges = _edges_for(d, z_by_type, bins)
    return d, z_by_type, vol_by_type, edges, 0.5 * (edges[1:] + edges[:-1]) - d["floor_z"]


# ---------------------------------------------------------------- plots

def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, out_png, rect=(0, 0, 1, 1)) -> Path:
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout(rect=rect)
    fig.savefig(out_png, dpi=DPI)
    _pyplot().close(fig)
    return out_png


def plot_mixing_index(h5_path, out_png) -> Path:
    """xi(t) and Lacey M(t), the paper's Figs 13/15/17 (xi: 1 segregated, 0 mixed)."""
    plt = _pyplot()
    t, xi, lacey = mixing_series(h5_path)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6, 5.5), sharex=True)
    ax1.plot(t, xi, "-o", ms=3, color="C0", label=r"local-average index $\xi$ (eq 25)")
    ax1.set_ylabel(r"mixing index $\xi$ [-]")
    ax1.set_ylim(min(-0.05, np.nanmin(xi) - 0.05), max(1.05, np.nanmax(xi) + 0.05))
    ax2.plot(t, lacey, "-s", ms=3, color="C1", label="Lacey index M")
    ax2.set_ylabel("Lacey index M [-]")
    ax2.set_ylim(min(-0.05, np.nanmin(lacey) - 0.05), max(1.05, np.nanmax(lacey) + 0.05))
    ax2.set_xlabel("time t [s]")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    ax1.set_title(f"Mixing index: {Path(h5_path).stem}")
    return _save(fig, out_png)


def plot_liquid_distribution_by_height(h5_path, out_png, frame: int = -1, bins=None) -> Path:
    """Paper Fig 10: per type, the fraction of its particles in each height bin (each type sums to 1)."""
    plt = _pyplot()
    d, z_by_type, _, edges, centres = _height_profile(h5_path, frame, bins)
    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    for z, label, color, marker in zip(z_by_type, TYPE_LABELS, TYPE_COLORS, "os^"):
        if len(z):
            ax.plot(height_distribution(z, edges), centres, "-" + marker, color=color, label=f"{label} ({len(z)})")
    ax.set_xlabel("fraction of the type's particles in the height bin [-]")
    ax.set_ylabel("height above floor [m]")
    ax.set_xlim(left=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"Distribution over height, t = {d['time']:.2f} s")
    return _save(fig, out_png)


def plot_volume_fraction_by_height(h5_path, out_png, frame: int = -1, bins=None) -> Path:
    """Paper Fig 11: volume fraction of species 0, species 1 and liquid in each height bin (stacked)."""
    plt = _pyplot()
    d, z_by_type, vol_by_type, edges, centres = _height_profile(h5_path, frame, bins)
    frac = np.nan_to_num(volume_fraction_by_height(z_by_type, vol_by_type, edges))
    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    left = np.zeros(len(centres))
    for row, label, color in zip(frac, TYPE_LABELS, TYPE_COLORS):
        ax.barh(centres, row, height=0.9 * np.diff(edges), left=left, color=color, edgecolor="k", lw=0.3, label=label)
        left += row
    ax.set_xlabel("volume fraction in the height bin [-]")
    ax.set_ylabel("height above floor [m]")
    ax.set_xlim(0, 1)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(f"Volume fraction over height, t = {d['time']:.2f} s")
    return _save(fig, out_png)


def _top_panel(ax, d: dict, xyz: np.ndarray, colors, title: str, marker_pt: float) -> None:
    """Particles seen from above: drawn from low to high so the top layer stays visible."""
    cx, cy = d["axis_center"][:2]
    order = np.argsort(xyz[:, 2])
    if len(xyz):
        c = colors if isinstance(colors, str) else np.asarray(colors)[order]
        ax.scatter(xyz[order, 0], xyz[order, 1], s=marker_pt ** 2, c=c, edgecolors="none")
    else:
        ax.text(cx, cy, "no liquid particles", ha="center", va="center")
    ax.add_patch(_pyplot().Circle((cx, cy), d["vessel_radius"], fill=False, color="k", lw=1))
    pad = 1.05 * d["vessel_radius"]
    ax.set_xlim(cx - pad, cx + pad)
    ax.set_ylim(cy - pad, cy + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title, fontsize=10)


def plot_top_view(h5_path, out_png, frames: Iterable[int] = (0, -1)) -> Path:
    """Paper Figs 9/14/16: per frame, solids from above coloured by species, and the liquid from above."""
    plt = _pyplot()
    frames = list(frames)
    panel_in = 3.6
    fig, axes = plt.subplots(len(frames), 2, figsize=(2 * panel_in, panel_in * len(frames)), squeeze=False)
    for row, frame in zip(axes, frames):
        d = read_frame(h5_path, frame)
        # Marker about one particle diameter: the axes span 2.1 R over ~0.65 of the panel width [pt].
        marker_pt = max(1.0, d["solid_diameter"] / (2.1 * d["vessel_radius"]) * 0.65 * panel_in * 72)
        colors = np.where(d["solid_species"] == 0, SOLID_COLORS[0], SOLID_COLORS[1])
        _top_panel(row[0], d, d["solid_position"], colors, f"solids, t = {d['time']:.2f} s", marker_pt)
        _top_panel(row[1], d, d["liquid_position"], LIQUID_COLOR, f"liquid, t = {d['time']:.2f} s", marker_pt)
    handles = [plt.Line2D([], [], ls="", marker="o", color=c, label=l) for c, l in zip(TYPE_COLORS, TYPE_LABELS)]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8)
    return _save(fig, out_png, rect=(0, 0.04, 1, 1))


def _cases(h5_paths_with_labels) -> list[tuple[Path, str]]:
    """A mapping label -> path, or a sequence of (path, label) pairs."""
    if isinstance(h5_paths_with_labels, Mapping):
        return [(Path(p), str(label)) for label, p in h5_paths_with_labels.items()]
    return [(Path(p), str(label)) for p, label in h5_paths_with_labels]


def plot_study(h5_paths_with_labels, out_png, title: str) -> Path:
    """Comparison of xi(t) across the cases of a parametric study (paper Figs 13, 15, 17).
    h5_paths_with_labels: sequence of (path, label) pairs, or a mapping label -> path."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    for path, label in _cases(h5_paths_with_labels):
        t, xi, _ = mixing_series(path)
        ax.plot(t, xi, "-", label=label)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(r"mixing index $\xi$ [-] (1 segregated, 0 mixed)")
    ax.set_ylim(-0.05, 1.05)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    return _save(fig, out_png)


def make_all(h5_path, out_dir) -> list[Path]:
    """Mixing index, height distribution (Fig 10), volume fraction (Fig 11) and top view (Fig 9) PNGs."""
    out_dir = Path(out_dir)
    return [plot_mixing_index(h5_path, out_dir / "mixing_index.png"),
            plot_liquid_distribution_by_height(h5_path, out_dir / "height_distribution.png"),
            plot_volume_fraction_by_height(h5_path, out_dir / "volume_fraction.png"),
            plot_top_view(h5_path, out_dir / "top_view.png")]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python3 -m sphdem.analysis.mixer_plots", description=__doc__.split("\n")[0])
    ap.add_argument("result", type=Path, help="mixer result HDF5 file (with a /mixer group)")
    ap.add_argument("--out-dir", type=Path, help="output directory (default: <stem>_plots/ next to the file)")
    args = ap.parse_args(argv)
    if not args.result.is_file():
        raise SystemExit(f"{args.result}: no such file")
    try:
        with h5py.File(args.result, "r") as f:
            _group(f, args.result)
    except OSError as e:
        raise SystemExit(f"{args.result}: not an HDF5 file ({e})")
    except ValueError as e:
        raise SystemExit(str(e))
    out_dir = args.out_dir or args.result.with_name(f"{args.result.stem}_plots")
    for p in make_all(args.result, out_dir):
        print(p)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
