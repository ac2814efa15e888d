"""Where the solids are generated before they settle (sec 4.1): a loose, jittered lattice filling the
vessel from the floor up, clear of the blades; the half x < axis is species 0, the other half species
1, so the bed starts segregated (Fig 8)."""
from __future__ import annotations

import math

import numpy as np

from sphdem.scene.mixer_geometry import MixerGeometry
from sphdem.scene.values import SceneError


def bed_at_rest(t: float, speeds: np.ndarray, m: dict) -> bool:
    """The fill's rest criterion, for either DEM: after 0.1 s (the solids start at rest and must fall
    first), 99 % of them slower than mixer.fill_rest_speed [m/s]; single rattlers on the surface keep
    v_max up long after the bed itself has stopped moving."""
    return t > 0.1 and float(np.percentile(speeds, 99)) < m["fill_rest_speed"]


def fill_positions(m: dict, geo: MixerGeometry) -> tuple[np.ndarray, np.ndarray]:
    """(centres (N, 3) [m], species (N,) int8) of mixer.solid_count solids, lowest layers first."""
    d = m["solid_diameter"]
    s = m["fill_spacing"] * d
    jitter = m["fill_jitter"] * d
    if jitter > 0.5 * (s - d) * (1 + 1e-12):
        raise SceneError(f"mixer.fill_jitter = {m['fill_jitter']}: must be <= (fill_spacing - 1) / 2 = "
                         f"{0.5 * (m['fill_spacing'] - 1):.3g} so generated solids cannot overlap")
    cx, cy = geo.axis_center
    r_max = geo.vessel_radius - 0.5 * d - jitter - 0.05 * d
    # A half-spacing offset keeps every lattice column off the plane x = cx that splits the species.
    ticks = np.arange(-r_max + 0.5 * s, r_max, s)
    ticks = ticks - ticks.mean()
    gx, gy = np.meshgrid(cx + ticks, cy + ticks, indexing="ij")
    inside = (gx - cx) ** 2 + (gy - cy) ** 2 <= r_max ** 2
    layer = np.column_stack([gx[inside], gy[inside]])
    z_top = geo.floor_z + geo.vessel_height - 0.5 * d - jitter
    z_levels = np.arange(geo.floor_z + 0.5 * d + jitter + 0.05 * d, z_top, s)
    rng = np.random.default_rng(m["seed"])
    clear = 0.5 * d + jitter + 0.05 * d  # from the blade boxes, so no solid starts in contact with a blade
    theta0 = math.radians(m["initial_angle_deg"])
    chosen, need = [], m["solid_count"]
    for z in z_levels:
        pts = np.column_stack([layer, np.full(len(layer), z)])
        if z - clear < geo.blade_top_z + 0.5 * geo.blade_thickness:
            pts = pts[geo.distance_to_blades(pts, theta0) > clear]
        chosen.append(pts)
        need -= len(pts)
        if need <= 0:
            break
    centres = np.concatenate(chosen) if chosen else np.zeros((0, 3))
    if len(centres) < m["solid_count"]:
        raise SceneError(f"mixer.solid_count = {m['solid_count']}: only {len(centres)} solids fit the vessel at "
                         f"mixer.fill_spacing = {m['fill_spacing']} (lower it, or raise mixer.vessel_height)")
    centres = centres[: m["solid_count"]]
    centres = centres + rng.uniform(-jitter, jitter, centres.shape)
    species = (centres[:, 0] >= cx).astype(np.int8)
    return centres, species
