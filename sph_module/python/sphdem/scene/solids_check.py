"""Checks of a scene's solid spheres before any DEM or liquid step: every centre and radius finite, every
sphere inside the domain and on the open side of every wall, and no two spheres overlapping more than
START_OVERLAP_LIMIT. A DEM contact pushes an overlap apart with its spring: an overlap far above the one
the contact was designed for stores that much more elastic energy and launches the spheres on the first
step, so a scene with one is refused by name rather than run."""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from sphdem.scene import SceneError
from sphdem.scene.wall_distance import signed_distances

# Overlap allowed at the start, as a fraction of the smaller diameter: the overlap the mixer's contact is
# designed for at its fastest impact (1 %, sphdem/scene/mixer_contact.py). Settled beds start far below it
# (0.02-0.04 % measured on the default and the paper-size fills).
START_OVERLAP_LIMIT = 0.01


def start_overlap_limit(scene: dict) -> float:
    """START_OVERLAP_LIMIT, or the overlap a mixer scene's contact is designed for when that is larger
    (dem.contact.max_overlap: a softer contact, e.g. 10 % of d, settles its bed 3 % into the floor)."""
    designed = (scene.get("dem") or {}).get("contact", {}).get("max_overlap") if scene.get("mixer") else None
    return max(START_OVERLAP_LIMIT, float(designed)) if designed else START_OVERLAP_LIMIT


def _polygon_allowance(scene: dict) -> np.ndarray:
    """How far [m] a solid may lie past each wall besides the start-overlap limit: a mixer's DEM vessel is
    a polygon circumscribed about the liquid's cylinder (sphdem.scene.mixer_geometry.vessel_polygon), so a
    solid resting in one of its corners stands up to R (1/cos(pi/n) - 1) past the cylinder (0.24 mm for
    the default 64 facets: 1.2 % of a 20 mm solid), and the fill puts some there."""
    allowance = np.zeros(len(scene["walls"]))
    m = scene.get("mixer")
    if m:
        from sphdem.scene.mixer_geometry import MixerGeometry
        excess = MixerGeometry.from_scene(m).vessel_corner_excess(int(m["vessel_segments"]))
        for k, w in enumerate(scene["walls"]):
            if w.get("name") == "vessel" and "cylinder" in w:
                allowance[k] = excess
    return allowance


def _labeller(scene: dict):
    """Names sphere k of solids.sphere_list's order by the scene key it came from."""
    sol = scene["solids"]
    n_packed = 0
    if sol["packing_file"]:
        with np.load(sol["packing_file"]) as bed:
            n_packed = len(bed["radii"])
    n_listed = len(sol["spheres"])

    def label(k: int) -> str:
        if k < n_packed:
            return f"solids.packing_file sphere {k}"
        if k < n_packed + n_listed:
            return f"solids.spheres[{k - n_packed}]"
        return f"solids.lattices sphere {k - n_packed - n_listed}"
    return label


def check_solids(scene: dict, centres: np.ndarray, radii: np.ndarray) -> None:
    """Raises SceneError naming the first sphere (scene key) that breaks a rule, and the rule."""
    if len(radii) == 0:
        return
    limit = start_overlap_limit(scene)

    def label(k: int) -> str:  # read the packing file's size only when a sphere must be named
        return _labeller(scene)(k)
    bad = np.flatnonzero(~(np.all(np.isfinite(centres), axis=1) & np.isfinite(radii) & (radii > 0)))
    if len(bad):
        k = int(bad[0])
        raise SceneError(f"{label(k)}: centre {centres[k].tolist()} m, radius {radii[k]} m: must be finite, "
                         "radius > 0")
    lo, hi = np.array(scene["domain"]["lo"]), np.array(scene["domain"]["hi"])
    periodic = np.array(scene["domain"]["periodic"], bool)
    outside = np.any(((centres < lo) | (centres > hi)) & ~periodic, axis=1)
    if outside.any():
        k = int(np.flatnonzero(outside)[0])
        raise SceneError(f"{label(k)}: centre {centres[k].tolist()} m is outside the domain "
                         f"{lo.tolist()} .. {hi.tolist()} m")
    if scene["walls"]:
        # Distance of each centre from each wall, > 0 on the liquid's (open) side; a sphere may touch a wall
        # (distance R) and press into it by at most the start-overlap limit.
        # A sheet (a DEM's blade as its mid-plane, the liquid's plate with a thickness) is where the DEM's
        # contact puts it: the spheres touch its mid-surface.
        mid_surface = np.array([0.5 * w["mesh"]["thickness"] if "mesh" in w and w["mesh"]["liquid_side"] == "both"
                                else 0.0 for w in scene["walls"]])
        allowance = _polygon_allowance(scene)
        gap = signed_distances(centres, scene["walls"]) + mid_surface + allowance - radii[:, None] * (1 - 2 * limit)
        k, w = np.unravel_index(np.argmin(gap), gap.shape)
        if gap[k, w] < 0:
            d = gap[k, w] + radii[k] * (1 - 2 * limit) - allowance[w]  # from the wall (a sheet's mid-surface)
            name = scene["walls"][w].get("name", f"walls[{w}]")
            where = "behind" if d < 0 else "into"
            raise SceneError(f"{label(int(k))} (radius {radii[k]} m) reaches {where} wall '{name}': its centre is "
                             f"{d:.4g} m from it; at most {limit:g} of its diameter may overlap a wall"
                             + (f" (and {1e3 * allowance[w]:.3g} mm more for the DEM's polygonal vessel)"
                                if allowance[w] > 0 else ""))
    tree = cKDTree(centres)
    pairs = tree.query_pairs(2 * float(radii.max()), output_type="ndarray")
    if len(pairs):
        i, j = pairs[:, 0], pairs[:, 1]
        overlap = (radii[i] + radii[j] - np.linalg.norm(centres[i] - centres[j], axis=1)) / (2 * np.minimum(radii[i], radii[j]))
        worst = int(np.argmax(overlap))
        if overlap[worst] > limit:
            a, b = sorted((int(i[worst]), int(j[worst])))
            raise SceneError(f"{label(a)} and {label(b)} overlap by {overlap[worst]:.3g} of the smaller diameter "
                             f"(at most {limit:g} at the start: the contact would launch them)")
