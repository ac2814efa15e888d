"""Scene description: one JSON file holds the liquid, the walls, the domain and the run parameters.

Every key is checked against the schema below: unknown keys, wrong types and out-of-range values
raise :class:`SceneError` naming the key path. All quantities are SI; units are in the key's
description. Viscosity is always *kinematic* (m^2/s); the dynamic viscosity is rho0 * nu (Pa s).
"""
from __future__ import annotations

import math
from pathlib import Path

from sphdem import _core
from sphdem.scene.mesh_file import engine_mesh
from sphdem.scene.values import REQUIRED, SceneError
from sphdem.scene.values import fill_section as _fill, number as _number, vector3 as _vector

# Schema: key -> (default, description). A dict value is a nested section; REQUIRED marks a key
# without default. Lists of regions/walls are validated by their own functions.
SCHEMA = {
    "name": ("scene", "label used in output files"),
    "description": ("", "free text"),
    "liquid": {
        "rest_density": (1000.0, "rho0 [kg/m^3]"),
        "sound_speed": (REQUIRED, "numerical speed of sound c0 [m/s]; >= 10 x fastest flow speed"),
        "kinematic_viscosity": (REQUIRED, "nu [m^2/s] (dynamic viscosity = rho0 nu)"),
        "particle_spacing": (REQUIRED, "initial lattice spacing dx [m]"),
        "smoothing_length_factor": (1.3, "h = factor x dx; kernel support is 2h"),
        "viscosity_solver": ("explicit", "'explicit' (step held below 0.125 h^2/nu and the drag bound) or 'implicit' "
                                         "(backward-Euler viscosity and SPH-DEM drag: the step follows the acoustic limit)"),
        "implicit_tolerance": (1e-8, "relative residual of the implicit viscosity solve"),
        "clamp_negative_pressure": (True, "no tension at free surfaces"),
        "initial_velocity": ([0.0, 0.0, 0.0], "[m/s]"),
        "hydrostatic_start": (False, "pre-compress the liquid along gravity so it starts in hydrostatic "
                                     "equilibrium (no start-up pressure wave)"),
        "shifting": {
            "enabled": (False, "particle shifting in each drift (Lind et al. 2012; D = A h U dt, U the largest "
                               "liquid speed relative to its mean): keeps a sheared or stirred liquid's particles "
                               "evenly spread (a vortex at Re = 100: decay 3.5x too fast without, 2.5 % with); "
                               "off by default: it adds energy in impacts (docs/validation.md)"),
            "coefficient": (4.0, "A in D = A h U dt [-] (Sun et al. 2017: 4)"),
            "surface_divergence": (2.75, "div r below this marks the free surface: shift along it only [-]"),
            "isolated_divergence": (1.5, "div r below this: an isolated particle, not shifted [-]"),
            "max_shift_fraction": (0.1, "largest shift per step, as a fraction of h [-]"),
            "clustering_weight": (0.2, "R of Sun et al. 2017: pair weight 1 + R (W_ij/W(dx))^4 against clustering [-]"),
        },
        "density": {
            "method": ("summation", "'summation' (eq 3, the paper's; needed by coupled runs, whose eq 15 adds the "
                                    "solids to it) or 'continuity' (d rho/dt from the velocity field, with "
                                    "delta-SPH diffusion: a free surface keeps rho0, and a still tank's particles are "
                                    "within 0.33 % of hydrostatic instead of 3 %; docs/validation.md)"),
            "diffusion": (0.1, "delta of the density diffusion with 'continuity' (Molteni & Colagrossi 2009: 0.1); "
                               "0 = plain continuity [-]"),
            "hydrostatic_correction": (True, "diffuse only the departure from the hydrostatic density profile "
                                             "(Fourtakas et al. 2019), so a column at rest stays at rest"),
        },
        "regions": (REQUIRED, "list of {'box': {lo, hi}} or {'cylinder': {center, axis, radius, length}}"),
        "count": (None, "keep only this many of the particles the regions generate (a seeded random choice: "
                        "a layer thinner than one lattice plane); default all"),
        "count_seed": (1, "random seed of that choice"),
    },
    "walls": ([], "list of {'name', 'plane': {point, normal}}, {'name', 'cylinder': {center, axis, radius}} "
                  "or {'name', 'box_outside': {lo, hi}} (an obstacle: the liquid stays outside the box) or "
                  "{'name', 'mesh': {stl | vertices + triangles, liquid_side, scale, offset}} (a triangle mesh); a plane "
                  "may carry 'velocity': [m/s] along itself (a sliding plate or lid); a box_outside or mesh may carry 'rotation': "
                  "{centre, axis, omega, ramp_time, start_time, stop_time} (a paddle; wall_model spring_dashpot)"),
    "wall_model": {
        "type": ("dummy_particles", "'dummy_particles' (Adami 2012) or 'spring_dashpot' (paper, sec 2.4)"),
        "layers": (3, "dummy particle layers behind each wall (>= 2h/dx)"),
        "backstop": (True, "with dummy particles: also a spring-dashpot contact within dx/4 of the wall, "
                           "so no liquid particle can leak through"),
        "stiffness": (None, "spring-dashpot k_n [N/m]; default 0.5 rho0 c0^2 dx (<= 1 % overlap)"),
        "restitution": (0.5, "spring-dashpot coefficient of restitution e_n (eq 11)"),
        "contact_radius": (None, "spring-dashpot contact radius [m]; default dx/2"),
    },
    "domain": {
        "lo": (REQUIRED, "lower corner of the region the liquid may occupy [m]"),
        "hi": (REQUIRED, "upper corner [m]"),
        "periodic": ([False, False, False], "periodic axes; their length must be a multiple of dx"),
    },
    "gravity": ([0.0, 0.0, -9.81], "[m/s^2]"),
    "body_force": ([0.0, 0.0, 0.0], "extra body force per unit mass [m/s^2]"),
    "time": {
        "end": (REQUIRED, "simulated end time [s]"),
        "dt": ("auto", "'auto' or a fixed step [s] (refused above the stable limit)"),
        "courant": (0.25, "C of eq 24, in (0, 0.3]"),
        "max_dt": (None, "cap on the automatic step [s]"),
        "max_steps": (100_000_000, "safety cap on the number of steps"),
    },
    "output": {
        "file": (None, "HDF5 path; default <name>.h5 in the working directory"),
        "series_interval": (None, "time-series sampling [s]; default end/200"),
        "snapshot_interval": (None, "particle snapshots [s]; default end/10; 0 = first and last only"),
        "progress_interval": (2.0, "wall-clock seconds between progress lines"),
        "checkpoint_interval": (0.0, "simulated time between checkpoints [s]; 0 = none (`sphdem run --restart` "
                                     "continues from the last)"),
        "checkpoint_file": (None, "checkpoint path; default <output>.checkpoint.h5"),
    },
    "solids": {
        "density": (2500.0, "solid density [kg/m^3] (DEM mass = density x sphere volume)"),
        "fixed": (False, "true: spheres are held in place by the DEM (porous block)"),
        "spheres": ([], "list of {'center': [m], 'radius': m}"),
        "lattices": ([], "list of {'lo', 'hi', 'spacing', 'radius'}: spheres on a cubic lattice in a box [m]"),
        "packing_file": (None, "npz file of spheres (centres [m], radii [m], species): a settled bed"),
        "release_time": (0.0, "spheres are held in place until this time [s], so the liquid can settle "
                              "around them first (eq 15 raises the pressure where a sphere and the liquid "
                              "lattice do not match)"),
    },
    "coupling": {
        "drag_law": ("kozeny_carman", "'kozeny_carman': per sphere 6 pi mu R (1 - Phi) F_hat(Phi) (u - U), Stokes "
                                      "for a lone sphere, Kozeny-Carman in a bed, independent of h (docs/coupling.md); "
                                      "'paper': eq 7 x lambda(Phi) of eq 19 x k_visc, as printed"),
        "sphere_model": (None, "'finite_volume': a sphere enters the liquid's kernel sums as its ball convolved with "
                               "the kernel, so it displaces exactly its volume (buoyancy rho_l g V at any R/h); "
                               "'point': eq 15 as printed (right only for R << h); default: finite_volume with "
                               "the kozeny_carman law, point with the paper law (docs/coupling.md)"),
        "viscous_multiplier": ("calibrated", "k_visc [-]: the lone sphere's Stokes term (paper law: eq 7's "
                                             "multiplier); a number or 'calibrated' (studies/calibration/coupling.json)"),
        "kozeny_carman_multiplier": ("calibrated", "c_KC [-] of the Kozeny-Carman term (1 = Kozeny-Carman's 180/d^2); "
                                                   "a number or 'calibrated'"),
        "darcy_constant": ("calibrated", "C of eq 19 [m^2], paper law only; a number or 'calibrated'"),
        "reach_update_steps": (0, "exchange only spheres within reach of the liquid, refreshed every N "
                                  "DEM steps; 0 = exchange every sphere"),
    },
    "dem": {
        "dt": (None, "DEM time step [s]; required for a coupled run (the DEM's stable step depends on its "
                     "contact stiffness, which the liquid does not know); a mixer scene derives it from dem.contact"),
        "threads": (1, "YADE OpenMP threads (-jN)"),
        "walls_to_liquid": (False, "a user's DEM script's walls become the liquid's walls too (mesh walls after the "
                                   "scene's): `sphdem yade`, its facets, boxes and Wall bodies, moved as its "
                                   "Translation/Rotation/Helix/CombinedKinematic engines move them "
                                   "(sphdem/yade/dem_walls.py); `sphdem liggghts`, its fix mesh/surface meshes, "
                                   "followed wherever fix move/mesh moves them (sphdem/coupling/followed_walls.py)"),
        "wall_sheets": ({}, "with walls_to_liquid: {DEM mesh name: thickness [m]} for meshes that are the "
                            "mid-surfaces of plates (a blade), which the liquid then sees from both sides"),
        "contact": (None, "mixer scenes: linear spring-dashpot contact (sphdem/scene/mixer_contact.py); filled in by "
                          "the mixer section"),
    },
    "mixer": (None, "high-shear mixer experiment (sphdem/scene/mixer_section.py: `python3 -m sphdem keys --mixer`)"),
    "stability": {
        "max_density_ratio": (1.5, "rho/rho0 above which the run stops as unstable"),
        "max_mach": (1.0, "|v|/c0 above which the run stops as unstable"),
    },
}

