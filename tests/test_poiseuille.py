"""Body-force driven plane Poiseuille flow against the series solution (Morris et al. 1997)."""
import os

import pytest

from sphdem import verification


def test_poiseuille_profile_and_convergence(tmp_path):
    # t = 0.5 s = 5 L^2/(pi^2 nu): the profile is 99 % developed, so the series is tested near its
    # steady end, where errors have accumulated longest.
    coarse = verification.poiseuille(10, 0.5, tmp_path)["l2_error"]
    fine = verification.poiseuille(20, 0.5, tmp_path)["l2_error"]
    assert fine < 0.02, f"L2 error {fine:.4f} at dx = L/20"
    # First-order convergence measured here (3.4 % -> 1.8 %); require at least a 1.4x drop.
    assert fine < coarse / 1.4, f"error does not fall with resolution: {coarse:.4f} -> {fine:.4f}"


@pytest.mark.full
@pytest.mark.skipif(not os.environ.get("SPHDEM_FULL"), reason="full validation: SPHDEM_FULL=1")
def test_poiseuille_fine_resolution(tmp_path):
    # Measured 1.41 %: convergence flattens near 1 %, the bias of eq 7's r^2 + 0.01 h^2 regularisation.
    assert verification.poiseuille(40, 0.5, tmp_path)["l2_error"] < 0.016
