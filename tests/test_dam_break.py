"""3-D dam break: surge front against Martin & Moyce (1952)."""
import os

import pytest

from sphdem import verification

# The band: SPH fronts lead the experiment by 10-15 % because the experiment's column is released by
# a gate that takes time to open (measured here: 12 % at dx = 20 mm, 15 % at dx = 10 mm). 20 % keeps
# a margin over that known offset while still failing for a wrong gravity, EOS or wall treatment
# (each of which moves the front by far more).
BAND = 0.20


def test_dam_break_front_coarse(tmp_path):
    r = verification.dam_break_front(0.02, 0.3, tmp_path)
    assert r["status"] == "completed"
    assert len(r["T"]) >= 4  # the run covers the reference up to T = 3
    assert r["front_max_abs_relative_error"] < BAND, r
    assert all(e > -0.05 for e in r["front_relative_error"]), "front lags the experiment: too slow"
    assert (tmp_path / "dam_break_0.02.png").stat().st_size > 10_000


@pytest.mark.full
@pytest.mark.skipif(not os.environ.get("SPHDEM_FULL"), reason="full validation: SPHDEM_FULL=1")
def test_dam_break_front_default_resolution(tmp_path):
    assert verification.dam_break_front(0.01, 0.3, tmp_path)["front_max_abs_relative_error"] < BAND