# The optional pair terms' parameters (liquid.<name>) are the engine's own table (kPairTermParameters in
# fluid_model.hpp): their key, default, unit, lower limit and description come from there, so a new
# term adds no line to this file (docs/architecture.md, "How to add a term").
PAIR_TERM_PARAMETERS = _core.FluidModel.pair_term_parameters()
for _parameter in PAIR_TERM_PARAMETERS:
    SCHEMA["liquid"][_parameter["name"]] = (_parameter["default"],
                                            f"{_parameter['description']} [{_parameter['unit']}]")


def _shape(entry: dict, path: str, shapes: dict, optional=("name",)) -> tuple[str, dict]:
    """A region or wall entry holds exactly one shape key (plus, for walls, 'name' and 'velocity')."""
    if not isinstance(entry, dict):
        raise SceneError(f"scene key '{path}' must be an object")
    kinds = [k for k in entry if k in shapes]
    extra = sorted(set(entry) - set(shapes) - set(optional))
    if len(kinds) != 1 or extra:
        raise SceneError(f"scene key '{path}' must hold exactly one of {sorted(shapes)} (and optionally "
                         f"{' / '.join(repr(o) for o in optional)}); got {sorted(entry)}")
    kind = kinds[0]
    return kind, _fill(entry[kind], shapes[kind], f"{path}.{kind}")


