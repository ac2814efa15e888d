"""Turns a validated scene into particles and an engine configuration.

Liquid particles sit on a simple cubic lattice of spacing dx aligned with the domain's lower corner
(points at lo + (i + 1/2) dx), so a plane wall through a lattice face is exactly dx/2 from the first
layer. Dummy wall particles continue the same lattice behind the walls.
"""
from __future__ import annotations

import functools
import json
import math

import numpy as np

from sphdem import _core
from sphdem.liquid import wall_dummies
from sphdem.liquid.fill_mass import ring_fill_masses
from sphdem.liquid.wall_particles import dummy_particles, ring_fill
from sphdem.scene import SceneError
from sphdem.scene.mesh_file import engine_mesh
from sphdem.scene.schema import PAIR_TERM_PARAMETERS
from sphdem.scene.solids import sphere_list
from sphdem.scene.solids_check import check_solids
from sphdem.scene.wall_distance import box_outside_distance, signed_distances  # noqa: F401 (used here and re-exported)

FLUID, BOUNDARY, SLIDING_BOUNDARY = 0, 1, 2  # ParticleKind (particle_arrays.hpp)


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
    elif "box_outside" in wall:
        lo, hi = np.array(wall["box_outside"]["lo"]), np.array(wall["box_outside"]["hi"])
        w.shape = _core.WallPrimitive.Shape.box_outside
        w.point = 0.5 * (lo + hi)
        w.half_size = 0.5 * (hi - lo)
    elif "mesh" in wall:  # its vertices are in scene coordinates: its own frame is the scene's
        w.shape = _core.WallPrimitive.Shape.mesh
        w.mesh = engine_mesh(wall["mesh"])
    else:
        w.shape = _core.WallPrimitive.Shape.cylinder_inside
        w.point = np.array(wall["cylinder"]["center"])
        w.normal = np.array(wall["cylinder"]["axis"])
        w.radius = wall["cylinder"]["radius"]
    if "velocity" in wall:
        w.velocity = np.array(wall["velocity"])
    return w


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


def hydrostatic_reference(points: np.ndarray, scene: dict, dx: float) -> tuple[float, float] | None:
    """(base s0, free surface top) of the liquid along -gravity, from its uncompressed lattice."""
    g = np.array(scene["gravity"])
    if not np.linalg.norm(g) or len(points) == 0:
        return None
    s = points @ (-g / np.linalg.norm(g))
    return float(s.min() - 0.5 * dx), float(s.max() + 0.5 * dx)


def tait_stiffness(liquid: dict) -> float:
    """B = c0^2 rho0 / gamma [Pa] of eq 5 (gamma = 7, as tait_eos.hpp)."""
    return liquid["sound_speed"] ** 2 * liquid["rest_density"] / 7.0


def start_density(points: np.ndarray, scene: dict, reference) -> np.ndarray:
    """The density [kg/m^3] each liquid particle of the uncompressed fill starts with when the density is
    integrated (liquid.density.method = 'continuity'): rho0, or with liquid.hydrostatic_start the Tait
    density of the hydrostatic pressure rho0 g (top - s) that hydrostatic_compression() builds the fill
    for. (Summation derives the density from the positions and masses and ignores this.)"""
    liq = scene["liquid"]
    rho0 = liq["rest_density"]
    g_norm = float(np.linalg.norm(scene["gravity"]))
    if not liq["hydrostatic_start"] or reference is None or g_norm == 0:
        return np.full(len(points), rho0)
    depth = np.clip(reference[1] - points @ (-np.array(scene["gravity"]) / g_norm), 0.0, None)
    return rho0 * (1.0 + rho0 * g_norm * depth / tait_stiffness(liq)) ** (1.0 / 7.0)


