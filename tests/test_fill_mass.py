"""Fills that start at rest (issue 16, item 2): a cylinder's ring fill gets per-particle masses
(sphdem/liquid/fill_mass.py) so that its summation density is rho0 before anything moves, as the lattice's is.

Before: the ring fill took the cubic lattice's mass; its kernel sums differ by 0.65 % (std) from
particle to particle and +0.29 % on average (dx = 20 mm, h = 1.3 dx), and a 1 m column started 34 %
over hydrostatic pressure at mid-depth. Measured after (1 m column, R = 0.2 m): mean -0.0004 %, std
0.087 %; with the hydrostatic start, mid-depth pressure 4,804 Pa against the box fill's 4,791 Pa.
"""
import numpy as np
import pytest

from sphdem import _core, scene as scene_mod
from sphdem.liquid.build import make_simulation
from sphdem.liquid.fill_mass import _kernel, lattice_neighbour_count

DX, H_COL, R_COL = 0.02, 0.5, 0.12


def column(kind: str, hydrostatic: bool):
    if kind == "cylinder":
        region = {"cylinder": {"center": [0, 0, 0], "axis": [0, 0, 1], "radius": R_COL, "length": H_COL}}
        walls = [{"name": "wall", "cylinder": {"center": [0, 0, 0], "axis": [0, 0, 1], "radius": R_COL}}]
    else:
        region = {"box": {"lo": [-R_COL, -R_COL, 0], "hi": [R_COL, R_COL, H_COL]}}
        walls = [{"name": f"side {a}{s}", "plane": {"point": [s * R_COL * (a == 0), s * R_COL * (a == 1), 0],
                                                     "normal": [-s * (a == 0), -s * (a == 1), 0]}}
                 for a in (0, 1) for s in (-1, 1)]
    walls.append({"name": "floor", "plane": {"point": [0, 0, 0], "normal": [0, 0, 1]}})
    raw = {"name": "column", "liquid": {"sound_speed": 30.0, "kinematic_viscosity": 1e-3, "particle_spacing": DX,
                                        "regions": [region], "hydrostatic_start": hydrostatic},
           "walls": walls, "domain": {"lo": [-R_COL, -R_COL, 0], "hi": [R_COL, R_COL, 1.2 * H_COL]},
           "time": {"end": 1.0}}
    sim, parts = make_simulation(scene_mod.validate(raw))
    liquid = parts["kind"][np.array(sim.id)] == 0
    x = np.array(sim.position)[liquid]
    # Particles with a full kernel support: 2h below the surface, above the floor, inside the wall.
    inner = (x[:, 2] > 2.6 * DX) & (x[:, 2] < H_COL - 2.6 * DX) & (np.hypot(x[:, 0], x[:, 1]) < R_COL - 0.5 * DX)
    return x[inner], np.array(sim.density)[liquid][inner], np.array(sim.pressure)[liquid][inner]


def test_the_vectorised_kernel_is_the_cores():
    h = 1.3 * DX
    r = np.linspace(0, 2.2 * h, 23)
    assert np.allclose(_kernel(r, h), [_core.kernel_value(float(v), h) for v in r], rtol=1e-13, atol=0)
    assert lattice_neighbour_count(DX, h) == 81  # |k| < 2.6 on the integer lattice


def test_a_ring_fill_starts_at_rest_density():
    x, rho, _ = column("cylinder", hydrostatic=False)
    err = rho / 1000.0 - 1
    # Tolerances: the old fill's mean (+0.29 %) and spread (0.65 %) fail them by 6x and 3x.
    assert abs(err.mean()) < 5e-4 and err.std() < 2e-3, (err.mean(), err.std())


def test_a_hydrostatic_ring_fill_starts_like_the_box_fill():
    x_cyl, _, p_cyl = column("cylinder", hydrostatic=True)
    x_box, _, p_box = column("box", hydrostatic=True)
    z_mid = 0.5 * H_COL
    mid_cyl = np.abs(x_cyl[:, 2] - z_mid) < 0.6 * DX
    mid_box = np.abs(x_box[:, 2] - z_mid) < 0.6 * DX
    hydro = 1000 * 9.81 * (H_COL - z_mid)
    # Measured: +1.7 % of rho0 g (H - z) at mid-depth (box fill: -0.3 %; the old ring fill +34 % in a
    # 1 m column). 1.7 % of 2.45 kPa is a density error of 5e-5, the sweeps' residual: the stiff
    # equation of state (rho0 c0^2 = 0.9 MPa) magnifies it. Tolerance 3 %, a tenth of the old error.
    assert p_cyl[mid_cyl].mean() == pytest.approx(hydro, rel=0.03)
    assert p_box[mid_box].mean() == pytest.approx(hydro, rel=0.03)