ROTATION_KEYS = {
    "centre": (REQUIRED, "a point on the rotation axis [m]"),
    "axis": ([0, 0, 1], "unit rotation axis (omega > 0 turns counter-clockwise seen from its tip)"),
    "omega": (REQUIRED, "angular velocity after the ramp [rad/s]"),
    "ramp_time": (0.0, "linear ramp of omega from 0 [s]"),
    "start_time": (0.0, "at rest until then [s]"),
    "stop_time": (None, "at rest from then on [s]; null = never"),
}


def _rotation(value, path: str) -> dict:
    """A box that turns about an axis on a schedule (the mixer's BladeSchedule): its lo/hi give its pose at
    t = 0; the liquid's walls follow it every step (sphdem.liquid.wall_motion)."""
    r = _fill(value, ROTATION_KEYS, path)
    out = {"centre": _vector(r["centre"], path + ".centre"),
           "axis": _unit(_vector(r["axis"], path + ".axis"), path + ".axis"),
           "omega": _number(r["omega"], path + ".omega", unit="rad/s"),
           "ramp_time": _number(r["ramp_time"], path + ".ramp_time", nonnegative=True, unit="s"),
           "start_time": _number(r["start_time"], path + ".start_time", nonnegative=True, unit="s"),
           "stop_time": None if r["stop_time"] is None else _number(r["stop_time"], path + ".stop_time",
                                                                    nonnegative=True, unit="s")}
    if out["stop_time"] is not None and out["stop_time"] < out["start_time"]:
        raise SceneError(f"scene key '{path}.stop_time' = {out['stop_time']}: must be >= start_time = {out['start_time']}")
    return out