def hydrostatic_compression(points: np.ndarray, scene: dict, dx: float, reference=None) -> np.ndarray:
    """Moves particles along gravity so each layer has the density of its hydrostatic pressure.

    With s the height above the liquid's base s0 on the uniform lattice, the liquid mass above a
    particle fixes its pressure, P = rho0 g (H - s) (H: lattice top + dx/2). Tait gives rho(P), and the
    compressed height is s'(s) = s0 + int_s0^s rho0/rho ds, which has the closed form used below. The
    same map applied below the base (wall particles under the floor) continues the pressure
    downwards; above the free surface (wall particles beside air) it is a rigid shift. One free
    surface at the top of the liquid is assumed (true for the box and cylinder fills here)."""
    g = np.array(scene["gravity"])
    g_norm = float(np.linalg.norm(g))
    reference = reference or hydrostatic_reference(points, scene, dx)
    if g_norm == 0 or len(points) == 0 or reference is None:
        return points
    up = -g / g_norm
    liq = scene["liquid"]
    a = liq["rest_density"] * g_norm / tait_stiffness(liq)
    s0, top = reference

    def mapped(s):
        return s0 + 7.0 / (6.0 * a) * ((1 + a * (top - s0)) ** (6 / 7) - (1 + a * (top - s)) ** (6 / 7))

    s = points @ up
    compressed = np.where(s <= top, mapped(np.minimum(s, top)), s + mapped(top) - top)
    return points + np.outer(compressed - s, up)


def _outside_solids(points: np.ndarray, scene: dict) -> tuple[np.ndarray, np.ndarray]:
    """Removes the liquid that the solids displace (liquid and solids share the space between spheres):
    the points kept and the liquid fraction of each (its mass is that fraction of a full particle's).

    Single spheres ('solids.spheres'), finite-volume spheres (coupling.sphere_model, the default): each
    point keeps the liquid fraction 1 - f of its lattice cell (f: the part of the cell inside spheres,
    by 8^3 sub-points), and points with less than 5 % are dropped. So the liquid removed is the sphere's
    volume to about 1 %, also for R < dx where no lattice point lies inside the sphere; dropping whole
    points instead removes 0 or dx^3 for a sphere of 0.52 dx^3 and leaves the liquid around it strained
    (measured: +7 % buoyancy at R = 0.5 dx with no point inside). Point spheres (eq 15 as printed): the
    lattice points inside a sphere are dropped.
    Sphere lattices (porous blocks, 'solids.lattices'): a point is kept when the liquid fraction
    1 - f of its cell exceeds an ordered-dither threshold (f: solid fraction of the cell). Dropping only
    the points inside spheres would work for dx << R, but at dx ~ R the two lattices beat against each
    other: whole regions of the block keep all their points and others none, and eq 15 then starts the
    block at up to 1.5 rho0. The dither keeps the liquid volume of every 2 x 2 x 2 group of cells equal
    to its pore volume (to 1/8), so the block starts near rho0 everywhere; for dx << R it reduces to
    the inside test."""
    spheres = scene["solids"]["spheres"]
    lattices = scene["solids"]["lattices"]
    fraction = np.ones(len(points))
    if not spheres and not lattices:
        return points, fraction, np.arange(len(points))
    keep = np.ones(len(points), bool)
    dx = scene["liquid"]["particle_spacing"]
    finite_volume = scene["coupling"].get("sphere_model", "finite_volume") != "point"
    for sphere in spheres:  # per sphere, on the points of its bounding box only
        c, r = np.array(sphere["center"]), sphere["radius"]
        if finite_volume:
            near = np.flatnonzero(np.all(np.abs(points - c) < r + 0.5 * dx, axis=1))
            fraction[near] -= _cell_fraction_in_sphere(points[near], c, r, dx)
        else:
            near = np.flatnonzero(np.all(np.abs(points - c) < r, axis=1))
            keep[near[np.linalg.norm(points[near] - c, axis=1) < r]] = False
    if finite_volume:
        keep &= fraction >= 0.05
    if lattices:
        dx = scene["liquid"]["particle_spacing"]
        solid = sum(_lattice_solid_fraction(points, lat, dx) for lat in lattices)
        touched = solid > 0
        index = np.rint((points[touched] - np.array(scene["domain"]["lo"])) / dx - 0.5).astype(np.int64) % 2
        threshold = _DITHER[index[:, 0], index[:, 1], index[:, 2]]
        keep[np.flatnonzero(touched)[1.0 - solid[touched] <= threshold]] = False
    return points[keep], np.clip(fraction[keep], 0.0, 1.0), np.flatnonzero(keep)


