"""Body-force driven plane Poiseuille flow against the series solution (Morris et al. 1997)."""
import os

import numpy as np
import pytest

from conftest import load_scene
from sphdem.analysis.analytic import poiseuille_startup
from sphdem.output import read_snapshots
from sphdem.run import run_scene

GAP, FORCE, NU = 1e-3, 2e-4, 1e-6


def l2_error(layers: int, t_end: float, tmp_path) -> float:
    dx = GAP / layers
    side = 10 * dx  # periodic sides must hold 3 neighbour cells of 2h + skin
    scene = load_scene("poiseuille", liquid__particle_spacing=dx, domain__hi=[side, side, GAP],
                       liquid__regions=[{"box": {"lo": [0, 0, 0], "hi": [side, side, GAP]}}],
                       time__end=t_end, output__snapshot_interval=0)
    out = tmp_path / f"poiseuille_{layers}.h5"
    assert run_scene(scene, out, quiet=True)["status"] == "completed"
    snap = read_snapshots(out)[-1]
    exact = poiseuille_startup(snap["position"][:, 2], snap["time"], FORCE, NU, GAP)
    return float(np.sqrt(((snap["velocity"][:, 0] - exact) ** 2).sum() / (exact ** 2).sum()))


def test_poiseuille_profile_and_convergence(tmp_path):
    # t = 0.5 s = 5 L^2/(pi^2 nu): the profile is 99 % developed, so the series is tested at its
    # steady end, where errors have accumulated longest.
    coarse = l2_error(10, 0.5, tmp_path)
    fine = l2_error(20, 0.5, tmp_path)
    assert fine < 0.02, f"L2 error {fine:.4f} at dx = L/20"
    # First-order convergence measured here (3.4 % -> 1.8 %); require at least a 1.4x drop.
    assert fine < coarse / 1.4, f"error does not fall with resolution: {coarse:.4f} -> {fine:.4f}"


@pytest.mark.full
@pytest.mark.skipif(not os.environ.get("SPHDEM_FULL"), reason="full validation: SPHDEM_FULL=1")
def test_poiseuille_fine_resolution(tmp_path):
    assert l2_error(40, 0.5, tmp_path) < 0.012
