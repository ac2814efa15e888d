"""The Pareto-front bookkeeping of benchmarks/speed_vs_error.py on hand-made points (no simulation)."""
import importlib.util
import math
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "speed_vs_error.py"
_spec = importlib.util.spec_from_file_location("speed_vs_error", _PATH)
sve = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sve)


def test_dominated_points_are_excluded_and_the_front_is_sorted_by_cost():
    #            0     1     2     3     4
    costs = [10.0, 1.0, 5.0, 6.0, 20.0]
    errors = [0.01, 0.10, 0.05, 0.08, 0.02]
    # 3 is dearer and less accurate than 2; 4 is dearer and less accurate than 0.
    assert sve.pareto_front(costs, errors) == [1, 2, 0]


def test_a_point_better_in_one_and_equal_in_the_other_dominates():
    # Same cost, lower error: 0 dominates 1. Same error, lower cost: 2 dominates 3.
    assert sve.pareto_front([1.0, 1.0], [0.1, 0.2]) == [0]
    assert sve.pareto_front([1.0, 2.0], [0.1, 0.1]) == [0]
    assert sve.dominates(1.0, 0.1, 1.0, 0.2) and not sve.dominates(1.0, 0.2, 1.0, 0.1)


def test_exact_ties_both_stay_on_the_front():
    costs, errors = [2.0, 2.0, 3.0], [0.1, 0.1, 0.1]
    assert sve.pareto_front(costs, errors) == [0, 1]  # 2 is dearer at the same error
    assert not sve.dominates(2.0, 0.1, 2.0, 0.1)
    assert sve.front_slack(costs, errors, 0) == 1.0
    assert sve.front_slack(costs, errors, 2) == pytest.approx(1.5)


def test_failed_points_are_never_on_the_front_and_dominate_nothing():
    costs = [1.0, 0.5, None, 3.0, 0.1]
    errors = [0.1, None, 0.01, math.nan, 0.2]
    assert sve.pareto_front(costs, errors) == [4, 0]
    assert sve.front_slack(costs, errors, 1) is None
    assert sve.pareto_front([None, math.inf], [0.1, 0.1]) == []


def test_error_tolerance_lets_the_cheaper_of_two_nearly_equal_errors_win():
    costs, errors = [8.0, 9.6], [0.0049830, 0.0049829]  # C 0.3 vs C 0.25 of a steady case
    assert sve.pareto_front(costs, errors) == [0, 1]  # strictly, the dearer one is 2e-5 better
    assert sve.pareto_front(costs, errors, rtol=0.01) == [0]
    assert sve.front_slack(costs, errors, 1, rtol=0.01) == pytest.approx(1.2)
    # Beyond the tolerance the more accurate point stays.
    assert sve.pareto_front([8.0, 9.6], [0.0050, 0.0040], rtol=0.01) == [0, 1]


def test_analyse_says_where_the_default_sits():
    def pt(label, wall, err, default=False):
        return {"label": label, "wall_time_s": wall, "cpu_time_s": wall, "error": err, "status": "completed",
                "is_default": default}
    points = [pt("cheap", 1.0, 0.3), pt("default", 4.0, 0.1, True), pt("fine", 10.0, 0.05), pt("waste", 12.0, 0.2)]
    a = sve.analyse(points)
    assert a["front"] == ["cheap", "default", "fine"] and a["default_on_front"] is True
    assert "front point 2 of 3" in a["default_note"]
    assert points[3]["dominated_by"] == ["default", "fine"] and points[3]["front_slack"] == pytest.approx(3.0)
    points[1]["wall_time_s"] = 11.0  # now "fine" beats the default on both counts
    a = sve.analyse(points)
    assert a["default_on_front"] is False and points[1]["dominated_by"] == ["fine"]
    assert a["default_within_timing_noise"] is True  # 1.1x: within the 1.3x timing noise


# --- benchmarks/mixer_speed_vs_error.py: the mixer's front, where chaos sets an error floor ---

def _mixer_module():
    import sys
    sys.path.insert(0, str(_PATH.parent))  # it imports speed_vs_error as a sibling
    spec = importlib.util.spec_from_file_location("mixer_speed_vs_error", _PATH.parent / "mixer_speed_vs_error.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _mixer_point(mod, n, ov, cost, offset, overlap, restitution=0.82, seed_gap=0.02):
    t = [0.1 * k for k in range(21)]
    base = [1.0 - 0.04 * k for k in range(21)]
    runs = [{"returncode": 0, "coupled_wall_s": cost, "max_overlap_fraction": overlap, "dt": 1e-5, "dem_steps": 100,
             "restitution": restitution, "restitution_target": 0.8,
             "time": t, "xi": [x + offset + sign * seed_gap / 2 for x in base]} for sign in (1, -1)]
    return {"setting": {"steps_per_contact": n, "max_overlap": ov}, "runs": runs}


def test_mixer_front_treats_errors_within_the_scatter_as_equal_and_drops_broken_overlap_rules():
    mod = _mixer_module()
    points = [_mixer_point(mod, 20, 0.01, 100.0, 0.0, 0.004),   # the reference
              _mixer_point(mod, 10, 0.01, 50.0, 0.01, 0.005),   # within the scatter, cheaper
              _mixer_point(mod, 5, 0.01, 25.0, 0.2, 0.006, 0.89),  # far off: cheaper but wrong; e 11 % high
              _mixer_point(mod, 10, 0.03, 15.0, 0.005, 0.07)]   # cheapest, but 7 % overlap > 2 x its 3 % rule
    res = mod.analyse(points)
    # Seeds differ by 0.02 everywhere: sigma = 0.02 / sqrt 2, band 2 sigma = 0.028.
    assert res["sigma"] == pytest.approx(0.02 / math.sqrt(2))
    assert res["band"] == pytest.approx(2 * 0.02 / math.sqrt(2))
    ref, within, off, soft = points
    assert ref["error"] == 0.0 and within["error"] == pytest.approx(0.01) and off["error"] == pytest.approx(0.2)
    assert within["within_scatter"] and not off["within_scatter"]
    assert not soft["within_overlap_rule"] and "on_front" not in soft
    # Within the band the reference and the N = 10 point are equal in error: the cheaper one wins; the
    # N = 5 point stays on the front as the cheapest (worse) option.
    assert within["on_front"] and not ref["on_front"] and off["on_front"]
    assert ref["slack"] == pytest.approx(2.0)
    # Keeping the paper's contact (overlap <= 1 %, e within 5 %) rules out the N = 5 point (e) and the soft
    # one (overlap): the N = 10 point is the front there on its own.
    assert [p.get("meets_contact_spec") for p in points] == [True, True, False, False]
    assert within["on_front_contact_spec"] and not ref["on_front_contact_spec"]
