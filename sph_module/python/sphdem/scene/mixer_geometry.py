"""Mixer geometry (Table 3) at a given blade angle: a cylindrical vessel with a floor and a lid, and flat
rectangular blades at the bottom. Both the DEM walls (YADE facets) and the liquid's walls (analytic
primitives) come from here, so the two sides see the same blades at the same angle.

Blade k at blade angle theta sits at azimuth phi = theta + 2 pi k / n. In its frame e_r (radial), e_t
(direction of motion for omega > 0), e_z: the plate spans r in [hub, hub + length] and, from its bottom
edge at floor + clearance, a width `height` along the chord c = cos(rake) e_t + sin(rake) e_z. The rake
angle is the angle between the blade face and the direction of motion: 90 deg is a vertical paddle,
135 deg (Table 3) leans the plate back by 45 deg so its front face (normal e_r x c, pointing forward and
up) lifts the material it pushes. Table 3's 192 mm x 45 mm are the plate's sides; its vertical extent is
45 sin(135 deg) = 31.8 mm.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MixerGeometry:
    vessel_radius: float      # [m]
    vessel_height: float      # [m]
    axis_center: tuple        # (x, y) of the vessel axis [m]
    floor_z: float            # [m]
    blade_count: int
    blade_length: float       # radial extent of a plate [m]
    blade_height: float       # plate width along its inclined face [m]
    rake_angle: float         # [rad], in (0, pi)
    blade_thickness: float    # [m] (the liquid's box; YADE facets are zero-thickness plates)
    blade_clearance: float    # gap between the floor and the blades' bottom edge [m]
    hub_radius: float         # [m]

    @classmethod
    def from_scene(cls, mixer: dict) -> "MixerGeometry":
        return cls(0.5 * mixer["vessel_diameter"], mixer["vessel_height"], tuple(mixer["axis_center"]),
                   mixer["floor_z"], mixer["blade_count"], mixer["blade_length"], mixer["blade_height"],
                   math.radians(mixer["blade_rake_angle_deg"]), mixer["blade_thickness"],
                   mixer["blade_clearance"], mixer["hub_radius"])

    @property
    def axis_point(self) -> np.ndarray:
        """Point of the axis on the floor [m]."""
        return np.array([self.axis_center[0], self.axis_center[1], self.floor_z])

    @property
    def tip_radius(self) -> float:
        return self.hub_radius + self.blade_length

    @property
    def blade_top_z(self) -> float:
        return self.floor_z + self.blade_clearance + self.blade_height * math.sin(self.rake_angle)

    def blade_frames(self, theta: float) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Per blade: (centre [m], axes 3x3 with columns e_r, chord, face normal, half extents [m]).
        Written out in scalars. The liquid's blade walls start from it and turn on the blade schedule
        (sphdem.liquid.wall_motion); the DEM sides and the analysis evaluate it at any angle."""
        cr, sr = math.cos(self.rake_angle), math.sin(self.rake_angle)
        half = np.array([0.5 * self.blade_length, 0.5 * self.blade_height, 0.5 * self.blade_thickness])
        ax, ay, az = self.axis_point
        r_mid = self.hub_radius + 0.5 * self.blade_length
        frames = []
        for k in range(self.blade_count):
            phi = theta + 2 * math.pi * k / self.blade_count
            c, s = math.cos(phi), math.sin(phi)
            # e_r = (c, s, 0), e_t = (-s, c, 0), chord = cos(rake) e_t + sin(rake) e_z, normal = e_r x chord
            chord = (-cr * s, cr * c, sr)
            normal = (s * sr, -c * sr, cr)
            h = 0.5 * self.blade_height
            centre = np.array([ax + r_mid * c + h * chord[0], ay + r_mid * s + h * chord[1],
                               az + self.blade_clearance + h * chord[2]])
            axes = np.array([[c, chord[0], normal[0]], [s, chord[1], normal[1]], [0.0, chord[2], normal[2]]])
            frames.append((centre, axes, half.copy()))
        return frames

    def blade_corners(self, theta: float) -> np.ndarray:
        """(blades, 4, 3) corners of each plate's mid-plane [m], in order around the rectangle."""
        out = []
        for centre, axes, half in self.blade_frames(theta):
            a, b = axes[:, 0] * half[0], axes[:, 1] * half[1]
            out.append([centre - a - b, centre + a - b, centre + a + b, centre - a + b])
        return np.array(out)

    def distance_to_blades(self, points: np.ndarray, theta: float, mid_plane: bool = False) -> np.ndarray:
        """Distance of each point to the nearest blade box (< 0 inside) [m]; with mid_plane, to the nearest
        plate's mid-plane rectangle (zero thickness: the DEM's facets or mesh), never negative."""
        points = np.atleast_2d(points)
        best = np.full(len(points), np.inf)
        for centre, axes, half in self.blade_frames(theta):
            if mid_plane:
                half = np.array([half[0], half[1], 0.0])
            q = np.abs((points - centre) @ axes) - half
            outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
            best = np.minimum(best, outside + np.minimum(q.max(axis=1), 0.0))
        return best

    def vessel_corner_excess(self, segments: int) -> float:
        """How far [m] the corners of the DEM's polygonal vessel (vessel_polygon) stand outside the circle."""
        return self.vessel_radius / math.cos(math.pi / segments) - self.vessel_radius

    def vessel_polygon(self, segments: int) -> np.ndarray:
        """(segments, 2) xy vertices of the DEM's polygonal vessel wall [m]: circumscribed about the
        circle, so its faces touch the liquid's exact cylinder and its corners stand at most
        R (1/cos(pi/n) - 1) outside it."""
        r = self.vessel_radius / math.cos(math.pi / segments)
        ang = 2 * math.pi * (np.arange(segments) + 0.5) / segments
        return np.column_stack([self.axis_center[0] + r * np.cos(ang), self.axis_center[1] + r * np.sin(ang)])

    def liquid_walls(self) -> list[dict]:
        """The vessel, floor and lid as scene walls for the liquid (blades move: see fluid_side)."""
        cx, cy = self.axis_center
        return [
            {"name": "vessel", "cylinder": {"center": [cx, cy, self.floor_z], "axis": [0, 0, 1],
                                            "radius": self.vessel_radius}},
            {"name": "floor", "plane": {"point": [cx, cy, self.floor_z], "normal": [0, 0, 1]}},
            {"name": "lid", "plane": {"point": [cx, cy, self.floor_z + self.vessel_height], "normal": [0, 0, -1]}},
        ]
