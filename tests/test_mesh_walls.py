"""Triangle-mesh walls (issue 15 item 1): the engine's TriangleMesh against the analytic walls it can stand
for, exactly where the mesh is exact (a box) and to its chord error where it is not (a cylinder), and the
liquid at rest in a mesh tank against the same tank of analytic walls."""
import math
import re
import struct

import numpy as np
import pytest

from sphdem import _core, verification
from sphdem.scene import SceneError
from sphdem.scene.mesh_file import read_stl
from sphdem.scene.wall_distance import box_outside_distance, signed_distances

SEGMENTS = 128
LO, HI = np.array([0.0, 0.0, 0.0]), np.array([0.1, 0.1, 0.3])


def box_mesh(lo, hi):
    """The 8 corners and 12 triangles of a box, facing outwards (counter-clockwise seen from outside)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    v = np.array([[x, y, z] for z in (lo[2], hi[2]) for y in (lo[1], hi[1]) for x in (lo[0], hi[0])])
    quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    t = [[a, b, c] for a, b, c, d in quads] + [[a, c, d] for a, b, c, d in quads]
    return v, np.array(t, np.int32)


def cylinder_mesh(radius, height, segments):
    """A closed cylinder on the z axis from 0 to height: side and both caps, facing outwards. Circumscribed:
    its faces touch the circle of `radius` (the vertices lie at radius / cos(pi / N)), so nothing of the
    circle is cut off (an inscribed polygon would cut the outer ring of a ring fill by up to its sagitta)."""
    phi = 2 * math.pi * (np.arange(segments) + 0.5) / segments
    ring = radius / math.cos(math.pi / segments) * np.stack([np.cos(phi), np.sin(phi)], axis=1)
    v = np.concatenate([np.c_[ring, np.zeros(segments)], np.c_[ring, np.full(segments, height)],
                        [[0, 0, 0], [0, 0, height]]])
    tris = []
    for k in range(segments):
        a, b = k, (k + 1) % segments
        tris += [[a, b, segments + b], [a, segments + b, segments + a],  # side
                 [2 * segments, b, a], [2 * segments + 1, segments + a, segments + b]]  # bottom, top
    return v, np.array(tris, np.int32)


def test_a_closed_box_mesh_is_the_exact_box():
    # Outside: the distance to the nearest point of the box (a face, edge or corner); inside: minus the
    # distance to the nearest face. Both are what box_outside gives, to round-off.
    v, t = box_mesh(LO, HI)
    mesh = _core.TriangleMesh(v, t)
    assert mesh.closed and mesh.triangle_count == 12
    assert mesh.enclosed_volume == pytest.approx(0.1 * 0.1 * 0.3, rel=1e-12)  # > 0: facing outwards
    points = np.random.default_rng(1).uniform([-0.2, -0.2, -0.2], [0.3, 0.3, 0.5], (4000, 3))
    exact = box_outside_distance(points, LO, HI)
    assert np.abs(mesh.signed_distances(points) - exact).max() < 1e-12
    # Turned round (a tank: the liquid inside), every sign flips.
    inside = _core.TriangleMesh(v, t[:, ::-1].copy())
    assert inside.enclosed_volume < 0
    assert np.abs(inside.signed_distances(points) + exact).max() < 1e-12


def test_a_capped_query_is_exact_near_the_surface_and_gives_the_side_beyond():
    v, t = box_mesh(LO, HI)
    mesh = _core.TriangleMesh(v, t)
    points = np.random.default_rng(2).uniform([-0.2, -0.2, -0.2], [0.3, 0.3, 0.5], (4000, 3))
    exact = box_outside_distance(points, LO, HI)
    capped = mesh.signed_distances(points, 0.02)
    near = np.abs(exact) <= 0.02
    assert near.any() and (~near).any()
    assert np.abs(capped[near] - exact[near]).max() < 1e-12
    assert np.all(capped[~near] == 0.02 * np.sign(exact[~near]))  # the parity of a ray's crossings


def test_a_cylinder_mesh_is_the_cylinder_to_its_chord_error():
    # The mesh is the circumscribed polygon: inside the circle the distance to the nearest face is
    # R - r cos(phi - phi_k), between R - r and R - r + R (1 - cos(pi / N)) (the sagitta).
    radius, height, n = 0.05, 0.3, 128
    v, t = cylinder_mesh(radius, height, n)
    tank = _core.TriangleMesh(v, t[:, ::-1].copy())
    assert tank.closed
    rng = np.random.default_rng(3)
    r, phi, z = radius * np.sqrt(rng.uniform(0, 1, 3000)), rng.uniform(0, 2 * math.pi, 3000), rng.uniform(0.1, 0.2, 3000)
    points = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    analytic = radius - r
    sagitta = radius * (1 - math.cos(math.pi / n))
    diff = tank.signed_distances(points) - analytic
    assert diff.min() >= -1e-15 and diff.max() <= sagitta * (1 + 1e-9), (diff.min(), diff.max(), sagitta)
    assert diff.max() > 0.5 * sagitta  # the chord error is there: the test would see a wrong face
    assert sagitta < 2e-5  # 15 um: well below the 10 mm spacing used below


def test_an_open_mesh_stands_for_a_plane_in_front_of_it():
    # Two triangles of a square, facing +z: above and below its middle, the distance is the plane's.
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    mesh = _core.TriangleMesh(v, np.array([[0, 1, 2], [0, 2, 3]], np.int32))
    assert not mesh.closed
    z = np.linspace(-0.2, 0.2, 9)
    points = np.stack([np.full_like(z, 0.4), np.full_like(z, 0.6), z], axis=1)
    assert np.abs(mesh.signed_distances(points) - z).max() < 1e-15


def test_stl_files_read_back_the_same_mesh(tmp_path):
    v, t = box_mesh(LO, HI)
    facets = v[t]
    binary = tmp_path / "box_binary.stl"
    with open(binary, "wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", len(facets)))
        for tri in facets:
            f.write(struct.pack("<3f", 0, 0, 0) + tri.astype("<f4").tobytes() + b"\0\0")
    ascii_ = tmp_path / "box_ascii.stl"
    ascii_.write_text("solid box\n" + "".join(
        "facet normal 0 0 0\n outer loop\n" + "".join(f"  vertex {x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in tri)
        + " endloop\nendfacet\n" for tri in facets) + "endsolid box\n")
    points = np.random.default_rng(4).uniform(-0.1, 0.4, (500, 3))
    for path in (binary, ascii_):
        vertices, triangles = read_stl(path)
        assert len(vertices) == 8 and len(triangles) == 12  # welded: the facets share the corners
        mesh = _core.TriangleMesh(vertices, triangles)
        assert mesh.closed
        # float32 corners in the binary file: 1e-8 m of the box's 0.1 m
        assert np.abs(mesh.signed_distances(points) - box_outside_distance(points, LO, HI)).max() < 1e-7


def mesh_tank(kind: str, **spec) -> dict:
    if kind == "box":
        v, t = box_mesh(LO, HI)
    else:
        v, t = cylinder_mesh(0.05, 0.3, SEGMENTS)
    return {"name": "tank", "mesh": {"vertices": v.tolist(), "triangles": t.tolist(), "liquid_side": "inside", **spec}}


@pytest.mark.parametrize("spec,message", [
    ({"triangles": [[0, 1, 2], [0, 0, 1]]}, "walls[0].mesh': parameter 'mesh triangle 1 area'"),
    ({"triangles": [[0, 1, 9]]}, "mesh triangle 0 vertex index' = 9: must lie in [0, 8)"),
    ({"liquid_side": "left"}, "'walls[0].mesh.liquid_side' = 'left': must be 'inside', 'outside' or 'both'"),
    ({"vertices": None}, "must give either 'stl' or both 'vertices' and 'triangles'"),
    ({"stl": "no_such.stl", "vertices": None, "triangles": None}, "'walls[0].mesh.stl' = 'no_such.stl': no such file"),
])
def test_bad_meshes_are_named(spec, message):
    from conftest import load_scene
    with pytest.raises(SceneError) as err:
        load_scene("hydrostatic", walls=[mesh_tank("box", **spec)])
    assert message in str(err.value)


def test_the_fill_sees_a_mesh_tank_as_its_analytic_walls():
    # Same liquid, same dummy particles, up to the corners of the dummy layers beyond any kernel's reach
    # (a box's exact distance rounds its corners; five planes leave them square).
    from conftest import load_scene
    from sphdem.liquid.build import make_particles
    planes = make_particles(load_scene("hydrostatic"))
    mesh = make_particles(load_scene("hydrostatic", walls=[mesh_tank("box")]))
    fluid = lambda p: p["position"][p["kind"] == 0]  # noqa: E731
    assert np.array_equal(fluid(planes), fluid(mesh))
    h = 0.013
    liquid = fluid(planes)
    near = {}
    for name, parts in (("planes", planes), ("mesh", mesh)):
        dummies = parts["position"][parts["kind"] != 0]
        gap = np.min(np.linalg.norm(dummies[:, None, :] - liquid[None, :, :], axis=2), axis=1)
        near[name] = {tuple(np.round(x, 9)) for x in dummies[gap < 2 * h]}
    mesh_dummies = {tuple(np.round(x, 9)) for x in mesh["position"][mesh["kind"] != 0]}
    plane_dummies = {tuple(np.round(x, 9)) for x in planes["position"][planes["kind"] != 0]}
    assert mesh_dummies < plane_dummies  # fewer: the rounded outer corners of the layers
    assert near["mesh"] == near["planes"]  # none of those within a kernel support of the liquid


@pytest.mark.parametrize("wall_model", ["dummy_particles", "spring_dashpot"])
def test_liquid_at_rest_in_a_mesh_box_holds_the_hydrostatic_pressure_of_the_analytic_box(tmp_path, wall_model):
    # 0.1 x 0.1 m tank, H = 0.2 m, dx = 10 mm, 0.3 s from a hydrostatic start: the probes on the axis of
    # the mesh tank (12 triangles, lid at 0.3 m) and of the five-plane tank agree within 1 % of rho g H.
    model = {"wall_model.type": wall_model}
    planes = verification.hydrostatic(0.01, 0.3, tmp_path, model, label="_planes")
    mesh = verification.hydrostatic(0.01, 0.3, tmp_path, {**model, "walls": [mesh_tank("box")]}, label="_mesh")
    assert planes["status"] == mesh["status"] == "completed"
    rho_g_h = 1000.0 * 9.81 * 0.2
    apart = np.abs(np.array(mesh["probe_pressure"]) - np.array(planes["probe_pressure"])).max() / rho_g_h
    assert apart < 0.01, (apart, mesh["probe_error_max"], planes["probe_error_max"])
    # Each touch of the mesh box is one of the planes' (one per face, in corners too): the same run to
    # round-off, with either wall model (measured: 1e-10 of rho g H).
    assert apart < 1e-6, apart


def test_a_mesh_cylinder_pushes_like_the_analytic_cylinder():
    # What the spring-dashpot law sees (TriangleMesh::contacts): at points inside the tank within the contact
    # radius of the side and the floor, the sum of overlap x normal over the touches against the floor plane's
    # and the cylinder's. The mesh's normal is its face's, off the radius by at most pi/N, and its gap is
    # larger by at most the sagitta, so they differ by at most r_c pi/N + sagitta; one touch per face (the
    # floor and the side in the bottom corner, never the side's neighbouring faces).
    radius, rc = 0.05, 0.005
    rng = np.random.default_rng(5)
    for n in (128, 1024):
        v, t = cylinder_mesh(radius, 0.3, n)
        tank = _core.TriangleMesh(v, t[:, ::-1].copy())
        worst, touches = 0.0, set()
        for _ in range(3000):
            r, phi, z = rng.uniform(radius - 2 * rc, radius - 1e-5), rng.uniform(0, 2 * math.pi), rng.uniform(1e-5, 2 * rc)
            x = np.array([r * math.cos(phi), r * math.sin(phi), z])
            got = tank.contacts(x, rc)
            touches.add(len(got))
            mesh_push = sum(((rc - gap) * normal for gap, normal in got), np.zeros(3))
            push = np.zeros(3)
            if z < rc:
                push += (rc - z) * np.array([0.0, 0.0, 1.0])
            if radius - r < rc:
                push -= (rc - (radius - r)) * np.array([math.cos(phi), math.sin(phi), 0.0])
            worst = max(worst, np.linalg.norm(mesh_push - push))
        bound = rc * math.pi / n + radius * (1 - math.cos(math.pi / n))
        assert worst <= bound, (n, worst, bound)
        assert worst > 0.3 * bound  # the bound is the chord's, not slack
        assert touches <= {0, 1, 2}, touches


def test_liquid_at_rest_in_a_mesh_cylinder_holds_the_pressure_of_the_analytic_cylinder(tmp_path):
    # A column of H = 0.2 m on rings in a cylinder of R = 0.05 m (spring-dashpot walls: the dummy particles of
    # an analytic cylinder are rings, a mesh's a lattice), the mesh a 128-gon touching the circle (chord error
    # 15 um), 0.3 s from a hydrostatic start. The contact radius is 0.45 dx, not the default dx/2: at dx/2 the
    # outer ring starts exactly at the contact radius, where the 15 um decide whether the dashpot acts from
    # the first step, and the two tanks' probes part by 4 % of rho g H in this transient (0.9 % at 0.45 dx;
    # the analytic tank itself is 13-15 % off hydrostatic at 0.3 s with spring-dashpot walls).
    column = {"liquid.regions": [{"cylinder": {"center": [0.05, 0.05, 0.0], "axis": [0, 0, 1], "radius": 0.05,
                                               "length": 0.2}}], "wall_model.type": "spring_dashpot",
              "wall_model.contact_radius": 0.0045}
    analytic = verification.hydrostatic(0.01, 0.3, tmp_path, {**column, "walls": [
        {"name": "floor", "plane": {"point": [0, 0, 0], "normal": [0, 0, 1]}},
        {"name": "side", "cylinder": {"center": [0.05, 0.05, 0.0], "axis": [0, 0, 1], "radius": 0.05}}]},
        label="_cylinder")
    mesh = verification.hydrostatic(0.01, 0.3, tmp_path, {**column, "walls": [
        mesh_tank("cylinder", offset=[0.05, 0.05, 0.0])]}, label="_mesh_cylinder")
    assert analytic["status"] == mesh["status"] == "completed"
    rho_g_h = 1000.0 * 9.81 * 0.2
    apart = np.abs(np.array(mesh["probe_pressure"]) - np.array(analytic["probe_pressure"])) / rho_g_h
    assert apart.max() < 0.01 and apart.mean() < 0.005, (apart.max(), apart.mean())


def test_a_turning_mesh_paddle_stirs_as_the_turning_box(tmp_path):
    # studies/rotating_paddle with its paddle (a box_outside turned by the blade schedule) given as a
    # 12-triangle mesh with the same rotation: the liquid outside a convex mesh touches it once, at the
    # nearest point, as it touches the analytic box, so the two runs are the same to round-off (measured:
    # 3e-17 m, 2e-16 m/s after 0.5 s, 950 steps). This is the rigid motion of a mesh (pose and omega x r).
    import json
    from pathlib import Path
    from conftest import REPO
    from sphdem import scene as scene_mod
    from sphdem.liquid.output import read_snapshots
    from sphdem.liquid.run import run_scene
    raw = json.loads((REPO / "studies" / "rotating_paddle" / "scene.json").read_text())
    raw["output"]["snapshot_interval"] = 0.25
    box = raw["walls"][3]
    v, t = box_mesh(box["box_outside"]["lo"], box["box_outside"]["hi"])
    last = {}
    for kind in ("box", "mesh"):
        if kind == "mesh":
            raw["walls"][3] = {"name": "paddle", "mesh": {"vertices": v.tolist(), "triangles": t.tolist()},
                               "rotation": box["rotation"]}
        out = Path(tmp_path) / f"{kind}.h5"
        assert run_scene(scene_mod.validate(raw), out, quiet=True)["status"] == "completed"
        snap = read_snapshots(out)[-1]
        order = np.argsort(snap["id"])
        last[kind] = (snap["time"], snap["position"][order], snap["velocity"][order])
    assert last["box"][0] == last["mesh"][0] >= 0.5
    assert np.abs(last["box"][1] - last["mesh"][1]).max() < 1e-12
    assert np.abs(last["box"][2] - last["mesh"][2]).max() < 1e-10


def test_an_open_drum_with_loose_caps_knows_inside_from_outside():
    # YADE's mill in miniature: a drum (side only, facing in) and two end caps that share no vertex with it
    # and stick out beyond it. Beyond a rim the pseudo-normal cannot tell the sides apart, and beside a
    # cap it puts the outside in front; the winding number does not: every point inside the drum is on the
    # liquid side, every point outside it (beside the caps, beyond the rims) is not.
    radius, length, n = 1.0, 1.0, 64
    v, t = cylinder_mesh(radius, length, n)
    side = t[np.all(t < 2 * n, axis=1)]  # the side's triangles only
    cap = radius * 1.5
    caps_v = np.array([[0, -cap, -cap], [0, cap, -cap], [0, cap, cap], [0, -cap, cap]], float)
    caps_v = np.concatenate([np.c_[caps_v[:, 1], caps_v[:, 2], np.zeros(4)],
                             np.c_[caps_v[:, 1], caps_v[:, 2], np.full(4, length)]])
    caps_t = np.array([[0, 1, 2], [0, 2, 3], [4, 6, 5], [4, 7, 6]]) + len(v)  # bottom faces +z, top faces -z
    vertices = np.concatenate([v, caps_v])
    triangles = np.concatenate([side[:, ::-1], caps_t]).astype(np.int32)  # the side turned to face in
    drum = _core.TriangleMesh(vertices, np.ascontiguousarray(triangles))
    assert not drum.closed
    rng = np.random.default_rng(7)
    points = rng.uniform([-1.6, -1.6, -0.3], [1.6, 1.6, 1.3], (3000, 3))
    r = np.hypot(points[:, 0], points[:, 1])
    inside = (r < radius * math.cos(math.pi / n) - 1e-6) & (points[:, 2] > 1e-6) & (points[:, 2] < length - 1e-6)
    outside = (r > radius + 1e-6) | (points[:, 2] < -1e-6) | (points[:, 2] > length + 1e-6)
    # Within the cap (0.05 m here, a few dummy layers in a fill) the side is the nearest face's: the space
    # just beside a loose cap is in front of it. Beyond, the winding number's.
    d = drum.signed_distances(points, 0.05)
    far = np.abs(d) == 0.05
    assert far.sum() > 2000
    assert np.all(d[inside] > 0), int((d[inside] <= 0).sum())
    # Between the caps' overhangs (outside the drum, between the two plates) the surfaces do enclose the
    # space from two sides: the winding number is near -1 there, as inside. Elsewhere outside: not liquid.
    overhang = (r > radius) & (points[:, 2] > 0) & (points[:, 2] < length) & np.all(np.abs(points[:, :2]) < cap, axis=1)
    clear = outside & far & ~overhang
    assert clear.sum() > 500 and np.all(d[clear] < 0), int((d[clear] >= 0).sum())


def test_a_sheet_is_a_plate_of_its_thickness_seen_from_both_sides():
    # Two triangles on z = 0 as a 4 mm sheet (a blade the DEM sees as its mid-plane) against the analytic
    # 4 mm box: the same exact distance wherever the nearest point lies on a face (|x|, |y| within the
    # plate), from above and from below. Beyond a rim the sheet is rounded: it reaches half its thickness
    # h past the mid-surface's edge, where the box ends at the edge, so there it is up to h nearer.
    half = 0.002
    v = np.array([[-0.05, -0.05, 0], [0.05, -0.05, 0], [0.05, 0.05, 0], [-0.05, 0.05, 0.0]])
    sheet = _core.TriangleMesh(v, np.array([[0, 1, 2], [0, 2, 3]], np.int32), sheet_thickness=2 * half)
    assert sheet.sheet_thickness == 2 * half
    rng = np.random.default_rng(2)
    faces = rng.uniform([-0.05, -0.05, -0.02], [0.05, 0.05, 0.02], (2000, 3))
    faces = faces[np.abs(faces[:, 2]) > half]
    box = lambda p: box_outside_distance(p, [-0.05, -0.05, -half], [0.05, 0.05, half])  # noqa: E731
    assert np.abs(sheet.signed_distances(faces) - box(faces)).max() < 1e-15
    rims = rng.uniform([0.05, -0.04, -0.01], [0.06, 0.04, 0.01], (500, 3))
    gap = sheet.signed_distances(rims) - box(rims)
    assert gap.max() < 1e-15 and gap.min() >= -half - 1e-15 and gap.min() < -0.9 * half
    inside = np.array([[0.0, 0.0, 0.0005], [0.01, 0.0, -0.001]])  # within the plate: penetrated
    assert sheet.signed_distances(inside) == pytest.approx([-0.0015, -0.001], abs=1e-15)
    (above,), (below,) = sheet.contacts(np.array([0, 0, 0.005]), 0.004), sheet.contacts(np.array([0, 0, -0.005]), 0.004)
    assert above[0] == pytest.approx(0.003) and below[0] == pytest.approx(0.003)
    assert above[1].tolist() == [0, 0, 1] and below[1].tolist() == [0, 0, -1]  # pushed away on either side
    assert sheet.signed_distances(np.array([[0, 0, 0.5]]), 0.01)[0] == 0.01  # beyond the cap: liquid


@pytest.mark.parametrize("mesh,wall_model,message", [
    ({"liquid_side": "both"}, "spring_dashpot", "'walls[0].mesh.thickness' = 0.0: must be > 0 [m] with liquid_side 'both'"),
    ({"thickness": 0.004}, "spring_dashpot", "'walls[0].mesh.thickness' = 0.004: must be > 0 [m] with liquid_side 'both' (a sheet), and 0 otherwise"),
    ({"liquid_side": "both", "thickness": 0.004}, "dummy_particles", "a sheet ('tank', liquid_side 'both') needs 'spring_dashpot'"),
])
def test_bad_sheets_are_named(mesh, wall_model, message):
    from conftest import REPO
    import json
    from sphdem import scene as scene_mod
    raw = json.loads((REPO / "studies" / "hydrostatic" / "scene.json").read_text())
    wall = mesh_tank("box")
    wall["mesh"].update(mesh)
    raw["walls"] = [wall]
    raw["wall_model"] = {"type": wall_model}
    with pytest.raises(SceneError, match=re.escape(message)):
        scene_mod.validate(raw)


def spin_up_scene(wall_model: str, omega: float = 2.0) -> dict:
    """A closed mesh drum (R = 50 mm, 30 mm high, 128 faces) full of a viscous liquid (nu = 0.01 m^2/s, no
    gravity), turning about its axis at omega from t = 0."""
    v, t = cylinder_mesh(0.05, 0.03, SEGMENTS)
    return {"name": "spin_up", "liquid": {"rest_density": 1000.0, "sound_speed": 2.0, "kinematic_viscosity": 0.01,
            "particle_spacing": 0.005, "smoothing_length_factor": 1.3,
            "regions": [{"cylinder": {"center": [0, 0, 0], "axis": [0, 0, 1], "radius": 0.05, "length": 0.03}}]},
            "walls": [{"name": "drum", "mesh": {"vertices": v.tolist(), "triangles": t.tolist(), "liquid_side": "inside"},
                       "rotation": {"centre": [0, 0, 0], "axis": [0, 0, 1], "omega": omega}}],
            "wall_model": {"type": wall_model}, "domain": {"lo": [-0.06, -0.06, -0.02], "hi": [0.06, 0.06, 0.05]},
            "gravity": [0, 0, 0], "time": {"end": 0.2}, "output": {"series_interval": 0.01, "snapshot_interval": 0.1}}


def test_a_turning_drum_with_dummy_particles_spins_its_liquid_up_to_solid_body_rotation(tmp_path):
    # The dummy particles behind a turning mesh turn with it and carry its velocity into the no-slip terms
    # (sphdem/liquid/wall_dummies.py). Spin-up from rest takes about R^2 / (nu j1^2) = 0.017 s, so by
    # 0.2 s the liquid turns as a solid body, u_theta = omega r. Measured at dx = 5 mm (R / dx = 10),
    # 0.1 < r / R < 0.9: mean +0.99 % of omega R, largest 3.2 %; the near-wall extrapolation 2 u_wall - u
    # is exact for a linear field across a plane wall and O(dx / R) off on a curved one (dx = 2.5 mm: see
    # docs/validation.md). Spring-dashpot walls push along the normal only: the liquid stays at rest.
    from sphdem import scene as scene_mod
    from sphdem.liquid.output import read_snapshots
    from sphdem.liquid.run import run_scene
    omega, radius = 2.0, 0.05
    for model in ("dummy_particles", "spring_dashpot"):
        out = tmp_path / f"{model}.h5"
        assert run_scene(scene_mod.validate(spin_up_scene(model, omega)), out, quiet=True)["status"] == "completed"
        snap = read_snapshots(out)[-1]
        assert snap["time"] >= 0.2 - 1e-9
        x, u = snap["position"], snap["velocity"]
        r = np.hypot(x[:, 0], x[:, 1])
        u_theta = (x[:, 0] * u[:, 1] - x[:, 1] * u[:, 0]) / np.maximum(r, 1e-12)
        inner = (r > 0.1 * radius) & (r < 0.9 * radius)
        error = (u_theta[inner] - omega * r[inner]) / (omega * radius)
        if model == "dummy_particles":
            assert abs(error.mean()) < 0.02 and np.abs(error).max() < 0.05, (error.mean(), np.abs(error).max())
        else:
            assert np.abs(u_theta).max() < 0.01 * omega * radius
