"""U-tube through a porous block of fixed DEM spheres (paper sec 3.2, eqs 27-29), coupled through YADE.

The short version (studies/u_tube/scene_short.json: dx = 2 m, 962 liquid particles, 1000 spheres of R = 0.5 m
in a simple cubic block of Phi = 0.52, 15 s). With the Kozeny-Carman drag law the block's permeability
k_KC = 2.2e-3 m^2 gives K = g k / nu = 2.15 m/s, and the tube is a damped manometer (eq 27 is its overdamped
limit, analysis/u_tube.py): damping gamma = g L / (K L_col) = 0.6 1/s against omega0 = 0.52 1/s, so Delta H
swings once through zero and is nearly gone within one period. Measured: |Delta H| falls from 10.0 m to
2.22 m in the first half period (7.5 s; zero crossing at 4.9 s); without the block from 10.0 to 7.6 m in
6.25 s (period 12.0 s). Read as a damped oscillator (gamma = 2 sigma, sigma the decay of the extrema,
omega = pi / half period, omega0^2 = omega^2 + sigma^2), less the tube's own damping (the control's), the
block gives K = 3.4 m/s = 1.6 K_KC: k = 0.62 k_KC at dx = 4 R, twice as coarse as the bed tests' range
(tests/test_permeability.py: within 20 % of k_KC at dx = R to 2R). With the paper's eq 19 and the earlier
C = 150 m^2 the tube decayed monotonically instead, because that drag was ~5x Kozeny-Carman's.
"""
import math
import os
import shutil

import pytest

from sphdem import verification

pytestmark = pytest.mark.skipif(shutil.which("yade") is None or shutil.which("mpirun") is None,
                                reason="needs yade and mpirun (Debian packages yade, openmpi-bin)")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    work = tmp_path_factory.mktemp("u_tube")
    block = verification.u_tube(work, "scene_short.json", plot=True, timeout_s=600)
    control = verification.u_tube(work, "scene_short.json", block=False, plot=False)
    return block, control


def damping(run) -> tuple[float, float]:
    """(sigma [1/s], omega [1/s]) from the first two extrema of |Delta H| (the start and the first swing)."""
    (a0, a1), (t0, t1) = run["envelope_peaks"][:2], run["envelope_times"][:2]
    half = t1 - t0
    return math.log(a0 / a1) / half, math.pi / half


def test_the_block_damps_the_u_tube_to_near_critical(runs):
    block, control = runs
    assert block["status"] == "completed", block
    assert abs(block["delta_h0"] - 10.0) < 0.1, block["delta_h0"]  # 15 m and 5 m above the roof
    # About half of the block's volume is liquid particles (paper: 47.64 %; the 2 x 2 x 2 dither of
    # build.py keeps 4 of 8 lattice points per pore-filled group).
    assert 0.45 < block["liquid_fraction_in_block"] < 0.55, block["liquid_fraction_in_block"]
    # One swing through zero, then nearly gone: the first extremum after the start is below 35 % of
    # Delta H0 where the control's is above 60 % (76 %). 35 %: what this damped oscillator gives with a plug
    # of 2.5 x Kozeny-Carman's K, the bound on K below (1 x K_KC: 7 %). Measured 29.6 % with the
    # finite-volume spheres and the joint calibration of Dec 2026 (K = 2.08 K_KC at dx = 4 R; 22 % before).
    assert len(block["envelope_peaks"]) >= 2 and len(control["envelope_peaks"]) >= 2, (block, control)
    assert block["envelope_peaks"][1] < 0.35 * block["delta_h0"], block["envelope_peaks"]
    assert control["envelope_peaks"][1] > 0.6 * control["delta_h0"], control["envelope_peaks"]
    # The block's damping is at least 3x the tube's own (measured 0.174 against 0.044 1/s in sigma).
    sigma_b, omega_b = damping(block)
    sigma_c, _ = damping(control)
    assert sigma_b > 3 * sigma_c, (sigma_b, sigma_c)
    # The block's Darcy K from the damped oscillator, against Kozeny-Carman's: measured 2.08 x at dx = 4 R
    # (twice as coarse as the calibration's beds, dx <= 2 R).
    # Bounds 0.5-2.5: a drag of the paper's eq 19 (5x or 1e-4x KC depending on its C) falls outside.
    geo = block
    phi, R, L = geo["solid_fraction"], geo["sphere_radius"], geo["block_length"]
    omega0_sq = omega_b ** 2 + sigma_b ** 2
    k_darcy = omega0_sq * L / (2 * 2 * (sigma_b - sigma_c))
    k_kc = 9.81 * R ** 2 * (1 - phi) ** 3 / (45 * phi ** 2) / block["nu"]
    assert 0.5 < k_darcy / k_kc < 2.5, (k_darcy, k_kc)