def _wall_velocity(value, kind: str, spec: dict, path: str) -> list:
    """A wall's surface velocity [m/s]: a plane sliding along itself (a Couette plate, a cavity lid). Its
    dummy particles then carry that velocity into the no-slip terms and stay in place, as the infinite
    plane they stand for does; motion along the normal would need them regenerated, so it is refused."""
    v = _vector(value, path)
    if kind != "plane":
        raise SceneError(f"scene key '{path}': only a plane wall may have a velocity (this one is a {kind})")
    along_normal = sum(a * b for a, b in zip(v, spec["normal"]))
    if abs(along_normal) > 1e-12 * max(1.0, math.sqrt(sum(a * a for a in v))):
        raise SceneError(f"scene key '{path}' = {v}: must lie in the plane (its component along the "
                         f"normal is {along_normal:g} m/s; a wall moving along its normal is not supported)")
    return v


REGION_SHAPES = {
    "box": {"lo": (REQUIRED, "[m]"), "hi": (REQUIRED, "[m]")},
    "cylinder": {"center": (REQUIRED, "centre of the base [m]"), "axis": ([0, 0, 1], "unit axis"),
                 "radius": (REQUIRED, "[m]"), "length": (REQUIRED, "along the axis [m]")},
}
WALL_SHAPES = {
    "plane": {"point": (REQUIRED, "a point on the plane [m]"), "normal": (REQUIRED, "unit normal into the liquid")},
    "cylinder": {"center": (REQUIRED, "a point on the axis [m]"), "axis": ([0, 0, 1], "unit axis"),
                 "radius": (REQUIRED, "[m]; liquid is inside")},
    "box_outside": {"lo": (REQUIRED, "lower corner of an axis-aligned solid box [m]; liquid is outside"),
                    "hi": (REQUIRED, "upper corner [m]")},
    "mesh": {"stl": (None, "STL file (ASCII or binary) of the surface; a relative path is taken from the scene "
                           "file's folder, else from the current directory"),
             "vertices": (None, "instead of stl: the vertices [[x, y, z], ...] [m before scale]"),
             "triangles": (None, "with vertices: [[i, j, k], ...], counter-clockwise seen from the side 'outside' names"),
             "liquid_side": ("outside", "'outside': the side the triangles face (outside a closed STL body: an "
                                        "impeller, an obstacle), 'inside' (a vessel), or 'both': a sheet, the "
                                        "triangles the mid-surface of a plate 'thickness' thick (a blade); an open "
                                        "surface need not close"),
             "thickness": (0.0, "liquid_side 'both': the sheet's thickness [m] (> 0)"),
             "scale": (1.0, "factor to metres (0.001 for an STL in mm)"),
             "offset": ([0.0, 0.0, 0.0], "added to every vertex after scaling [m]")},
}


def _unit(vec, path):
    norm = math.sqrt(sum(v * v for v in vec))
    if norm == 0:
        raise SceneError(f"scene key '{path}' must not be the zero vector")
    return [v / norm for v in vec]


def _box(spec: dict, p: str) -> dict:
    box = {"lo": _vector(spec["lo"], p + ".lo"), "hi": _vector(spec["hi"], p + ".hi")}
    if any(h <= l for l, h in zip(box["lo"], box["hi"])):
        raise SceneError(f"scene key '{p}.hi' must exceed '{p}.lo' on every axis")
    return box


