"""Darcy permeability of a fixed bed of spheres through the SPH-DEM coupling (sphdem/analysis/permeability.py).

A periodic box of liquid with spheres held fixed on a body-centred cubic lattice, driven by a body force;
the statistically steady flow through the bed gives k = q nu / g (no mean pressure gradient in a periodic
box). With a drag law that gives each liquid particle the Kozeny-Carman drag, the bed must show the
Kozeny-Carman permeability k_KC = R^2 (1 - Phi)^3 / (45 Phi^2), independent of the liquid's resolution
and of the size of the spheres.

The measurements run at twice the module's default drive (Ma = eps = 0.01 instead of 0.005: the fastest
particle then reaches Mach 0.011-0.016, Re = q R / nu 0.25-1.2) and a 2 % steadiness tolerance, to keep
the file under a minute on two cores: five beds of 270-490 liquid particles, 2,400-4,500 steps each, two
at a time (measured: 45-50 s with the machine's load at 4-5). Measured with the per-sphere Kozeny-Carman
drag (commit c04ef9d), the faster drive changes k by < 0.1 % at Phi = 0.5 (dx = R and 2R), +3 % at
Phi = 0.65 and +11 % at Phi = 0.35 with dx = R, where the liquid's flow through the bed is least uniform
(see test (a)). The five beds are measured once, together, and shared by the tests.
"""
import functools

import pytest

from sphdem.analysis import permeability

# max_wall_s only stops a bed that never settles; 60 s (the default) was hit on a loaded machine.
DRIVE = dict(mach=0.01, compressibility=0.01, tolerance=0.02, max_wall_s=240.0)
BEDS = [(0.35, 1.0, 0.5), (0.5, 1.0, 0.5), (0.65, 1.0, 0.5), (0.5, 2.0, 0.5), (0.5, 1.0, 0.005)]


@functools.lru_cache(maxsize=None)
def _all_beds() -> dict:
    # One process of one OpenMP thread per bed, two at a time (permeability.measure_many): 45 s where the
    # same beds one after the other in this process, on two threads, took 6 min on the busy machine.
    points = [dict(phi=phi, spacing_over_radius=dx, radius=radius, lattice="bcc", **DRIVE) for phi, dx, radius in BEDS]
    return dict(zip(BEDS, permeability.measure_many(points)))


def bed(phi: float, dx_over_r: float = 1.0, radius: float = 0.5) -> dict:
    return _all_beds()[(phi, dx_over_r, radius)]


def test_the_measurement_is_a_steady_darcy_flow():
    # What the measurement itself guarantees, whatever the drag law. The box: whole lattice cells, at least
    # 6h (the coupling needs 4h, the neighbour list 3 x 2h). The liquid fills the pores: the dither of
    # build._outside_solids keeps the liquid volume of each 2 x 2 x 2 group of cells to 1/8 of a cell, so the
    # particle volume is the pore volume to a few % (measured 0.492 for 1 - Phi = 0.5 here; 0.01-0.08 off
    # over Phi = 0.35-0.65, dx / R = 1-2; 0.05). Steady: the force of the liquid on the spheres balances the
    # body force on it (d<u>/dt = g - F/M: measured 0.998-1.005 over those beds, with the drag of Dec 2026
    # and with the per-sphere Kozeny-Carman drag; 1 %).
    r = bed(0.5)
    assert r["steady"], r["stop"]
    assert r["box_over_h"] >= permeability.MIN_BOX_OVER_H * (1 - 1e-9)
    assert abs(r["cells_per_axis"] * r["lattice_constant"] - r["box"]) < 1e-9 * r["box"]
    assert abs(r["liquid_fraction_of_particles"] - r["liquid_fraction"]) < 0.05
    assert abs(r["force_balance"] - 1) < 0.01, r["force_balance"]
    assert r["mach_max"] < 0.02 and r["stokes"] < 0.02  # weakly compressible, drag-dominated


@pytest.mark.parametrize("phi", [0.35, 0.5, 0.65])
def test_bed_has_the_kozeny_carman_permeability(phi):
    # 20 %: Kozeny-Carman itself describes random packings to about that (its constant 180 on d^2 is
    # 150-180 in the literature), and the bed here is a lattice. Measured with the finite-volume spheres
    # and c_KC = 0.993 (fitted to the geometric mean of nine beds at the module's default drive) at
    # dx = R: k / k_KC = 0.913, 0.964, 1.105 (point spheres, c_KC = 1.16 fitted on one bed: 0.83, 0.89, 0.96).
    r = bed(phi)
    assert r["steady"], r["stop"]
    assert abs(r["k_over_kc"] - 1) < 0.2, f"k / k_KC = {r['k_over_kc']:.3f} at Phi = {phi}"


def test_permeability_does_not_depend_on_the_liquid_resolution():
    # dx = R and dx = 2R (h / dx = 1.3 both): a drag law that depends on the kernel (the paper's eq 7 x
    # lambda: k ~ h^2) fails by a factor ~3. 10 %: measured 1.016 (finite-volume spheres; 0.957 with point ones).
    fine, coarse = bed(0.5, 1.0), bed(0.5, 2.0)
    assert fine["steady"] and coarse["steady"], (fine["stop"], coarse["stop"])
    assert abs(coarse["k"] / fine["k"] - 1) < 0.1, (fine["k"], coarse["k"])


def test_permeability_scales_with_the_sphere_size():
    # R = 0.5 m and R = 5 mm with every dimensionless group equal (Phi, dx / R, h / dx, Mach, g a / c0^2;
    # the drive follows from the drag rate, so Re is equal too if the drag law is scale-free): k / R^2 must
    # not change. A Darcy constant in m^2 (eq 19) makes it change by C / R^2 (1e4 here). 10 %: measured
    # equal to round-off with the per-sphere Kozeny-Carman drag.
    big, small = bed(0.5, 1.0, 0.5), bed(0.5, 1.0, 0.005)
    assert big["steady"] and small["steady"], (big["stop"], small["stop"])
    assert abs(small["k_over_r2"] / big["k_over_r2"] - 1) < 0.1, (big["k_over_r2"], small["k_over_r2"])
    assert abs(small["reynolds"] / big["reynolds"] - 1) < 0.1
