"""The mixer's set-up: geometry (Table 3), blade schedule, DEM contact parameters and their check
(sec 2.5, Table 4), the scene expansion and the fill. No YADE needed."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from sphdem import _core, scene as scene_mod
from sphdem.scene.mixer_contact import (CONTACT_SCHEMA, check_contact, contact_time, damping_from_restitution, resolve_contact,
                                  stepped_impact, stepped_restitution)
from sphdem.mixer.filling import fill_positions
from sphdem.mixer.fluid_side import blade_walls
from sphdem.scene.mixer_geometry import MixerGeometry
from sphdem.scene.rotation_schedule import BladeSchedule
from sphdem.scene.mixer_section import mixer_defaults

REPO = Path(__file__).resolve().parents[1]
MIXER = REPO / "studies" / "mixer"


def paper_geometry():
    return MixerGeometry.from_scene(mixer_defaults({}))


def test_blades_have_table3_dimensions_and_rake_angle():
    geo = paper_geometry()
    corners = geo.blade_corners(0.3)
    assert corners.shape == (4, 4, 3)
    for k, c in enumerate(corners):
        assert np.linalg.norm(c[1] - c[0]) == pytest.approx(0.192, abs=1e-12)  # blade length
        assert np.linalg.norm(c[3] - c[0]) == pytest.approx(0.045, abs=1e-12)  # blade height (plate side)
        chord = (c[3] - c[0]) / 0.045
        phi = 0.3 + k * math.pi / 2
        motion = np.array([-math.sin(phi), math.cos(phi), 0.0])
        assert math.degrees(math.acos(chord @ motion)) == pytest.approx(135.0, abs=1e-9)
        assert c[:, 2].min() == pytest.approx(0.002, abs=1e-12)  # bottom edge at the clearance
        assert c[:, 2].max() == pytest.approx(0.002 + 0.045 * math.sin(math.radians(135)), abs=1e-12)
        e_r = np.array([math.cos(phi), math.sin(phi), 0.0])
        assert (c @ e_r).max() == pytest.approx(0.192, abs=1e-12)  # radial reach of the plate
        assert np.hypot(c[:, 0], c[:, 1]).max() < 0.2  # the leaning top corners stay inside the vessel
    # four blades at 90 degrees
    dirs = [(c[1] - c[0])[:2] / 0.192 for c in corners]
    for a, b in zip(dirs, dirs[1:]):
        assert a @ b == pytest.approx(0.0, abs=1e-12)


def test_blade_frames_rotate_rigidly_about_the_axis():
    geo = MixerGeometry.from_scene(mixer_defaults({"axis_center": [0.1, -0.05]}))
    theta = 0.7
    rot = np.array([[math.cos(theta), -math.sin(theta), 0], [math.sin(theta), math.cos(theta), 0], [0, 0, 1]])
    axis = geo.axis_point
    for c0, c1 in zip(geo.blade_corners(0.0), geo.blade_corners(theta)):
        np.testing.assert_allclose((c0 - axis) @ rot.T + axis, c1, atol=1e-14)


def test_liquid_blade_walls_match_the_geometry_distance():
    """The C++ wall the liquid feels and the numpy distance used by the fill are the same box."""
    scene = {"mixer": mixer_defaults({})}
    geo = MixerGeometry.from_scene(scene["mixer"])
    walls = blade_walls(scene)
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(-0.2, 0.2, 300), rng.uniform(-0.2, 0.2, 300), rng.uniform(0, 0.06, 300)])
    engine = np.array([min(w.signed_distance(p) for w in walls) for p in pts])
    np.testing.assert_allclose(engine, geo.distance_to_blades(pts, 0.0), atol=1e-12)
    # A point straight in front of a face, 10 mm from its mid-plane, is 10 mm - t/2 off the box.
    centre, axes, half = geo.blade_frames(0.0)[0]
    assert walls[0].signed_distance(centre + 0.01 * axes[:, 2]) == pytest.approx(0.01 - half[2], abs=1e-12)


def test_moving_wall_velocity_is_the_rigid_rotation():
    w = _core.WallPrimitive()
    w.rotation_centre = [0.1, 0.0, 0.0]
    w.angular_velocity = [0.0, 0.0, 10.0]
    np.testing.assert_allclose(w.velocity_at([0.3, 0.0, 0.05]), [0.0, 2.0, 0.0], atol=1e-12)


def test_set_wall_refuses_a_changed_shape_and_non_orthonormal_axes():
    scene = scene_mod.load(MIXER / "scene.json")
    from sphdem.liquid.build import make_simulation
    sim, _ = make_simulation(scene, blade_walls(scene))
    first = len(scene["walls"])
    w = blade_walls(scene)[0]
    w.axes = 2 * np.eye(3)
    with pytest.raises(_core.ParameterError, match="orthonormal"):
        sim.set_wall(first, w)
    w = blade_walls(scene)[0]
    w.shape = _core.WallPrimitive.Shape.plane
    with pytest.raises(_core.ParameterError, match="keeps its shape"):
        sim.set_wall(first, w)


def test_schedule_angle_is_the_integral_of_the_angular_velocity():
    s = BladeSchedule(omega=10.0, ramp_time=0.5, start_time=0.2, stop_time=3.0)
    assert s.angular_velocity(0.1) == 0 and s.angular_velocity(0.45) == pytest.approx(5.0)
    assert s.angular_velocity(1.0) == 10.0 and s.angular_velocity(3.5) == 0.0
    # The DEM's midpoint sum (omega at mid-step x dt) equals the analytic angle: exact on linear pieces.
    dt = 2.3e-5
    steps = int(2.0 / dt)
    t = np.arange(steps) * dt
    midpoint_sum = sum(s.angular_velocity(x + 0.5 * dt) for x in t) * dt
    assert midpoint_sum == pytest.approx(s.angle(steps * dt), abs=10 * 0.5 * 10.0 / 0.5 * dt * dt)
    assert s.angle(0.7) == pytest.approx(0.5 * 10 * 0.5)  # end of the ramp: omega T / 2
    assert s.angle(5.0) == pytest.approx(s.angle(3.0))


def test_table4_contact_values_are_refused_with_the_reason_and_the_remedy():
    with pytest.raises(scene_mod.SceneError) as err:
        scene_mod.load(MIXER / "scene_table4_contact.json")
    text = str(err.value)
    assert "dem.contact.normal_damping" in text and "over-damped" in text and "overlap_1pct" in text
    # Below critical damping, the same k_n is still refused at Table 3's dt, naming dem.dt and its limit.
    with pytest.raises(scene_mod.SceneError, match=r"dem\.dt = 5e-05 s is above t_c / 10 = 6\.\d+e-07 s"):
        scene_mod.load(MIXER / "scene_table4_contact.json", {"dem.contact.normal_damping": 100.0})


def test_overlap_rule_gives_one_percent_overlap_and_the_restitution():
    d, rho = 0.01, 1000.0
    c = resolve_contact({k: v[0] for k, v in CONTACT_SCHEMA.items()}, d, rho, tip_speed=1.92)
    m = c["sphere_mass"]
    # On a wall (m_eff = m) at the reference speed the overlap is 1 % of d, less the damping's share.
    overlap, _ = stepped_impact(m, c["normal_stiffness"], 0.0, 1.92, c["default_dt"] / 20)
    assert overlap / d == pytest.approx(0.01, rel=2e-3)
    # Two spheres (m_eff = m / 2): the damping of eq 11 gives back e = 0.8 when the contact is resolved
    # finely; at the default dt = t_c / 10 the explicit step returns e = 0.836 (documented bias).
    _, e = stepped_impact(0.5 * m, c["normal_stiffness"], c["normal_damping"], 1.0, c["default_dt"] / 20)
    assert e == pytest.approx(0.8, abs=0.005)
    _, e = stepped_impact(0.5 * m, c["normal_stiffness"], c["normal_damping"], 1.0, c["default_dt"])
    assert 0.8 < e < 0.86
    assert contact_time(c["normal_stiffness"], c["normal_damping"], 0.5 * m) == pytest.approx(c["contact_time"])
    # Over where in a step the contact begins (evenly spread in a run) the stepped restitution averages
    # to eq 11's e: the step's bias is a collision-to-collision scatter, largest when the contact begins
    # exactly at a step's start (the value above, the range's top). Finely stepped it is eq 11's e.
    fine = stepped_restitution(0.5 * m, c["normal_stiffness"], c["normal_damping"], c["contact_time"] / 200)
    assert fine["mean"] == pytest.approx(0.8, abs=1e-3) and fine["max"] - fine["min"] < 0.01
    for n, spread in ((10, (0.78, 0.84)), (5, (0.75, 0.90))):
        r = stepped_restitution(0.5 * m, c["normal_stiffness"], c["normal_damping"], c["contact_time"] / n)
        assert r["mean"] == pytest.approx(0.8, abs=0.004), n  # 0.799 and 0.802 measured
        assert spread[0] < r["min"] < 0.8 < r["max"] < spread[1], (n, r)
        assert r["max"] == pytest.approx(stepped_impact(0.5 * m, c["normal_stiffness"], c["normal_damping"], 1.0,
                                                        c["contact_time"] / n)[1])
    assert damping_from_restitution(1.0, 1.0, 1.0) == 0.0


def test_mixer_scene_derives_walls_liquid_and_refuses_derived_keys():
    scene = scene_mod.load(MIXER / "scene.json")
    m = scene["mixer"]
    names = [w["name"] for w in scene["walls"]]
    assert names == ["vessel", "floor", "lid"]
    assert scene["wall_model"]["type"] == "spring_dashpot"
    # Liquid content: count dx^3 / (count dx^3 + solid volume) = 0.094 to one particle.
    dx = scene["liquid"]["particle_spacing"]
    v_solid = m["solid_count"] * math.pi * m["solid_diameter"] ** 3 / 6
    count = scene["liquid"]["count"]
    assert abs(count * dx ** 3 / (count * dx ** 3 + v_solid) - 0.094) < dx ** 3 / v_solid
    raw = json.loads((MIXER / "scene.json").read_text())
    raw["walls"] = [{"plane": {"point": [0, 0, 0], "normal": [0, 0, 1]}}]
    with pytest.raises(scene_mod.SceneError, match="'walls' is derived"):
        scene_mod.validate(__import__("sphdem.scene.mixer_section", fromlist=["expand"]).expand(raw))
    with pytest.raises(scene_mod.SceneError, match="blade_rake_angle_deg"):
        scene_mod.load(MIXER / "scene.json", {"mixer.blade_rake_angle_deg": 180})
    with pytest.raises(scene_mod.SceneError, match="blade tip"):
        scene_mod.load(MIXER / "scene.json", {"mixer.blade_length": 0.199})


def test_fill_generates_non_overlapping_segregated_solids_clear_of_the_blades():
    m = mixer_defaults({"solid_diameter": 0.02, "solid_count": 2430})
    geo = MixerGeometry.from_scene(m)
    centres, species = fill_positions(m, geo)
    assert len(centres) == 2430
    from scipy.spatial import cKDTree  # noqa: python3-scipy comes with yade
    pairs = cKDTree(centres).query_pairs(0.02 * (1 - 1e-9))
    assert not pairs
    assert np.hypot(centres[:, 0], centres[:, 1]).max() + 0.01 < 0.2
    assert geo.distance_to_blades(centres, 0.0).min() > 0.01
    assert centres[:, 2].min() > 0.01
    assert np.array_equal(species, (centres[:, 0] >= 0).astype(np.int8))
    assert 0.4 < species.mean() < 0.6
    with pytest.raises(scene_mod.SceneError, match="only .* solids fit"):
        fill_positions(mixer_defaults({"solid_diameter": 0.02, "solid_count": 40000}), geo)


def test_a_study_runs_a_named_subset_of_its_cases():
    """sphdem study --cases: the named rows in the table's order; unknown names and a replicate without
    its original are refused by name (the scatter band is measured between the two)."""
    from sphdem import scene as scene_mod
    from sphdem.study import read_cases, select_cases
    cases = read_cases(REPO / "studies" / "mixer_viscosity" / "cases.csv")
    assert [c["case"] for c in select_cases(cases, ["nu_1", "nu_0.04"])] == ["nu_0.04", "nu_1"]
    assert select_cases(cases, None) == cases
    with pytest.raises(scene_mod.SceneError, match="'nu_7'"):
        select_cases(cases, ["nu_7"])
    with pytest.raises(scene_mod.SceneError, match="nu_0.2_seed2 needs its original"):
        select_cases(cases, ["nu_0.2_seed2"])
    assert len(select_cases(cases, ["nu_0.2", "nu_0.2_seed2"])) == 2


def test_a_solid_in_a_corner_of_the_dem_vessel_passes_the_start_check(tmp_path):
    # YADE's and LIGGGHTS' vessel is a polygon circumscribed about the liquid's cylinder: a settled solid
    # in one of its corners stands up to R (1/cos(pi/64) - 1) = 0.24 mm past the cylinder (measured: the
    # default fill put one 0.23 mm past it, 1.15 % of d, which the 1 % start check refused). The check
    # allows the corner, and no more.
    from sphdem.scene.solids_check import check_solids
    r_vessel, d = 0.2, 0.02
    geo = MixerGeometry.from_scene(scene_mod.load(MIXER / "scene.json")["mixer"])
    corner = geo.vessel_polygon(64)[0] - np.asarray(geo.axis_center[:2])
    direction = corner / np.linalg.norm(corner)
    excess = r_vessel * (1 / math.cos(math.pi / 64) - 1)
    z = geo.floor_z + 0.1

    def scene_with(rho_centre):
        centres = np.array([[*(np.asarray(geo.axis_center[:2]) + rho_centre * direction), z],
                            [geo.axis_center[0], geo.axis_center[1], z]])
        packing = tmp_path / f"bed_{rho_centre:.6f}.npz"
        np.savez(packing, centres=centres, radii=np.full(2, 0.5 * d), species=np.array([0, 1]))
        scene = scene_mod.load(MIXER / "scene.json", {"mixer.solid_count": 2, "mixer.packing_file": str(packing),
                                                      "mixer.liquid_content": 0.9})  # some liquid for 2 solids
        return scene, centres
    touching_the_corner = r_vessel + excess - 0.5 * d  # in the corner, touching both facets' planes
    check_solids(*scene_with(touching_the_corner), np.full(2, 0.5 * d))
    with pytest.raises(scene_mod.SceneError, match=r"wall 'vessel'.*mm more for the DEM's polygonal vessel"):
        check_solids(*scene_with(touching_the_corner + 0.02 * d), np.full(2, 0.5 * d))