def _mesh(spec: dict, p: str) -> dict:
    """A triangle-mesh wall: an STL file or inline vertices and triangles; checked by building it (the
    engine refuses out-of-range indices and zero-area triangles, naming the triangle)."""
    if (spec["stl"] is None) == (spec["vertices"] is None or spec["triangles"] is None):
        raise SceneError(f"scene key '{p}' must give either 'stl' or both 'vertices' and 'triangles'")
    out = {"stl": None, "vertices": None, "triangles": None,
           "scale": _number(spec["scale"], p + ".scale", positive=True),
           "offset": _vector(spec["offset"], p + ".offset"), "liquid_side": spec["liquid_side"],
           "thickness": _number(spec["thickness"], p + ".thickness")}
    if out["liquid_side"] not in ("inside", "outside", "both"):
        raise SceneError(f"scene key '{p}.liquid_side' = {out['liquid_side']!r}: must be 'inside', 'outside' or 'both'")
    if (out["liquid_side"] == "both") != (out["thickness"] > 0):
        raise SceneError(f"scene key '{p}.thickness' = {out['thickness']!r}: must be > 0 [m] with liquid_side 'both' "
                         "(a sheet), and 0 otherwise")
    if spec["stl"] is not None:
        path = Path(str(spec["stl"])).resolve()
        if not path.is_file():
            raise SceneError(f"scene key '{p}.stl' = {spec['stl']!r}: no such file")
        out["stl"] = str(path)
    else:
        if not isinstance(spec["vertices"], list) or not spec["vertices"]:
            raise SceneError(f"scene key '{p}.vertices' must be a non-empty list of [x, y, z]")
        out["vertices"] = [_vector(v, f"{p}.vertices[{k}]") for k, v in enumerate(spec["vertices"])]
        if not isinstance(spec["triangles"], list) or not spec["triangles"] or not all(
                isinstance(t, list) and len(t) == 3 and all(isinstance(i, int) and not isinstance(i, bool) for i in t)
                for t in spec["triangles"]):
            raise SceneError(f"scene key '{p}.triangles' must be a non-empty list of [i, j, k] vertex indices")
        out["triangles"] = [list(t) for t in spec["triangles"]]
    engine_mesh(out, p)
    return out


def _cylinder(spec: dict, p: str, with_length: bool) -> dict:
    cyl = {"center": _vector(spec["center"], p + ".center"),
           "axis": _unit(_vector(spec["axis"], p + ".axis"), p + ".axis"),
           "radius": _number(spec["radius"], p + ".radius", positive=True, unit="m")}
    if with_length:
        cyl["length"] = _number(spec["length"], p + ".length", positive=True, unit="m")
    return cyl


def validate(raw: dict) -> dict:
    """Returns the scene with defaults filled in and every value checked, section by section (each check
    names the key and the rule it broke)."""
    s = _fill(raw, SCHEMA, "")
    liq = s["liquid"]
    _check_liquid(liq)
    s["walls"] = _check_walls(s["walls"])
    _check_wall_model(s["wall_model"], s["walls"], liq)
    _check_domain(s["domain"], liq["particle_spacing"])
    _check_time_and_output(s)
    _check_solids(s["solids"])
    if s["liquid"]["density"]["method"] == "continuity" and has_solids(s):
        raise SceneError("scene key 'liquid.density.method' = 'continuity': not available with solids (the coupling's "
                         "eq 15 adds the solids' volume to a summed density); use 'summation' in coupled scenes")
    _check_coupling_and_dem(s["coupling"], s["dem"])
    _check_stability(s["stability"])
    return s


