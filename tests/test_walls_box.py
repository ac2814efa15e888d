"""The box_outside wall (an axis-aligned obstacle the liquid stays outside of, e.g. the U-tube's roof)."""
import h5py
import numpy as np
import pytest

from sphdem import _core, scene as scene_mod
from sphdem.liquid.build import box_outside_distance, make_config, make_particles, signed_distances, wall_primitive
from sphdem.liquid.run import run_scene

LO, HI = [-1.0, -2.0, -3.0], [1.0, 2.0, 3.0]  # half extents 1, 2, 3 about the origin
# (point, exact signed distance): outside a face, an edge and a corner; inside near a face and at the centre.
HAND_VALUES = [([2.0, 0.0, 0.0], 1.0), ([0.0, -2.5, 0.0], 0.5), ([2.0, 3.0, 0.0], np.sqrt(2.0)),
               ([2.0, 3.0, 4.0], np.sqrt(3.0)), ([-4.0, -6.0, 3.0], 5.0), ([0.5, 0.0, 0.0], -0.5),
               ([0.0, 1.5, 0.0], -0.5), ([0.0, 0.0, -2.9], -0.1), ([0.0, 0.0, 0.0], -1.0), ([1.0, 0.0, 0.0], 0.0)]


def box_scene(**extra):
    raw = {"name": "box", "liquid": {"sound_speed": 20.0, "kinematic_viscosity": 1e-3, "particle_spacing": 0.1,
                                     "regions": [{"box": {"lo": [0, 0, 0], "hi": [2.0, 0.6, 1.0]}}]},
           "walls": [{"name": "floor", "plane": {"point": [0, 0, 0], "normal": [0, 0, 1]}},
                     {"name": "left", "plane": {"point": [0, 0, 0], "normal": [1, 0, 0]}},
                     {"name": "right", "plane": {"point": [2.0, 0, 0], "normal": [-1, 0, 0]}},
                     {"name": "front", "plane": {"point": [0, 0, 0], "normal": [0, 1, 0]}},
                     {"name": "back", "plane": {"point": [0, 0.6, 0], "normal": [0, -1, 0]}},
                     # A step on the floor, spanning the tank's width (and past its side walls).
                     {"name": "step", "box_outside": {"lo": [0.8, -0.5, -0.5], "hi": [1.2, 1.1, 0.4]}}],
           "domain": {"lo": [0, 0, 0], "hi": [2.0, 0.6, 1.2]},
           "time": {"end": 0.1}, "output": {"snapshot_interval": 0}}
    raw.update(extra)
    return scene_mod.validate(raw)


def test_signed_distance_matches_hand_values_in_python_and_engine():
    points = np.array([p for p, _ in HAND_VALUES])
    expected = np.array([d for _, d in HAND_VALUES])
    assert np.allclose(box_outside_distance(points, LO, HI), expected, atol=1e-12)
    wall = {"name": "b", "box_outside": {"lo": LO, "hi": HI}}
    assert np.allclose(signed_distances(points, [wall])[:, 0], expected, atol=1e-12)
    engine = wall_primitive(wall)
    assert engine.shape == _core.WallPrimitive.Shape.box_outside
    assert np.allclose([engine.signed_distance(p) for p in points], expected, atol=1e-12)


def test_scene_validation_of_box_outside():
    assert box_scene()["walls"][-1]["box_outside"]["hi"] == [1.2, 1.1, 0.4]
    walls = box_scene()["walls"]
    walls[-1] = {"name": "bad", "box_outside": {"lo": [0, 0, 0], "hi": [1, 0, 1]}}
    with pytest.raises(scene_mod.SceneError, match=r"walls\[5\].box_outside.hi"):
        box_scene(walls=walls)
    walls[-1] = {"name": "bad", "box_outside": {"lo": [0, 0, 0]}}
    with pytest.raises(scene_mod.SceneError, match="hi"):
        box_scene(walls=walls)


