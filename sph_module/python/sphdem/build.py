"""Turns a validated scene into particles and an engine configuration.

Liquid particles sit on a simple cubic lattice of spacing dx aligned with the domain's lower corner
(points at lo + (i + 1/2) dx), so a plane wall through a lattice face is exactly dx/2 from the first
layer. Dummy wall particles continue the same lattice behind the walls.
"""
from __future__ import annotations

import math

import numpy as np

from sphdem import _core
from sphdem.scene import SceneError

FLUID, BOUNDARY = 0, 1


def lattice_kernel_sum(dx: float, h: float) -> float:
    """sum_j W(|x_i - x_j|) over a full cubic lattice [1/m^3]; m = rho0 / this makes the summation
    density of an interior particle exactly rho0 at rest, so a still liquid starts without pressure noise."""
    reach = int(math.ceil(2 * h / dx))
    ii = np.arange(-reach, reach + 1) * dx
    gx, gy, gz = np.meshgrid(ii, ii, ii, indexing="ij")
    r = np.sqrt(gx * gx + gy * gy + gz * gz).ravel()
    return float(sum(_core.kernel_value(float(v), h) for v in r if v < 2 * h))


def wall_primitive(wall: dict) -> _core.WallPrimitive:
    w = _core.WallPrimitive()
    w.name = wall["name"]
    if "plane" in wall:
        w.shape = _core.WallPrimitive.Shape.plane
        w.point = np.array(wall["plane"]["point"])
        w.normal = np.array(wall["plane"]["normal"])
    else:
        w.shape = _core.WallPrimitive.Shape.cylinder_inside
        w.point = np.array(wall["cylinder"]["center"])
        w.normal = np.array(wall["cylinder"]["axis"])
        w.radius = wall["cylinder"]["radius"]
    return w


def signed_distances(points: np.ndarray, walls: list[dict]) -> np.ndarray:
    """(n_points, n_walls) signed distances [m], positive on the liquid side."""
    out = np.empty((len(points), len(walls)))
    for k, wall in enumerate(walls):
        if "plane" in wall:
            p, n = np.array(wall["plane"]["point"]), np.array(wall["plane"]["normal"])
            out[:, k] = (points - p) @ n
        else:
            c, a, R = np.array(wall["cylinder"]["center"]), np.array(wall["cylinder"]["axis"]), wall["cylinder"]["radius"]
            rel = points - c
            radial = rel - np.outer(rel @ a, a)
            out[:, k] = R - np.linalg.norm(radial, axis=1)
    return out


def _lattice(lo, hi, origin, dx) -> np.ndarray:
    """Lattice points origin + (i + 1/2) dx that fall inside [lo, hi)."""
    axes = []
    for a in range(3):
        i0 = math.floor((lo[a] - origin[a]) / dx - 0.5)
        i1 = math.ceil((hi[a] - origin[a]) / dx - 0.5)
        pts = origin[a] + (np.arange(i0, i1 + 1) + 0.5) * dx
        axes.append(pts[(pts >= lo[a] - 1e-9 * dx) & (pts < hi[a] - 1e-9 * dx)])
    g = np.meshgrid(*axes, indexing="ij")
    return np.stack([x.ravel() for x in g], axis=1)


def _inside_region(points: np.ndarray, region: dict) -> np.ndarray:
    if "box" in region:
        lo, hi = np.array(region["box"]["lo"]), np.array(region["box"]["hi"])
        return np.all((points >= lo) & (points <= hi), axis=1)
    c = np.array(region["cylinder"]["center"])
    a = np.array(region["cylinder"]["axis"])
    rel = points - c
    along = rel @ a
    radial = np.linalg.norm(rel - np.outer(along, a), axis=1)
    return (along >= 0) & (along <= region["cylinder"]["length"]) & (radial <= region["cylinder"]["radius"])


def hydrostatic_compression(points: np.ndarray, scene: dict, dx: float) -> np.ndarray:
    """Moves liquid particles along gravity so each layer has the density of its hydrostatic pressure.

    With s the height above the liquid's base s0 on the uniform lattice, the liquid mass above a
    particle fixes its pressure, P = rho0 g (H - s) (H: lattice top + dx/2). Tait gives rho(P), and the
    compressed height is s'(s) = s0 + int_s0^s rho0/rho ds, which has the closed form used below.
    One free surface at the top of the liquid is assumed (true for the box and cylinder fills here)."""
    g = np.array(scene["gravity"])
    g_norm = float(np.linalg.norm(g))
    if g_norm == 0 or len(points) == 0:
        return points
    up = -g / g_norm
    liq = scene["liquid"]
    stiffness = liq["sound_speed"] ** 2 * liq["rest_density"] / 7.0
    a = liq["rest_density"] * g_norm / stiffness
    s = points @ up
    s0, top = s.min() - 0.5 * dx, s.max() + 0.5 * dx
    compressed = s0 + 7.0 / (6.0 * a) * ((1 + a * (top - s0)) ** (6 / 7) - (1 + a * (top - s)) ** (6 / 7))
    return points + np.outer(compressed - s, up)


def _outside_solids(points: np.ndarray, scene: dict) -> np.ndarray:
    """Drops liquid lattice points inside a solid sphere (liquid and solids share the space between
    spheres, so only the spheres' own volume is excluded)."""
    from sphdem.solids import sphere_list

    centres, radii = sphere_list(scene)
    if len(radii) == 0:
        return points
    keep = np.ones(len(points), bool)
    for c, r in zip(centres, radii):  # per sphere, on the points of its bounding box only
        near = np.flatnonzero(np.all(np.abs(points - c) < r, axis=1))
        keep[near[np.linalg.norm(points[near] - c, axis=1) < r]] = False
    return points[keep]