def _cell_fraction_in_sphere(points: np.ndarray, centre: np.ndarray, radius: float, dx: float,
                             samples: int = 8) -> np.ndarray:
    """Fraction of each point's lattice cell (side dx, centred on the point) inside one sphere."""
    offsets = (np.arange(samples) + 0.5) / samples - 0.5
    sub = np.stack([g.ravel() for g in np.meshgrid(offsets, offsets, offsets, indexing="ij")], axis=1) * dx
    y = points[:, None, :] + sub[None, :, :]
    return (np.linalg.norm(y - centre, axis=2) < radius).mean(axis=1)


# Thresholds of a 2 x 2 x 2 ordered dither, indexed by the lattice index parities (i, j, k): the first
# four are the points with i + j + k even, so a liquid fraction of 1/2 keeps an even, face-centred subset.
_DITHER = (np.array([[[0, 6], [5, 1]], [[4, 2], [3, 7]]], float) + 0.5) / 8


def _lattice_solid_fraction(points: np.ndarray, lat: dict, dx: float, samples: int = 8) -> np.ndarray:
    """Fraction of each point's lattice cell (side dx, centred on the point) inside the spheres of one
    solids lattice, by samples^3 sub-points per cell; 0 for cells that miss the lattice box."""
    lo, hi = np.array(lat["lo"]), np.array(lat["hi"])
    spacing, radius = lat["spacing"], lat["radius"]
    counts = np.array([len(np.arange(l + 0.5 * spacing, u - 0.5 * spacing * (1 - 1e-9), spacing))
                       for l, u in zip(lo, hi)])
    frac = np.zeros(len(points))
    near = np.flatnonzero(np.all((points > lo - 0.5 * dx) & (points < hi + 0.5 * dx), axis=1))
    if len(near) == 0 or np.any(counts == 0):
        return frac
    offsets = (np.arange(samples) + 0.5) / samples - 0.5
    sub = np.stack([g.ravel() for g in np.meshgrid(offsets, offsets, offsets, indexing="ij")], axis=1) * dx
    for chunk in np.array_split(near, max(1, len(near) // 1024)):
        y = points[chunk, None, :] + sub[None, :, :]                      # (n, samples^3, 3)
        k = np.clip(np.floor((y - lo) / spacing), 0, counts - 1)           # the sphere whose cell holds y
        inside = np.linalg.norm(y - (lo + (k + 0.5) * spacing), axis=2) < radius
        frac[chunk] = inside.mean(axis=1)
    return frac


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

    check_solids(scene, *sphere_list(scene))
    candidates = _lattice(scene["domain"]["lo"], scene["domain"]["hi"], origin, dx)
    in_region = np.zeros(len(candidates), bool)
    for region in liq["regions"]:
        if "cylinder" not in region:
            in_region |= _inside_region(candidates, region)
    pieces = [candidates[in_region]]
    ring_flags = [np.zeros(len(pieces[0]), bool)]
    for region in liq["regions"]:
        if "cylinder" in region:  # on rings, so the liquid fits a cylinder wall evenly (wall_particles.py)
            rings = ring_fill(region, np.array(scene["domain"]["lo"]), np.array(scene["domain"]["hi"]), np.array(origin), dx)
            keep = np.ones(len(rings), bool)
            for other in liq["regions"]:  # where regions overlap, the cubic lattice has the place
                if "cylinder" not in other:
                    keep &= ~_inside_region(rings, other)
            pieces.append(rings[keep])
            ring_flags.append(np.ones(np.count_nonzero(keep), bool))
    liquid = np.concatenate(pieces)
    is_ring = np.concatenate(ring_flags)
    # Where the fill needs exact wall distances: the dummy layers and dx/2 in front (mesh walls give only
    # the side farther away, which is all the fill asks there).
    distances = functools.partial(signed_distances, exact_within=(scene["wall_model"]["layers"] + 2) * dx)
    if walls:
        # A lattice point closer than dx/2 to a wall would overlap it; keep the liquid fully inside.
        inside = np.all(distances(liquid, walls) >= 0.5 * dx * (1 - 1e-6), axis=1)
        liquid, is_ring = liquid[inside], is_ring[inside]
    for k, region in enumerate(liq["regions"]):
        # Named, not silently dropped: a region (e.g. wholly outside the domain) with no particle in it.
        if not _inside_region(liquid, region).any():
            raise SceneError(f"liquid.regions[{k}] gives no particle inside the domain and the walls "
                             f"(particle_spacing = {dx} m): {json.dumps(region)}")

    lattice_mass = liq["rest_density"] / lattice_kernel_sum(dx, h)
    dummies = np.zeros((0, 3))
    if walls and scene["wall_model"]["type"] == "dummy_particles":
        lo, hi = engine_domain(scene)
        # Dummies matter only within the kernel support of where the liquid may go.
        dummies = dummy_particles(walls, distances, lo, hi, np.array(scene["domain"]["lo"]) - 2 * h,
                                  np.array(scene["domain"]["hi"]) + 2 * h, origin, dx,
                                  scene["wall_model"]["layers"], _lattice)
    # On the uncompressed fill, with the wall particles that complete the supports beside walls.
    liquid_mass = ring_fill_masses(liquid, is_ring, dummies, lattice_mass, liq["rest_density"], dx, h)

    reference = hydrostatic_reference(liquid, scene, dx)
    liquid_density = start_density(liquid, scene, reference)
    if liq["hydrostatic_start"]:
        liquid = hydrostatic_compression(liquid, scene, dx, reference=reference)
    # after compression: the holes are where the spheres are
    liquid, liquid_fraction, kept = _outside_solids(liquid, scene)
    liquid_mass, liquid_density = liquid_mass[kept], liquid_density[kept]
    if liq["count"] is not None:
        if liq["count"] > len(liquid):
            raise SceneError(f"liquid.count = {liq['count']}: the regions hold only {len(liquid)} particles")
        rng = np.random.default_rng(liq["count_seed"])
        chosen = np.sort(rng.choice(len(liquid), liq["count"], replace=False))
        liquid, liquid_fraction, liquid_mass = liquid[chosen], liquid_fraction[chosen], liquid_mass[chosen]
        liquid_density = liquid_density[chosen]
    parts = [liquid]
    kinds = [np.full(len(liquid), FLUID, np.uint8)]
    if len(dummies):
        if liq["hydrostatic_start"]:
            # The wall particles carry the same hydrostatic compression as the liquid beside them:
            # an uncompressed dummy layer leaves the first liquid layer short of density, which the
            # stiff equation of state turns into a pressure deficit of tens of percent.
            dummies = hydrostatic_compression(dummies, scene, dx, reference=reference)
        parts.append(dummies)
        dummy_velocity, dummy_kind, dummy_owner = _dummy_motion(dummies, walls)
        kinds.append(dummy_kind)

    position = np.concatenate(parts)
    kind = np.concatenate(kinds)
    n = len(position)
    mass = np.full(n, lattice_mass)
    mass[:len(liquid)] = liquid_mass * liquid_fraction  # the liquid comes first
    velocity = np.zeros((n, 3))
    velocity[kind == FLUID] = liq["initial_velocity"]
    if len(dummies):
        velocity[len(liquid):] = dummy_velocity
    density = np.full(n, liq["rest_density"])
    density[:len(liquid)] = liquid_density
    return {"position": position, "velocity": velocity, "mass": mass, "kind": kind,
            "id": np.arange(n, dtype=np.int64), "smoothing_length": h, "density": density,
            "dummy_owner": dummy_owner if len(dummies) else None}


def _dummy_motion(dummies: np.ndarray, walls: list[dict]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Velocity [m/s], kind and owner (wall index) of each dummy particle. A dummy belongs to the wall it
    lies deepest behind (in a corner, the wall whose surface it completes the liquid's supports of). Those
    of a sliding wall ('velocity') carry its velocity and stay in place (SLIDING_BOUNDARY); the others are
    at rest, and move with their wall where it moves (sphdem.liquid.wall_dummies)."""
    velocity = np.zeros((len(dummies), 3))
    kind = np.full(len(dummies), BOUNDARY, np.uint8)
    owner = np.argmin(signed_distances(dummies, walls), axis=1) if len(dummies) else np.zeros(0, np.int64)
    for k, w in enumerate(walls):
        if "velocity" in w:
            mine = owner == k
            velocity[mine] = w["velocity"]
            kind[mine] = SLIDING_BOUNDARY
    return velocity, kind, owner


def make_config(scene: dict, particles: dict, extra_walls=()) -> _core.SimulationConfig:
    liq = scene["liquid"]
    dx = liq["particle_spacing"]
    cfg = _core.SimulationConfig()
    f = cfg.fluid
    f.rest_density = liq["rest_density"]
    f.sound_speed = liq["sound_speed"]
    f.kinematic_viscosity = liq["kinematic_viscosity"]
    f.smoothing_length = particles["smoothing_length"]
    for parameter in PAIR_TERM_PARAMETERS:  # the optional pair terms' parameters, by their table
        setattr(f, parameter["name"], liq[parameter["name"]])
    f.clamp_negative_pressure = liq["clamp_negative_pressure"]
    cfg.fluid = f

    d = cfg.domain
    d.lo, d.hi = engine_domain(scene)
    d.periodic = scene["domain"]["periodic"]
    cfg.domain = d
    cfg.gravity = scene["gravity"]
    cfg.body_force = scene["body_force"]
    # extra_walls: primitives a driver moves during the run (mixer blades), after the scene's walls.
    cfg.walls = [wall_primitive(w) for w in scene["walls"]] + list(extra_walls)

    wm = scene["wall_model"]
    # Spring-dashpot contact: the wall model itself, or, behind dummy particles, a backstop that acts
    # only on a liquid particle closer than dx/4 to the wall (the liquid normally stands dx/2 off it),
    # so a particle the dummy pressure failed to hold (at corners, under a deep column) cannot leak.
    backstop = wm["type"] == "dummy_particles" and wm["backstop"]
    if scene["walls"] and (wm["type"] == "spring_dashpot" or backstop):
        law = _core.WallContactLaw()
        # The lattice's particle mass, not particles["mass"][0]: ring fills and wetted cells vary the
        # mass per particle, and a restart's arrays come in another order (bit-for-bit restarts).
        m = liq["rest_density"] / lattice_kernel_sum(dx, particles["smoothing_length"])
        law.stiffness = wm["stiffness"] or 0.5 * liq["rest_density"] * liq["sound_speed"] ** 2 * dx
        e = wm["restitution"]
        # eq 11 with m_eff = m for a wall: c_n = 2 sqrt(m k) |ln e| / sqrt(ln^2 e + pi^2)
        law.damping = 2 * math.sqrt(m * law.stiffness) * abs(math.log(e)) / math.sqrt(math.log(e) ** 2 + math.pi ** 2)
        law.contact_radius = wm["contact_radius"] or (0.25 if backstop else 0.5) * dx
        cfg.wall_contact = law

    sh = cfg.shifting
    for key, value in liq["shifting"].items():
        setattr(sh, key, value)
    sh.spacing = dx
    cfg.shifting = sh

    ds = cfg.density
    ds.method = getattr(_core.DensityMethod, liq["density"]["method"])
    ds.diffusion = liq["density"]["diffusion"]
    ds.hydrostatic_correction = liq["density"]["hydrostatic_correction"]
    cfg.density = ds

    iv = cfg.implicit_viscosity
    iv.enabled = liq["viscosity_solver"] == "implicit"
    iv.tolerance = liq["implicit_tolerance"]
    cfg.implicit_viscosity = iv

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


def make_simulation(scene: dict, extra_walls=()):
    """(Simulation, particles dict) for a validated scene."""
    particles = make_particles(scene)
    cfg = make_config(scene, particles, extra_walls)
    sim = _core.Simulation(particles["position"], particles["velocity"], particles["mass"],
                           particles["kind"], particles["id"], cfg)
    if scene["liquid"]["density"]["method"] == "continuity":  # the density is state: start from the fill's
        # by id: the engine stores its particles in cell order, not in the order they were built
        order = np.asarray(sim.id)
        np.asarray(sim.density)[...] = particles["density"][order]
        sim.refresh_rates()
    wall_dummies.register(sim, particles, [wall_primitive(w) for w in scene["walls"]])
    return sim, particles