def _check_liquid(liq: dict) -> None:
    for key, unit in [("rest_density", "kg/m^3"), ("sound_speed", "m/s"),
                      ("kinematic_viscosity", "m^2/s"), ("particle_spacing", "m"),
                      ("smoothing_length_factor", "")]:
        liq[key] = _number(liq[key], f"liquid.{key}", positive=True, unit=unit)
    if liq["count"] is not None and (not isinstance(liq["count"], int) or liq["count"] < 1):
        raise SceneError(f"scene key 'liquid.count' = {liq['count']!r}: must be an integer >= 1")
    if liq["viscosity_solver"] not in ("explicit", "implicit"):
        raise SceneError(f"scene key 'liquid.viscosity_solver' = {liq['viscosity_solver']!r}: must be 'explicit' or 'implicit'")
    liq["implicit_tolerance"] = _number(liq["implicit_tolerance"], "liquid.implicit_tolerance", positive=True)
    if liq["implicit_tolerance"] >= 1e-2:
        raise SceneError(f"scene key 'liquid.implicit_tolerance' = {liq['implicit_tolerance']}: must be < 1e-2")
    for parameter in PAIR_TERM_PARAMETERS:
        name = parameter["name"]
        liq[name] = _number(liq[name], f"liquid.{name}", minimum=parameter["minimum"], unit=parameter["unit"])
    sh = liq["shifting"]
    if not isinstance(sh["enabled"], bool):
        raise SceneError(f"scene key 'liquid.shifting.enabled' = {sh['enabled']!r}: must be true or false")
    sh["coefficient"] = _number(sh["coefficient"], "liquid.shifting.coefficient", positive=True)
    for key in ("surface_divergence", "isolated_divergence"):
        sh[key] = _number(sh[key], f"liquid.shifting.{key}", nonnegative=True)
    if not sh["isolated_divergence"] < sh["surface_divergence"] <= 3.0:
        raise SceneError(f"scene key 'liquid.shifting.surface_divergence' = {sh['surface_divergence']}: must lie in "
                         f"(isolated_divergence = {sh['isolated_divergence']}, 3] (3 inside the liquid)")
    sh["clustering_weight"] = _number(sh["clustering_weight"], "liquid.shifting.clustering_weight", nonnegative=True)
    sh["max_shift_fraction"] = _number(sh["max_shift_fraction"], "liquid.shifting.max_shift_fraction", positive=True)
    if sh["max_shift_fraction"] > 0.5:
        raise SceneError(f"scene key 'liquid.shifting.max_shift_fraction' = {sh['max_shift_fraction']}: must be <= 0.5")
    dens = liq["density"]
    if dens["method"] not in ("summation", "continuity"):
        raise SceneError(f"scene key 'liquid.density.method' = {dens['method']!r}: must be 'summation' or 'continuity'")
    dens["diffusion"] = _number(dens["diffusion"], "liquid.density.diffusion", nonnegative=True)
    if dens["diffusion"] > 1.0:
        raise SceneError(f"scene key 'liquid.density.diffusion' = {dens['diffusion']}: must be <= 1 (0.1 is usual)")
    if not isinstance(dens["hydrostatic_correction"], bool):
        raise SceneError(f"scene key 'liquid.density.hydrostatic_correction' = {dens['hydrostatic_correction']!r}: "
                         "must be true or false")
    liq["initial_velocity"] = _vector(liq["initial_velocity"], "liquid.initial_velocity")
    if not isinstance(liq["hydrostatic_start"], bool):
        raise SceneError("scene key 'liquid.hydrostatic_start' must be true or false")
    if not isinstance(liq["regions"], list) or not liq["regions"]:
        raise SceneError("scene key 'liquid.regions' must be a non-empty list")
    regions = []
    for k, entry in enumerate(liq["regions"]):
        kind, spec = _shape(entry, f"liquid.regions[{k}]", REGION_SHAPES)
        p = f"liquid.regions[{k}].{kind}"
        spec = _box(spec, p) if kind == "box" else _cylinder(spec, p, with_length=True)
        regions.append({kind: spec})
    liq["regions"] = regions


def _check_walls(entries) -> list:
    walls = []
    if not isinstance(entries, list):
        raise SceneError("scene key 'walls' must be a list")
    for k, entry in enumerate(entries):
        kind, spec = _shape(entry, f"walls[{k}]", WALL_SHAPES, optional=("name", "velocity", "rotation"))
        p = f"walls[{k}].{kind}"
        name = str(entry.get("name", f"{kind}{k}"))
        if kind == "plane":
            spec = {"point": _vector(spec["point"], p + ".point"),
                    "normal": _unit(_vector(spec["normal"], p + ".normal"), p + ".normal")}
        elif kind == "box_outside":
            spec = _box(spec, p)
        elif kind == "mesh":
            spec = _mesh(spec, p)
        else:
            spec = _cylinder(spec, p, with_length=False)
        wall = {"name": name, kind: spec}
        if entry.get("velocity") is not None:
            wall["velocity"] = _wall_velocity(entry["velocity"], kind, spec, f"walls[{k}].velocity")
        if entry.get("rotation") is not None:
            if kind not in ("box_outside", "mesh") or "velocity" in wall:
                raise SceneError(f"scene key 'walls[{k}].rotation': only a box_outside or mesh wall without a "
                                 f"velocity may rotate (this one is a {kind}{' with a velocity' if 'velocity' in wall else ''})")
            wall["rotation"] = _rotation(entry["rotation"], f"walls[{k}].rotation")
        walls.append(wall)
    return walls


