"""U-tube through a porous block of fixed DEM spheres (paper sec 3.2, eqs 27-29), coupled through YADE.

The short version (studies/u_tube/scene_short.json: dx = 2 m, 962 liquid particles, 1000 spheres, 15 s,
C = 150 m^2 in eq 19) is in the regime of eq 27: the block's resistance dominates and Delta H decays
without oscillating. Measured here: rate 0.240 1/s over 2.5-11.0 s (35 samples), R^2 = 0.984,
C(eq 29) = 0.012 (an earlier state of the code gave 0.254 1/s and R^2 = 0.997); the control without the block oscillates (period 12.0 s) and is down
to half of Delta H0 in 2.25 s (3.75 s with the block). Wall time of this module: 22 s on an idle
machine (coupled run 14 s, control 6 s), 33-63 s with the second core busy.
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


def test_short_u_tube_decays_exponentially_through_the_block(runs):
    block, _ = runs
    assert block["status"] == "completed", block
    assert abs(block["delta_h0"] - 10.0) < 0.1, block["delta_h0"]  # 15 m and 5 m above the roof
    # About half of the block's volume is liquid particles (paper: 47.64 %; the 2 x 2 x 2 dither of
    # build.py keeps 4 of 8 lattice points per pore-filled group).
    assert 0.45 < block["liquid_fraction_in_block"] < 0.55, block["liquid_fraction_in_block"]
    # Monotonic decay: Delta H never changes sign and never rises above its running minimum by more
    # than the level noise (measured 0: the largest rise allowed is 3 V_p / A_leg = 0.24 m).
    assert block["regime"] == "monotonic", block
    assert block["max_rebound"] <= 0.25, block["max_rebound"]
    # The fit window spans 0.7 to 0.1 of Delta H0 (a factor 7). R^2 > 0.98: the level staircase of
    # 0.08 m steps costs little (measured 0.984), a decay linear in time over the same range gives
    # 0.94, so the threshold asks for an exponential.
    t0, t1 = block["window"]
    assert t1 - t0 > 4.0 and block["n_points"] >= 16, block
    assert block["r2"] > 0.98, block
    assert 0.05 < block["rate"] < 1.0, block["rate"]
    for key in ("K", "permeability", "C_eq29"):
        assert math.isfinite(block[key]) and block[key] > 0, (key, block[key])
    assert os.path.exists(block["plot"])


def test_without_the_block_the_tube_oscillates_and_drains_faster(runs):
    block, control = runs
    assert control["status"] == "completed", control
    # Without the plug the liquid swings through Delta H = 0 like a manometer (period 2 pi sqrt(L_col / 2g)
    # ~ 12 s for the ~75 m liquid column) with only the tube's own losses: eq 27 does not apply.
    assert control["regime"] == "oscillating", control
    assert 9.0 < control["period"] < 16.0, control["period"]
    assert control["rate"] < 0.5 * block["rate"], (control["rate"], block["rate"])  # envelope vs eq 27 rate
    # And its first half-drain is clearly faster (measured 2.25 s against 3.75 s).
    assert control["t_half"] < 0.8 * block["t_half"], (control["t_half"], block["t_half"])


@pytest.mark.full
@pytest.mark.skipif(not os.environ.get("SPHDEM_FULL"), reason="full validation: SPHDEM_FULL=1")
def test_darcy_constant_sets_the_fitted_permeability(tmp_path):
    # Short-version resolution, two values of C in eq 19: a larger C must give a smaller permeability
    # (this is the dependence a calibration against a target permeability inverts).
    k = {}
    for c in (150.0, 500.0):
        r = verification.u_tube(tmp_path, "scene_short.json", [f"coupling.darcy_constant={c}", "time.end=40"],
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
    r = verification.u_tube(tmp_path, "scene.json", timeout_s=4 * 3600)
    assert r["status"] == "completed", r
    assert r["regime"] == "oscillating", r
    assert len(r["envelope_peaks"]) >= 3 and r["rate"] > 0, r
    assert 9.0 < r["period"] < 18.0, r["period"]


def test_u_tube_under_liggghts_gives_the_same_fit(runs, tmp_path):
    # The block's spheres are fixed, so the DEM only holds them: with LIGGGHTS in process instead of YADE
    # over MPI the liquid sees the same spheres; only round-off can differ. 1e-4: far
    # below any physical change (the calibrated C moves the rate by percent).
    block, _ = runs
    lig = verification.u_tube(tmp_path, "scene_short.json", plot=False, timeout_s=600, dem="liggghts")
    assert lig["status"] == "completed", lig
    assert lig["rate"] == pytest.approx(block["rate"], rel=1e-4)
    assert lig["r2"] == pytest.approx(block["r2"], rel=1e-4)
