"""Analytic reference solutions used by the verification cases."""
from __future__ import annotations

import math

import numpy as np


def poiseuille_startup(z: np.ndarray, t: float, body_force: float, nu: float, gap: float, terms: int = 200) -> np.ndarray:
    """Velocity [m/s] of plane Poiseuille flow started from rest between plates at z = 0 and z = gap,
    driven by a body force per unit mass `body_force` [m/s^2], kinematic viscosity nu [m^2/s]
    (Morris, Fox & Zhu 1997, eq 21, written with z measured from one plate):
        v(z, t) = F/(2 nu) z (L - z) - sum_n 4 F L^2 / (nu pi^3 (2n+1)^3) sin((2n+1) pi z / L)
                                           exp(-(2n+1)^2 pi^2 nu t / L^2)
    """
    z = np.asarray(z, float)
    v = body_force / (2 * nu) * z * (gap - z)
    for n in range(terms):
        k = 2 * n + 1
        v -= (4 * body_force * gap ** 2 / (nu * math.pi ** 3 * k ** 3) * np.sin(k * math.pi * z / gap)
              * math.exp(-k * k * math.pi ** 2 * nu * t / gap ** 2))
    return v


def couette_startup(z: np.ndarray, t: float, plate_speed: float, nu: float, gap: float, terms: int = 400) -> np.ndarray:
    """Velocity [m/s] of plane Couette flow started from rest: the plate at z = gap set moving at
    `plate_speed` [m/s] at t = 0, the one at z = 0 at rest, kinematic viscosity nu [m^2/s] (separation of
    variables on the diffusion equation u_t = nu u_zz):
        u(z, t) = U z / L - sum_n 2 U / (n pi) (-1)^(n+1) sin(n pi z / L) exp(-n^2 pi^2 nu t / L^2)
    """
    z = np.asarray(z, float)
    u = plate_speed * z / gap
    for n in range(1, terms + 1):
        u -= (2 * plate_speed / (n * math.pi) * (-1) ** (n + 1) * np.sin(n * math.pi * z / gap)
              * math.exp(-n * n * math.pi ** 2 * nu * t / gap ** 2))
    return u


def hydrostatic_pressure(z: np.ndarray, surface_height: float, rest_density: float, g: float) -> np.ndarray:
    """rho0 g (H - z) [Pa]."""
    return rest_density * g * (surface_height - np.asarray(z, float))