def _check_wall_model(wm: dict, walls: list, liq: dict) -> None:
    if wm["type"] not in ("dummy_particles", "spring_dashpot"):
        raise SceneError(f"scene key 'wall_model.type' = {wm['type']!r}: must be 'dummy_particles' or 'spring_dashpot'")
    sheets = [w["name"] for w in walls if "mesh" in w and w["mesh"]["liquid_side"] == "both"]
    if sheets and wm["type"] != "spring_dashpot":
        raise SceneError(f"scene key 'wall_model.type' = {wm['type']!r}: a sheet ({sheets[0]!r}, liquid_side 'both') "
                         "needs 'spring_dashpot' (dummy particles cannot fit inside a thin plate)")
    if not isinstance(wm["layers"], int) or wm["layers"] < 1:
        raise SceneError(f"scene key 'wall_model.layers' = {wm['layers']!r}: must be an integer >= 1")
    needed = math.ceil(2 * liq["smoothing_length_factor"])
    if wm["type"] == "dummy_particles" and walls and wm["layers"] < needed:
        raise SceneError(f"scene key 'wall_model.layers' = {wm['layers']}: must be >= {needed} "
                         f"(2h/dx) so the kernel support never sees past the dummy layers")
    for key in ("stiffness", "contact_radius"):
        if wm[key] is not None:
            wm[key] = _number(wm[key], f"wall_model.{key}", positive=True)
    if not isinstance(wm["backstop"], bool):
        raise SceneError("scene key 'wall_model.backstop' must be true or false")
    wm["restitution"] = _number(wm["restitution"], "wall_model.restitution", positive=True)
    if wm["restitution"] > 1:
        raise SceneError(f"scene key 'wall_model.restitution' = {wm['restitution']}: must be in (0, 1]")


def _check_domain(dom: dict, dx: float) -> None:
    dom["lo"], dom["hi"] = _vector(dom["lo"], "domain.lo"), _vector(dom["hi"], "domain.hi")
    if not (isinstance(dom["periodic"], list) and len(dom["periodic"]) == 3 and all(isinstance(b, bool) for b in dom["periodic"])):
        raise SceneError("scene key 'domain.periodic' must be a list of 3 booleans")
    for a in range(3):
        length = dom["hi"][a] - dom["lo"][a]
        if length <= 0:
            raise SceneError(f"scene key 'domain.hi' must exceed 'domain.lo' on axis {a}")
        if dom["periodic"][a] and abs(length / dx - round(length / dx)) > 1e-6:
            raise SceneError(f"periodic axis {a}: domain length {length} m must be a multiple of "
                             f"liquid.particle_spacing = {dx} m")


def _check_time_and_output(s: dict) -> None:
    s["gravity"] = _vector(s["gravity"], "gravity")
    s["body_force"] = _vector(s["body_force"], "body_force")
    t = s["time"]
    t["end"] = _number(t["end"], "time.end", positive=True, unit="s")
    if t["dt"] != "auto":
        t["dt"] = _number(t["dt"], "time.dt", positive=True, unit="s")
    t["courant"] = _number(t["courant"], "time.courant", positive=True)
    if t["courant"] > 0.3:
        raise SceneError(f"scene key 'time.courant' = {t['courant']}: must be <= 0.3 (paper's eq 24 range 0.1-0.3)")
    if t["max_dt"] is not None:
        t["max_dt"] = _number(t["max_dt"], "time.max_dt", positive=True, unit="s")
    if isinstance(t["max_steps"], bool) or not isinstance(t["max_steps"], int) or t["max_steps"] < 1:
        raise SceneError(f"scene key 'time.max_steps' = {t['max_steps']!r}: must be an integer >= 1")
    out = s["output"]
    if out["series_interval"] is None:
        out["series_interval"] = t["end"] / 200
    if out["snapshot_interval"] is None:
        out["snapshot_interval"] = t["end"] / 10
    out["series_interval"] = _number(out["series_interval"], "output.series_interval", positive=True, unit="s")
    out["snapshot_interval"] = _number(out["snapshot_interval"], "output.snapshot_interval", nonnegative=True, unit="s")
    out["checkpoint_interval"] = _number(out["checkpoint_interval"], "output.checkpoint_interval", nonnegative=True, unit="s")