def test_liquid_is_kept_out_of_the_box_and_dummies_line_its_faces():
    scene = box_scene()
    p = make_particles(scene)
    dx, layers = 0.1, scene["wall_model"]["layers"]
    liquid = p["position"][p["kind"] == 0]
    dummies = p["position"][p["kind"] == 1]
    step = scene["walls"][-1]["box_outside"]
    # The region overlaps the step; its lattice points there (and within dx/2 of it) are removed.
    assert box_outside_distance(liquid, step["lo"], step["hi"]).min() >= 0.5 * dx * (1 - 1e-6)
    full = 20 * 6 * 10  # the region's lattice without the step
    in_step = 4 * 6 * 4  # lattice points inside the step (x 0.8..1.2, z 0..0.4)
    assert len(liquid) == full - in_step
    # Dummies inside the step: within `layers` dx of its liquid faces (x = 0.8, x = 1.2, z = 0.4);
    # the step is only 4 dx wide, so every one of its in-tank lattice points is a dummy.
    d_step = box_outside_distance(dummies, step["lo"], step["hi"])
    inside = dummies[(d_step < 0) & np.all((dummies > [0, 0, 0]) & (dummies < [2.0, 0.6, 1.2]), axis=1)]
    assert len(inside) == in_step
    # No dummy in front of any wall, none deeper than `layers` dx behind the nearest wall surface.
    sd = signed_distances(dummies, scene["walls"])
    assert sd.min(axis=1).max() < 0 and sd.min(axis=1).min() >= -layers * dx * (1 + 1e-6)


def test_engine_refuses_liquid_inside_the_box():
    scene = box_scene()
    p = make_particles(scene)
    cfg = make_config(scene, p)
    pos = p["position"].copy()
    first = np.flatnonzero(p["kind"] == 0)[0]
    pos[first] = [1.0, 0.3, 0.2]  # inside the step
    with pytest.raises(_core.ParameterError, match="behind wall 'step'"):
        _core.Simulation(pos, p["velocity"], p["mass"], p["kind"], p["id"], cfg)


def _at_rest_run(tmp_path, with_step: bool):
    scene = box_scene(time={"end": 0.3}, output={"snapshot_interval": 0})
    scene["liquid"]["hydrostatic_start"] = True
    scene["liquid"]["artificial_viscosity"] = 0.05
    if not with_step:
        scene["walls"] = scene["walls"][:-1]
    out = tmp_path / f"tank_step_{with_step}.h5"
    result = run_scene(scene, out, quiet=True)
    with h5py.File(out) as f:
        last = f["snapshots"][sorted(f["snapshots"])[-1]]
        return (result, f["series/max_speed"][()].max(), f["series/max_density_error"][()].max(),
                last["position"][()])


def test_liquid_at_rest_beside_an_obstacle_stays_at_rest(tmp_path):
    # 1 m deep tank (dx = 0.1 m) with a 0.4 m high step across its width, started hydrostatic (one free
    # surface, so the pre-compression holds above the step too), 0.3 s = 60 acoustic times dx/c0. The
    # coarse tank has its own start-up noise at the free-surface corners (measured 0.17 m/s without the
    # step): the step may not add to it, nothing may approach the gravity-wave speed sqrt(g H) = 3.1 m/s,
    # and no particle may enter the step.
    plain, v_plain, _, _ = _at_rest_run(tmp_path, False)
    result, v_step, density_error, x = _at_rest_run(tmp_path, True)
    assert plain["status"] == "completed" and result["status"] == "completed", result["message"]
    assert v_step < 1.5 * v_plain + 0.02, (v_step, v_plain)  # measured 0.167 against 0.172 m/s
    assert v_step < 0.1 * np.sqrt(9.81 * 1.0), v_step
    # Tait with c0 = 20 m/s: the hydrostatic compression at the floor is g H / c0^2 = 2.5 %.
    assert density_error < 0.05, density_error
    step = box_scene()["walls"][-1]["box_outside"]
    assert box_outside_distance(x, step["lo"], step["hi"]).min() > 0.25 * 0.1
