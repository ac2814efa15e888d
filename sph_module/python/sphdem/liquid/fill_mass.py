"""Particle masses that make a fill start at rest density.

The particle mass rho0 / sum_j W_ij of the cubic lattice (build.lattice_kernel_sum) is exact only on
that lattice. A cylinder's ring fill holds the same number of particles per volume, but its kernel
sums differ from particle to particle (by about 0.65 % at dx = 20 mm, h = 1.3 dx), and the stiff
equation of state turns that into pressures of a few kPa before anything moves (a 1 m column started
34 % over hydrostatic at mid-depth). Here each ring particle's mass is solved for instead, so that the
summation density of every ring particle with a full kernel support is rho0 on the uncompressed fill:
sum_j m_j W_ij = rho0, by a few multiplicative Jacobi sweeps m_i <- m_i rho0 / rho_i over the ring
particles (lattice and wall particles keep the lattice mass). A particle whose support is cut by the
free surface or an open side has no rho0 to meet; it takes the mass of the nearest complete one.
The hydrostatic pre-compression is applied afterwards, to the positions, as for the lattice.
"""
from __future__ import annotations

import numpy as np


def _kernel(r: np.ndarray, h: float) -> np.ndarray:
    """Cubic spline W(r) [1/m^3], vectorised; checked against the core's kernel_value in the tests."""
    q = r / h
    sigma = 1.0 / (np.pi * h ** 3)
    return sigma * np.where(q < 1.0, 1.0 - 1.5 * q ** 2 + 0.75 * q ** 3,
                            np.where(q < 2.0, 0.25 * (2.0 - q) ** 3, 0.0))


def lattice_neighbour_count(dx: float, h: float) -> int:
    """Points of the cubic lattice within 2h of one of them, itself included."""
    reach = int(np.ceil(2 * h / dx))
    k = np.arange(-reach, reach + 1) * dx
    gx, gy, gz = np.meshgrid(k, k, k, indexing="ij")
    return int(np.count_nonzero(gx * gx + gy * gy + gz * gz < 4 * h * h))


def ring_fill_masses(liquid: np.ndarray, is_ring: np.ndarray, others: np.ndarray, lattice_mass: float,
                     rho0: float, dx: float, h: float, complete_share: float = 0.85, sweeps: int = 8) -> np.ndarray:
    """Mass per liquid particle [kg]: lattice_mass for lattice points, solved as above for ring points.
    `others` are the wall particles (lattice mass) that complete the supports beside walls."""
    from scipy.sparse import csr_matrix
    from scipy.spatial import cKDTree

    mass = np.full(len(liquid), lattice_mass)
    rings = np.flatnonzero(is_ring)
    if len(rings) == 0:
        return mass
    points = np.concatenate([liquid, others]) if len(others) else liquid
    all_mass = np.concatenate([mass, np.full(len(others), lattice_mass)])
    tree = cKDTree(points)
    pairs = cKDTree(liquid[rings]).sparse_distance_matrix(tree, 2.0 * h, output_type="coo_matrix")
    # The pairs include each particle with itself (distance 0): the self term m_i W(0).
    W = csr_matrix((_kernel(pairs.data, h), (pairs.row, pairs.col)), shape=(len(rings), len(points)))
    # A full support holds about as many points as the lattice's (the rings keep the volume per
    # particle dx^3); clearly fewer means a free surface or an open side.
    complete = np.diff(W.indptr) >= complete_share * lattice_neighbour_count(dx, h)
    if not complete.any():
        return mass  # a fill thinner than one kernel support: nothing to match
    nearest = cKDTree(liquid[rings[complete]]).query(liquid[rings[~complete]])[1] if (~complete).any() else None
    for _ in range(sweeps):
        rho = W @ all_mass
        all_mass[rings[complete]] *= rho0 / rho[complete]
        if nearest is not None:  # inside the sweeps, so the complete ones converge with these masses
            all_mass[rings[~complete]] = all_mass[rings[complete][nearest]]
    return all_mass[: len(liquid)]