def _check_solids(sol: dict) -> None:
    sol["density"] = _number(sol["density"], "solids.density", positive=True, unit="kg/m^3")
    sol["release_time"] = _number(sol["release_time"], "solids.release_time", nonnegative=True, unit="s")
    for k, sphere in enumerate(sol["spheres"]):
        sphere = _fill(sphere, {"center": (REQUIRED, "[m]"), "radius": (REQUIRED, "[m]")}, f"solids.spheres[{k}]")
        sol["spheres"][k] = {"center": _vector(sphere["center"], f"solids.spheres[{k}].center"),
                             "radius": _number(sphere["radius"], f"solids.spheres[{k}].radius", positive=True, unit="m")}
    for k, lat in enumerate(sol["lattices"]):
        p = f"solids.lattices[{k}]"
        lat = _fill(lat, {"lo": (REQUIRED, "[m]"), "hi": (REQUIRED, "[m]"), "spacing": (REQUIRED, "[m]"),
                          "radius": (REQUIRED, "[m]")}, p)
        lat = {"lo": _vector(lat["lo"], p + ".lo"), "hi": _vector(lat["hi"], p + ".hi"),
               "spacing": _number(lat["spacing"], p + ".spacing", positive=True, unit="m"),
               "radius": _number(lat["radius"], p + ".radius", positive=True, unit="m")}
        if lat["radius"] > lat["spacing"] / 2:
            raise SceneError(f"scene key '{p}.radius' = {lat['radius']}: must be <= spacing/2 = {lat['spacing'] / 2} "
                             "(lattice spheres must not overlap)")
        sol["lattices"][k] = lat


def _check_coupling_and_dem(cp: dict, dem: dict) -> None:
    if cp["drag_law"] not in ("kozeny_carman", "paper"):
        raise SceneError(f"scene key 'coupling.drag_law' = {cp['drag_law']!r}: must be 'kozeny_carman' or 'paper'")
    if cp["sphere_model"] is None:
        cp["sphere_model"] = "point" if cp["drag_law"] == "paper" else "finite_volume"
    if cp["sphere_model"] not in ("finite_volume", "point"):
        raise SceneError(f"scene key 'coupling.sphere_model' = {cp['sphere_model']!r}: must be 'finite_volume' or 'point'")
    for key in ("viscous_multiplier", "kozeny_carman_multiplier", "darcy_constant"):
        if cp[key] != "calibrated":
            cp[key] = _number(cp[key], f"coupling.{key}", nonnegative=True)
    if not isinstance(cp["reach_update_steps"], int) or cp["reach_update_steps"] < 0:
        raise SceneError(f"scene key 'coupling.reach_update_steps' = {cp['reach_update_steps']!r}: must be an integer >= 0")
    if dem["dt"] is not None:
        dem["dt"] = _number(dem["dt"], "dem.dt", positive=True, unit="s")
    if not isinstance(dem["threads"], int) or dem["threads"] < 1:
        raise SceneError(f"scene key 'dem.threads' = {dem['threads']!r}: must be an integer >= 1")
    if not isinstance(dem["walls_to_liquid"], bool):
        raise SceneError(f"scene key 'dem.walls_to_liquid' = {dem['walls_to_liquid']!r}: must be true or false")
    if not isinstance(dem["wall_sheets"], dict):
        raise SceneError(f"scene key 'dem.wall_sheets' = {dem['wall_sheets']!r}: must be {{mesh name: thickness [m]}}")
    for name, thickness in dem["wall_sheets"].items():
        dem["wall_sheets"][name] = _number(thickness, f"dem.wall_sheets.{name}", positive=True)


def _check_stability(st: dict) -> None:
    st["max_density_ratio"] = _number(st["max_density_ratio"], "stability.max_density_ratio", positive=True)
    if st["max_density_ratio"] <= 1:
        raise SceneError("scene key 'stability.max_density_ratio' must be > 1")
    st["max_mach"] = _number(st["max_mach"], "stability.max_mach", positive=True)


def has_solids(scene: dict) -> bool:
    """Whether a validated scene has solids (spheres, lattices or a packing file): a coupled scene."""
    sol = scene["solids"]
    return bool(sol["spheres"] or sol["lattices"] or sol["packing_file"])


def dem_steps(t: float, dt: float) -> int:
    """DEM steps of dt [s] that cover t [s]; a step ending within 1e-9 dt of t counts (round-off of t / dt)."""
    return int(math.ceil(t / dt - 1e-9))
