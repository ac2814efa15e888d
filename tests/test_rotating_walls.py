"""A box wall that turns on a schedule (scene key walls[k].rotation; studies/rotating_paddle): the
engine's wall follows the schedule's angle and angular velocity, no liquid gets into the paddle while it
turns, and it stirs the liquid its way; the mixer's blades use the same mechanism. (The wall model here,
spring-dashpot, is not free-slip for the viscous term: a liquid set in rigid rotation in the same
cylinder without the paddle spins down within 0.2 s, so the stirred state is not rigid rotation and is
not compared with one.)"""
import math

import numpy as np
import pytest

from conftest import load_scene
from sphdem.liquid.build import make_simulation
from sphdem.scene.rotation_schedule import BladeSchedule
from sphdem.liquid.output import read_snapshots
from sphdem.liquid.run import run_scene
from sphdem.scene import SceneError
from sphdem.liquid.wall_motion import RotatingWalls


def test_the_engines_wall_follows_the_schedule():
    scene = load_scene("rotating_paddle")
    sim, _ = make_simulation(scene)
    moving = RotatingWalls(scene)
    schedule = BladeSchedule(2.0, 0.1, 0.0)
    for t in (0.0, 0.05, 0.1, 0.37):
        moving.place(sim, t)
        w = sim.config.walls[3]
        theta = schedule.angle(t)
        assert np.allclose(np.asarray(w.axes)[:, 0], [math.cos(theta), math.sin(theta), 0.0], atol=1e-12)
        assert np.allclose(np.asarray(w.angular_velocity), [0, 0, schedule.angular_velocity(t)], atol=1e-12)
        assert np.allclose(np.asarray(w.point), [0, 0, 0.025], atol=1e-12)  # the paddle turns about its centre line


def _paddle_frame(x, t):
    theta = BladeSchedule(2.0, 0.1, 0.0).angle(t)
    c, s = math.cos(theta), math.sin(theta)
    return np.stack([c * x[:, 0] + s * x[:, 1], -s * x[:, 0] + c * x[:, 1], x[:, 2] - 0.025], axis=1)


@pytest.fixture(scope="module")
def stirred(tmp_path_factory):
    out = tmp_path_factory.mktemp("paddle") / "paddle.h5"
    assert run_scene(load_scene("rotating_paddle"), out, quiet=True)["status"] == "completed"
    return read_snapshots(out)


def test_no_liquid_gets_into_the_turning_paddle(stirred):
    # Half sizes 35 x 4 x 21 mm; a particle more than a quarter spacing (1.25 mm) inside a face would mean
    # the contact acts on a pose the paddle no longer has.
    for snap in stirred:
        local = np.abs(_paddle_frame(snap["position"], snap["time"]))
        inside = np.all(local < np.array([0.035, 0.004, 0.021]) - 0.00125, axis=1)
        assert not inside.any(), (snap["time"], int(inside.sum()))


def test_the_paddle_stirs_the_liquid_its_way(stirred):
    # The liquid's angular momentum about the axis, over that of rigid rotation with the paddle: it
    # follows the paddle's sense and reaches a lasting share (measured 0.03 at the end of the ramp, 0.27
    # at 0.2 s, 0.53-0.56 from 0.3 s on: the paddle's drive against the walls' drag).
    share = []
    for snap in stirred[1:]:
        x, v = snap["position"], snap["velocity"]
        share.append((x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]).sum() / (2.0 * (x[:, 0] ** 2 + x[:, 1] ** 2).sum()))
    assert all(s > 0 for s in share)
    assert 0.4 < np.mean(share[-4:]) < 0.8


def test_only_a_box_or_mesh_may_rotate():
    with pytest.raises(SceneError, match="only a box_outside or mesh wall without a velocity may rotate"):
        load_scene("rotating_paddle", walls=[{"plane": {"point": [0, 0, 0], "normal": [0, 0, 1]},
                                              "rotation": {"centre": [0, 0, 0], "omega": 1.0}}])


def test_a_turning_paddle_carries_its_dummy_particles_with_its_velocity():
    # With dummy-particle walls the paddle's dummies (those lying deepest behind it) turn with it: after
    # 300 steps they are inside the paddle at its pose, at the places the rotation takes them, with the
    # velocity omega x r (sphdem/liquid/wall_dummies.py), and no liquid is inside it.
    from sphdem.liquid.build import FLUID, make_simulation
    from sphdem.liquid.wall_motion import RotatingWalls, rotation_matrix
    from sphdem.scene.wall_distance import box_outside_distance
    scene = load_scene("rotating_paddle", wall_model__type="dummy_particles")
    box = scene["walls"][3]["box_outside"]
    sim, particles = make_simulation(scene)
    walls = RotatingWalls(scene)
    walls.place(sim, 0.0)
    ids = np.asarray(sim.id)
    inside0 = box_outside_distance(particles["position"], box["lo"], box["hi"]) < 0
    carried = np.flatnonzero(inside0 & (particles["kind"] != FLUID))
    assert len(carried) > 50
    walls.advance(sim, 1.0, 300)
    t = sim.time
    schedule = walls.walls[0][6]
    turn = rotation_matrix(np.array([0.0, 0.0, 1.0]), schedule.angle(t))
    slot = np.empty(len(ids), np.int64)
    slot[np.asarray(sim.id)] = np.arange(len(ids))
    x, v = np.asarray(sim.position)[slot[carried]], np.asarray(sim.velocity)[slot[carried]]
    assert schedule.angle(t) > 0.05
    assert np.abs(x - particles["position"][carried] @ turn.T).max() < 1e-12
    omega = np.array([0.0, 0.0, schedule.angular_velocity(t)])
    assert np.abs(v - np.cross(omega, x)).max() < 1e-12
    fluid = np.asarray(sim.kind) == FLUID
    local = np.asarray(sim.position)[fluid] @ turn  # back into the paddle's frame at t = 0
    assert box_outside_distance(local, box["lo"], box["hi"]).min() > 0


def test_the_mixers_blades_are_rotating_walls_on_the_blade_schedule():
    # The mixer's blades are one use of the same mechanism: turned from their start pose about the
    # vessel axis, they stand where the blade geometry puts them at the schedule's angle (to round-off).
    from sphdem.mixer.fluid_side import blade_walls
    from sphdem.scene.mixer_geometry import MixerGeometry
    scene = load_scene("mixer")
    geo, schedule = MixerGeometry.from_scene(scene["mixer"]), BladeSchedule.from_scene(scene["mixer"])
    rotor = RotatingWalls.about_axis(list(enumerate(blade_walls(scene))), geo.axis_point, [0, 0, 1], schedule,
                                     schedule.initial_angle)

    class Recorder:
        walls = {}

        def set_wall(self, index, w):
            self.walls[index] = (np.array(w.point), np.array(w.axes), np.array(w.angular_velocity))

    seen = Recorder()
    for t in (0.0, 0.3, 1.0, 2.2):
        rotor.place(seen, t)
        for k, (centre, axes, _) in enumerate(geo.blade_frames(schedule.angle(t))):
            point, turned, omega = seen.walls[k]
            assert np.abs(point - centre).max() < 1e-12 and np.abs(turned - axes).max() < 1e-12
            assert omega[2] == schedule.angular_velocity(t)
