"""The lid-driven cavity at Re = 100 against Ghia, Ghia & Shin (1982): a plane lid sliding along itself
(walls[k].velocity) drives the steady primary vortex; u on the vertical and the vertical velocity on the
horizontal centreline, interpolated at the table's points from the last three snapshots (t = 13-15 s).
Errors are in units of the lid speed, as the table's values are."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from sphdem import verification


def interior_errors(result: dict, layers: int) -> dict:
    """Largest deviation on each line at the table's points at least 2 dx from every wall, and at those
    nearer (the lid's boundary layer, about one particle thick at L/dx = 20)."""
    out = {}
    for name in ("u_vertical", "v_horizontal"):
        d = result[name]
        p = np.array(d["positions"])
        e = np.abs(np.array(d["sph"]) - np.array(d["ghia"]))
        inside = (p >= 2.0 / layers) & (p <= 1 - 2.0 / layers)
        out[name] = (float(e[inside].max()), float(e[~inside].max()) if (~inside).any() else 0.0)
    return out


def one_thread_cavity(layers: int, t_end: float, workdir) -> dict:
    """verification.lid_driven_cavity in a process of its own on one OpenMP thread: bit for bit the same
    every run. With two threads the pair sums' order changes run to run, and over 15 s of this vortex that
    round-off moves the L/20 centrelines by up to 0.007 U (v at x = 0.80 measured 0.038 U on one thread,
    0.043 and 0.045 U on two)."""
    code = ("import json, sys; from sphdem import verification; "
            f"print(json.dumps(verification.lid_driven_cavity({layers}, {t_end}, sys.argv[1])))")
    proc = subprocess.run([sys.executable, "-c", code, str(workdir)], capture_output=True, text=True, timeout=1800,
                          env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_cavity_centrelines_match_ghia_at_20_particles(tmp_path):
    # Measured at L/dx = 20: 0.029 U (u, at y = 0.45) and 0.038 U (v, at x = 0.80) at the interior points;
    # the table's extremes are -0.21 and -0.25 U, so a lid 20 % too slow moves them by 0.04-0.05 U and a
    # lid that did not reach the liquid leaves errors of 0.25 U: 0.045 U separates those from the model.
    r = one_thread_cavity(20, 15.0, tmp_path)
    assert r["status"] == "completed"
    errors = interior_errors(r, 20)
    assert errors["u_vertical"][0] < 0.045 and errors["v_horizontal"][0] < 0.045, errors
    # The vortex turns the right way: u < 0 below the centre, v > 0 near the upstream wall.
    assert r["u_vertical"]["sph"][8] < -0.15 and max(r["v_horizontal"]["sph"]) > 0.12


@pytest.mark.full
@pytest.mark.skipif(not os.environ.get("SPHDEM_FULL"), reason="full validation: SPHDEM_FULL=1")
def test_cavity_within_3_percent_at_30_particles(tmp_path):
    # Measured at L/dx = 30 (519 s on one core, loaded): interior 0.020 U (u) and 0.028 U (v), inside the
    # 3 % of the lid speed the target asks; the point 0.7 dx below the lid is still 0.061 U low (0.15 at
    # L/dx = 20): the lid's boundary layer needs finer particles.
    r = verification.lid_driven_cavity(30, 15.0, tmp_path)
    errors = interior_errors(r, 30)
    assert errors["u_vertical"][0] < 0.03 and errors["v_horizontal"][0] < 0.03, errors
    assert errors["u_vertical"][1] < 0.08, errors
