"""A wall that slides along itself (scene key walls[k].velocity) against the exact start-up of plane
Couette flow: the top plate set moving at U at t = 0 over a 1 mm gap, the bottom one at rest, periodic in
x and y (sphdem.verification.couette, series solution in sphdem.analysis.analytic)."""
import numpy as np
import pytest

from conftest import load_scene
from sphdem import verification
from sphdem.liquid.build import SLIDING_BOUNDARY, make_simulation


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("couette")
    return {layers: verification.couette(layers, 0.5, d) for layers in (10, 20)}


def test_startup_profile_matches_the_series_solution(runs):
    # Measured: largest error 0.73 % of U at L/dx = 10 (at t = 0.1 s, where the profile is steepest) and
    # 0.36 % at L/dx = 20. A plate 2 % too fast or too slow leaves a 2 % error at the plate in the steady
    # state, so 1 % and 0.5 % catch any error in the wall's velocity reaching the liquid.
    for layers, limit in ((10, 0.01), (20, 0.005)):
        r = runs[layers]
        assert r["status"] == "completed"
        assert len(r["max_error"]) == 5 and max(r["max_error"]) < limit, (layers, r["max_error"])
        assert r["transverse_speed"] < 0.01  # no flow across or sideways: < 1 % of U


def test_error_falls_with_resolution(runs):
    # First order, as for Poiseuille (tests/test_poiseuille.py): measured 2.0x from L/dx = 10 to 20.
    assert runs[20]["max_error"][0] < runs[10]["max_error"][0] / 1.6


def test_a_sliding_walls_particles_carry_its_velocity_and_stay_in_place():
    scene = load_scene("couette", time__end=0.01)
    sim, _ = make_simulation(scene)

    def sliding_positions():
        kind = np.asarray(sim.kind)
        mine = kind == SLIDING_BOUNDARY
        return {int(i): p.copy() for i, p in zip(np.asarray(sim.id)[mine], np.asarray(sim.position)[mine])}

    kind = np.asarray(sim.kind)
    sliding = kind == SLIDING_BOUNDARY
    assert sliding.sum() > 0 and np.all(np.asarray(sim.position)[sliding][:, 2] > 1e-3)  # behind the top plate
    assert np.allclose(np.asarray(sim.velocity)[sliding], [1e-3, 0.0, 0.0])
    assert np.all(np.asarray(sim.velocity)[kind == 1] == 0.0)  # the bottom plate's are at rest
    before = sliding_positions()
    sim.advance(0.01, 10_000)
    assert sim.step_count > 5
    after = sliding_positions()
    assert before.keys() == after.keys() and all(np.array_equal(before[i], after[i]) for i in before)