def engine_domain(scene: dict) -> tuple[list, list]:
    """The engine's box: the scene's domain grown on solid sides to hold the dummy layers."""
    dx = scene["liquid"]["particle_spacing"]
    grow = (scene["wall_model"]["layers"] + 1) * dx if scene["wall_model"]["type"] == "dummy_particles" else dx
    lo, hi = list(scene["domain"]["lo"]), list(scene["domain"]["hi"])
    for a in range(3):
        if not scene["domain"]["periodic"][a]:
            lo[a] -= grow
            hi[a] += grow
    return lo, hi


def make_particles(scene: dict) -> dict:
    """Liquid and dummy particles: arrays position, velocity, mass, kind, id (numpy)."""
    liq = scene["liquid"]
    dx = liq["particle_spacing"]
    h = liq["smoothing_length_factor"] * dx
    origin = scene["domain"]["lo"]
    walls = scene["walls"]

    candidates = _lattice(scene["domain"]["lo"], scene["domain"]["hi"], origin, dx)
    in_region = np.zeros(len(candidates), bool)
    for region in liq["regions"]:
        in_region |= _inside_region(candidates, region)
    liquid = candidates[in_region]
    if walls:
        # A lattice point closer than dx/2 to a wall would overlap it; keep the liquid fully inside.
        liquid = liquid[np.all(signed_distances(liquid, walls) >= 0.5 * dx * (1 - 1e-9), axis=1)]
    if len(liquid) == 0:
        raise SceneError("liquid.regions produce no particles inside the walls and domain "
                         f"(particle_spacing = {dx} m)")

    liquid = _outside_solids(liquid, scene)
    if liq["hydrostatic_start"]:
        liquid = hydrostatic_compression(liquid, scene, dx)
    parts = [liquid]
    kinds = [np.full(len(liquid), FLUID, np.uint8)]
    if walls and scene["wall_model"]["type"] == "dummy_particles":
        lo, hi = engine_domain(scene)
        grid = _lattice(lo, hi, origin, dx)
        depth = -signed_distances(grid, walls).min(axis=1)
        layers = scene["wall_model"]["layers"]
        # Behind at least one wall, within the dummy thickness, and near enough the liquid region to
        # matter (within the kernel support of the scene's domain box).
        dom_lo = np.array(scene["domain"]["lo"]) - 2 * h
        dom_hi = np.array(scene["domain"]["hi"]) + 2 * h
        near = np.all((grid >= dom_lo) & (grid <= dom_hi), axis=1)
        dummies = grid[(depth > 0) & (depth <= layers * dx * (1 + 1e-9)) & near]
        parts.append(dummies)
        kinds.append(np.full(len(dummies), BOUNDARY, np.uint8))

    position = np.concatenate(parts)
    kind = np.concatenate(kinds)
    n = len(position)
    mass = np.full(n, liq["rest_density"] / lattice_kernel_sum(dx, h))
    velocity = np.zeros((n, 3))
    velocity[kind == FLUID] = liq["initial_velocity"]
    return {"position": position, "velocity": velocity, "mass": mass, "kind": kind,
            "id": np.arange(n, dtype=np.int64), "smoothing_length": h}


def make_config(scene: dict, particles: dict) -> _core.SimulationConfig:
    liq = scene["liquid"]
    dx = liq["particle_spacing"]
    cfg = _core.SimulationConfig()
    f = cfg.fluid
    f.rest_density = liq["rest_density"]
    f.sound_speed = liq["sound_speed"]
    f.kinematic_viscosity = liq["kinematic_viscosity"]
    f.smoothing_length = particles["smoothing_length"]
    f.artificial_viscosity = liq["artificial_viscosity"]
    f.clamp_negative_pressure = liq["clamp_negative_pressure"]
    cfg.fluid = f

    d = cfg.domain
    d.lo, d.hi = engine_domain(scene)
    d.periodic = scene["domain"]["periodic"]
    cfg.domain = d
    cfg.gravity = scene["gravity"]
    cfg.body_force = scene["body_force"]
    cfg.walls = [wall_primitive(w) for w in scene["walls"]]

    wm = scene["wall_model"]
    if wm["type"] == "spring_dashpot" and scene["walls"]:
        law = _core.WallContactLaw()
        m = float(particles["mass"][0])
        law.stiffness = wm["stiffness"] or 0.5 * liq["rest_density"] * liq["sound_speed"] ** 2 * dx
        e = wm["restitution"]
        # eq 11 with m_eff = m for a wall: c_n = 2 sqrt(m k) |ln e| / sqrt(ln^2 e + pi^2)
        law.damping = 2 * math.sqrt(m * law.stiffness) * abs(math.log(e)) / math.sqrt(math.log(e) ** 2 + math.pi ** 2)
        law.contact_radius = wm["contact_radius"] or 0.5 * dx
        cfg.wall_contact = law

    t = cfg.time
    t.courant = scene["time"]["courant"]
    t.fixed_dt = 0.0 if scene["time"]["dt"] == "auto" else scene["time"]["dt"]
    if scene["time"]["max_dt"] is not None:
        t.max_dt = scene["time"]["max_dt"]
    cfg.time = t
    lim = cfg.limits
    lim.max_density_ratio = scene["stability"]["max_density_ratio"]
    lim.max_mach = scene["stability"]["max_mach"]
    cfg.limits = lim
    return cfg


def make_simulation(scene: dict):
    """(Simulation, particles dict) for a validated scene."""
    particles = make_particles(scene)
    cfg = make_config(scene, particles)
    sim = _core.Simulation(particles["position"], particles["velocity"], particles["mass"],
                           particles["kind"], particles["id"], cfg)
    return sim, particles