def test_without_the_block_the_tube_oscillates_and_drains_faster(runs):
    block, control = runs
    assert control["status"] == "completed", control
    # Without the plug the liquid swings through Delta H = 0 like a manometer (period 2 pi sqrt(L_col / 2g)
    # ~ 12 s for the ~75 m liquid column) with only the tube's own losses: eq 27 does not apply.
    assert control["regime"] == "oscillating", control
    assert 9.0 < control["period"] < 16.0, control["period"]
    # And its first half-drain is faster (measured 2.25 s against 2.75 s).
    assert control["t_half"] < 0.85 * block["t_half"], (control["t_half"], block["t_half"])


@pytest.mark.full
@pytest.mark.skipif(not os.environ.get("SPHDEM_FULL"), reason="full validation: SPHDEM_FULL=1")
def test_darcy_constant_sets_the_fitted_permeability(tmp_path):
    # The paper's law (drag_law = paper), short-version resolution, two values of C in eq 19: a larger C must
    # give a smaller permeability (the dependence its calibration against a target permeability inverts).
    k = {}
    for c in (150.0, 500.0):
        r = verification.u_tube(tmp_path, "scene_short.json", {"coupling.drag_law": "paper",
                                                              "coupling.viscous_multiplier": 3.08,
                                                              "coupling.darcy_constant": c, "time.end": 40},
                                plot=False, timeout_s=900)
        assert r["status"] == "completed" and r["regime"] == "monotonic", r
        assert r["r2"] > 0.98, r
        k[c] = r["permeability"]
    assert k[500.0] < 0.6 * k[150.0], k


@pytest.mark.full
@pytest.mark.skipif(not os.environ.get("SPHDEM_FULL"), reason="full validation: SPHDEM_FULL=1")
def test_paper_size_u_tube_with_the_papers_coupling_oscillates(tmp_path):
    # studies/u_tube/scene.json: 7500 liquid particles of dx = 1 m, 1000 spheres, the paper's k_visc = 3.08
    # and C = 8.07e-7 m^2 (lambda ~ 1), 60 s. The block's drag is too weak to damp the manometer mode:
    # Delta H swings through 0 and eq 27 does not apply; the envelope of |Delta H| still decays.
    r = verification.u_tube(tmp_path, "scene.json", {"coupling.drag_law": "paper", "coupling.viscous_multiplier": 3.08},
                            timeout_s=4 * 3600)
    assert r["status"] == "completed", r
    assert r["regime"] == "oscillating", r
    assert len(r["envelope_peaks"]) >= 3 and r["rate"] > 0, r
    assert 9.0 < r["period"] < 18.0, r["period"]


def test_u_tube_under_liggghts_gives_the_same_fit(runs, tmp_path):
    # The block's spheres are fixed, so the DEM only holds them: with LIGGGHTS in process instead of YADE
    # over MPI the liquid sees the same spheres; only round-off can differ. 1e-4: far
    # below any physical change (the drag constants move the swing by percent).
    block, _ = runs
    lig = verification.u_tube(tmp_path, "scene_short.json", plot=False, timeout_s=600, dem="liggghts")
    assert lig["status"] == "completed", lig
    assert lig["envelope_peaks"][:2] == pytest.approx(block["envelope_peaks"][:2], rel=1e-4)
    assert lig["zero_crossings"][:1] == pytest.approx(block["zero_crossings"][:1], rel=1e-4)
