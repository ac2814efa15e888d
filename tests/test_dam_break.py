"""3-D dam break: surge front against Martin & Moyce (1952)."""
import os

import pytest

from conftest import load_scene
from sphdem.analysis import dam_break
from sphdem.run import run_scene

# The band: SPH fronts lead the experiment by 10-15 % because the experiment's column is released by
# a gate that takes time to open (measured here: 12 % at dx = 20 mm, 15 % at dx = 10 mm). 20 % keeps
# a margin over that known offset while still failing for a wrong gravity, EOS or wall treatment
# (each of which moves the front by far more).
BAND = 0.20


def front_error(tmp_path, dx: float, end: float) -> dict:
    scene = load_scene("dam_break", liquid__particle_spacing=dx, time__end=end, output__snapshot_interval=0.01)
    out = tmp_path / f"dam_break_{dx}.h5"
    assert run_scene(scene, out, quiet=True)["status"] == "completed"
    return dam_break.report(out, scene, tmp_path / "front.png")


def test_dam_break_front_coarse(tmp_path):
    result = front_error(tmp_path, 0.02, 0.3)
    assert len(result["T"]) >= 4  # the run covers the reference up to T = 3
    assert result["max_abs_relative_error"] < BAND, result
    assert all(e > -0.05 for e in result["relative_error"]), "front lags the experiment: too slow"
    assert (tmp_path / "front.png").stat().st_size > 10_000


@pytest.mark.full
@pytest.mark.skipif(not os.environ.get("SPHDEM_FULL"), reason="full validation: SPHDEM_FULL=1")
def test_dam_break_front_default_resolution(tmp_path):
    assert front_error(tmp_path, 0.01, 0.3)["max_abs_relative_error"] < BAND
