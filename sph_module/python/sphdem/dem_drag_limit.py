"""The DEM's side of the SPH-DEM drag: how far a DEM step may go with the liquid's drag on a sphere.

The liquid can take its drag implicitly (liquid.viscosity_solver = implicit), but YADE and LIGGGHTS add the
drag force K (u - U) to a sphere of mass m as an explicit force: over a step dt the sphere's velocity
relative to the liquid is multiplied by 1 - K dt / m. Beyond K dt / m = 1 it overshoots the liquid's
velocity each step; beyond 2 it grows (tests/test_dem_drag_limit.py: 1.9 decays, 2.1 grows). High
viscosity, lambda of eq 19 in a dense bed, and light spheres reach it. K comes from the coupling
(SphDemCoupling.sphere_drag_coefficients), m from the scene's solid density [kg/m^3] and the radius.
"""
from __future__ import annotations

import math

import numpy as np

OVERSHOOT = 1.0  # K dt / m above which the explicit drag overshoots (warned once)
STABLE = 2.0     # K dt / m above which it is unstable (the run stops)


def ratio(drag: np.ndarray, radius: np.ndarray, solid_density: float, dem_dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(K dt / m per sphere, m [kg]) for drag coefficients K [kg/s] and radii [m]."""
    mass = solid_density * (4.0 / 3.0) * math.pi * np.asarray(radius, dtype=float) ** 3
    return np.asarray(drag, dtype=float) * dem_dt / mass, mass


def overshoot_message(r: float, drag: float, mass: float) -> str:
    return (f"K dt / m = {r:.3g} > {OVERSHOOT:g} for a sphere: the DEM's explicit drag overshoots the liquid's "
            f"velocity each step (stable up to {STABLE:g}; dem.dt below m / K = {mass / drag:.3g} s avoids it)")


def limit_message(t: float, index: int, x, drag: float, mass: float, r: float, dem_dt: float) -> str:
    return (f"DEM drag limit broken at t = {t:.6g} s: sphere {index} at ({x[0]:.4g}, {x[1]:.4g}, {x[2]:.4g}) m has "
            f"drag coefficient K = {drag:.4g} kg/s and mass m = {mass:.4g} kg, so K dt / m = {r:.3g} with dem.dt = "
            f"{dem_dt:.4g} s, above {STABLE:g}, the stability limit of the DEM's explicit integration of the drag; "
            f"set dem.dt below {STABLE:g} m / K = {STABLE * mass / drag:.4g} s")
