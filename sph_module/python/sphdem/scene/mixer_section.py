"""The scene's 'mixer' section and its expansion into the keys both sides read.

A mixer scene gives the vessel, blades, schedule, solids and liquid content here; expand() derives the
liquid's walls, domain and initial region, the solids (from the settled packing file once it exists),
the DEM contact parameters and time step, and checks them (contact.py). The derived keys (walls,
domain, liquid.regions) are refused in a mixer scene: they have exactly one source, this section.
"""
from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np

from sphdem.scene.mixer_contact import CONTACT_SCHEMA, check_contact, resolve_contact
from sphdem.scene.mixer_geometry import MixerGeometry
from sphdem.scene.rotation_schedule import BladeSchedule
from sphdem.scene.values import SceneError, fill_section as _fill, number as _number, vector3 as _vector

MIXER_REACH_UPDATE_STEPS = 20  # DEM steps between updates of YADE's exchanged list (coupling.reach_update_steps)

MIXER_SCHEMA = {
    "vessel_diameter": (0.4, "[m] (Table 3)"),
    "vessel_height": (0.4, "[m] (Table 3); closed by a lid"),
    "axis_center": ([0.0, 0.0], "(x, y) of the vessel axis [m]"),
    "floor_z": (0.0, "height of the vessel floor [m]"),
    "vessel_segments": (64, "facets around the DEM's polygonal vessel (circumscribed about the liquid's cylinder)"),
    "blade_count": (4, "flat blades at equal angles (Table 3)"),
    "blade_length": (0.192, "radial extent of a blade plate [m] (Table 3)"),
    "blade_height": (0.045, "blade plate width along its inclined face [m] (Table 3)"),
    "blade_rake_angle_deg": (135.0, "angle between blade face and direction of motion [deg] (Table 3); 90 = vertical"),
    "blade_thickness": (0.004, "thickness of the liquid's blade box [m] (DEM blades are facets)"),
    "blades_from_dem": (False, "the liquid's blades are the DEM's blade mesh (`--dem liggghts`: its mid-plane "
                               "triangles as a sheet blade_thickness thick, following LIGGGHTS' move/mesh), not "
                               "boxes turned on the schedule: the built-in mixer with its walls from the DEM"),
    "blade_clearance": (0.002, "gap between floor and blade bottom edge [m]"),
    "hub_radius": (0.0, "radius where the blades start [m]"),
    "omega": (10.0, "final blade angular velocity [rad/s] (Table 3), + = counter-clockwise seen from above"),
    "ramp_time": (0.5, "linear ramp from rest to omega [s] (Table 3)"),
    "start_time": (0.2, "blades start at this time [s], after the liquid has settled onto the bed"),
    "stop_time": (None, "blades stop at this time [s]; default: never"),
    "initial_angle_deg": (0.0, "blade angle at rest [deg]"),
    "solid_diameter": (0.01, "[m] (Table 4)"),
    "solid_count": (19440, "number of solid spheres (Table 4); two species, one per half"),
    "solid_rotation": (True, "false: the solids do not rotate (the paper's DEM ignores torque, sec 2.2); YADE then "
                             "skips their rotation"),
    "liquid_content": (0.094, "liquid volume / (liquid + solid volume) [-]; Table 4's 1060 liquid with "
                              "19,440 solids is 0.094"),
    "liquid_placement": ("on_top", "'on_top': the liquid is generated on top of the settled bed (the paper, sec 4.1); "
                                   "'in_bed': spread through the bed's pores (a pre-wetted bed). A viscous liquid "
                                   "on top enters the bed at Darcy's q = k g / nu, ~1e-4 m/s at nu = 0.04 m^2/s "
                                   "with 20 mm solids, so over a few seconds it stays on top (docs/mixer.md)"),
    "fill_spacing": (1.15, "solids are generated on a lattice of this spacing / d before they settle"),
    "fill_jitter": (0.05, "random offset of each generated solid, fraction of d"),
    "fill_damping": (0.3, "YADE NewtonIntegrator damping while the bed settles (fill only)"),
    "fill_max_time": (3.0, "longest settling time before the fill stops with an error [s]"),
    "fill_rest_speed": (0.02, "the bed is at rest when 99 % of its solids are slower than this [m/s]"),
    "packing_file": (None, "settled bed (npz: centres, radii, species); made by the fill when missing"),
    "refill": ("auto", "'auto': refill when the bed's fill parameters (geometry, solids, contact) changed; "
                       "'never': use packing_file as it is (e.g. one bed for a contact-law study)"),
    "record_interval": (0.05, "time between frames of the /mixer HDF5 group [s]"),
    "rve_size": ([0.03, 0.03, 0.04], "RVE of the local-average mixing index [m] (sec 4.3)"),
    "seed": (1, "random seed of the fill jitter and of the liquid's initial thinning"),
}

DERIVED_KEYS = ("walls", "domain")


def mixer_defaults(section: dict) -> dict:
    m = _fill(section, MIXER_SCHEMA, "mixer")
    positive = ["vessel_diameter", "vessel_height", "blade_length", "blade_height", "blade_thickness",
                "solid_diameter", "ramp_time", "fill_spacing", "fill_max_time", "fill_rest_speed",
                "record_interval"]
    for key in positive:
        m[key] = _number(m[key], f"mixer.{key}", positive=True)
    for key in ("blade_clearance", "hub_radius", "start_time", "fill_jitter", "fill_damping", "floor_z"):
        m[key] = _number(m[key], f"mixer.{key}", nonnegative=key != "floor_z")
    m["omega"] = _number(m["omega"], "mixer.omega", unit="rad/s")
    m["initial_angle_deg"] = _number(m["initial_angle_deg"], "mixer.initial_angle_deg")
    if not 0 < m["blade_rake_angle_deg"] < 180:
        raise SceneError(f"mixer.blade_rake_angle_deg = {m['blade_rake_angle_deg']}: must be in (0, 180) deg")
    for key in ("blade_count", "solid_count", "vessel_segments", "seed"):
        if not isinstance(m[key], int) or m[key] < (0 if key == "seed" else 1):
            raise SceneError(f"mixer.{key} = {m[key]!r}: must be a positive integer")
    if m["vessel_segments"] < 12:
        raise SceneError("mixer.vessel_segments must be >= 12")
    if m["liquid_placement"] not in ("on_top", "in_bed"):
        raise SceneError(f"mixer.liquid_placement = {m['liquid_placement']!r}: must be 'on_top' or 'in_bed'")
    if not 0 <= m["liquid_content"] < 1:
        raise SceneError(f"mixer.liquid_content = {m['liquid_content']}: must be in [0, 1)")
    if len(m["axis_center"]) != 2:
        raise SceneError("mixer.axis_center must be [x, y]")
    m["rve_size"] = _vector(m["rve_size"], "mixer.rve_size")
    if min(m["rve_size"]) <= 0:
        raise SceneError("mixer.rve_size must be > 0 on every axis")
    if m["stop_time"] is not None:
        m["stop_time"] = _number(m["stop_time"], "mixer.stop_time", positive=True)
    d = m["solid_diameter"]
    r_vessel = 0.5 * m["vessel_diameter"]
    if m["hub_radius"] + m["blade_length"] + 0.5 * m["blade_thickness"] >= r_vessel:
        raise SceneError(f"mixer.blade_length = {m['blade_length']} m: the blade tip (hub + length) must stay inside "
                         f"the vessel radius {r_vessel} m")
    if not isinstance(m["solid_rotation"], bool):
        raise SceneError("mixer.solid_rotation must be true or false")
    if m["refill"] not in ("auto", "never"):
        raise SceneError(f"mixer.refill = {m['refill']!r}: must be 'auto' or 'never'")
    if m["fill_spacing"] < 1.0:
        raise SceneError("mixer.fill_spacing must be >= 1 (generated solids must not overlap)")
    return m


def read_packing(path) -> dict:
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def liquid_count(m: dict, dx: float) -> int:
    """Liquid particles (volume dx^3 each) for the liquid content of the scene."""
    solid_volume = m["solid_count"] * math.pi * m["solid_diameter"] ** 3 / 6
    c = m["liquid_content"]
    return int(round(c / (1 - c) * solid_volume / dx ** 3))


def expand(raw: dict) -> dict:
    """A copy of the raw scene with the mixer's derived keys filled in (see module docstring)."""
    raw = copy.deepcopy(raw)
    for key in DERIVED_KEYS:
        if raw.get(key):
            raise SceneError(f"scene key '{key}' is derived from the 'mixer' section in a mixer scene; remove it")
    if raw.get("liquid", {}).get("regions"):
        raise SceneError("scene key 'liquid.regions' is derived from the 'mixer' section (the liquid is "
                         "generated on top of the settled bed); remove it")
    m = mixer_defaults(raw["mixer"])
    raw["mixer"] = m
    geo = MixerGeometry.from_scene(m)
    d = m["solid_diameter"]
    liq = raw.setdefault("liquid", {})
    liq.setdefault("particle_spacing", d)       # Table 4: liquid particles of the solids' 10 mm
    liq.setdefault("smoothing_length_factor", 1.0)  # h = 2 r = d (sec 4.5: h in [1.5 r, 3 r])
    liq.setdefault("sound_speed", 30.0)          # Table 4
    liq.setdefault("kinematic_viscosity", 0.2)   # Table 4 [m^2/s]
    dx = float(liq["particle_spacing"])
    wm = raw.setdefault("wall_model", {})
    if wm.setdefault("type", "spring_dashpot") != "spring_dashpot":
        raise SceneError("wall_model.type must be 'spring_dashpot' in a mixer scene: the blades move, and the paper "
                         "uses LSD walls for the liquid as for the solids (sec 4.1)")
    raw["walls"] = geo.liquid_walls()
    cx, cy = m["axis_center"]
    r, margin = geo.vessel_radius, 2 * dx
    raw["domain"] = {"lo": [cx - r - margin, cy - r - margin, m["floor_z"] - margin],
                     "hi": [cx + r + margin, cy + r + margin, m["floor_z"] + m["vessel_height"] + margin]}

    sol = raw.setdefault("solids", {})
    sol.setdefault("density", 1000.0)  # Table 4
    if sol.get("spheres") or sol.get("lattices"):
        raise SceneError("solids.spheres / solids.lattices are not used in a mixer scene: the solids come from "
                         "mixer.solid_count and the fill")
    packing = m["packing_file"]
    if packing is not None and Path(packing).exists():
        bed = read_packing(packing)
        if len(bed["radii"]) != m["solid_count"]:
            raise SceneError(f"mixer.packing_file {packing} holds {len(bed['radii'])} solids, the scene asks for "
                             f"mixer.solid_count = {m['solid_count']}: delete the file to refill")
        bed_top = float(np.max(bed["centres"][:, 2] + bed["radii"]))
        sol["packing_file"] = str(packing)
    else:  # before the fill: a bed of packing fraction 0.6 (only for checks and estimates)
        bed_top = m["floor_z"] + m["solid_count"] * math.pi * d ** 3 / 6 / (0.6 * math.pi * r * r)
        sol["packing_file"] = None
    bed_height = bed_top - m["floor_z"]
    if bed_top + dx > m["floor_z"] + m["vessel_height"]:
        raise SceneError(f"mixer.solid_count = {m['solid_count']}: the bed ({bed_height:.3g} m) does not fit the vessel "
                         f"height {m['vessel_height']} m")

    count = liquid_count(m, dx)
    if count == 0:
        raise SceneError(f"mixer.liquid_content = {m['liquid_content']} gives no liquid particle of spacing {dx} m "
                         "(a dry mixer needs no liquid side and is not supported yet)")
    per_layer = math.pi * (r - 0.5 * dx) ** 2 / dx ** 2
    if m["liquid_placement"] == "in_bed":
        # The liquid particles are drawn at random from the lattice points of the bed's whole height (count
        # of them, liquid.count below), so they start spread through its pores at the liquid content's
        # saturation; the finite-volume spheres push them off the solids within the first steps.
        layers = max(1, math.floor(bed_height / dx))
        if layers * per_layer < count:
            raise SceneError(f"mixer.liquid_content = {m['liquid_content']}: {count} liquid particles do not fit "
                             f"the bed's {int(layers * per_layer)} lattice points (mixer.liquid_placement = 'in_bed')")
        bottom = m["floor_z"] + 0.5 * dx * 1.01
    else:
        layers = max(1, math.ceil(1.05 * count / per_layer))
        bottom = bed_top + 0.5 * dx * 1.01
    # Viscosity and drag by backward Euler unless the scene says otherwise: a liquid particle among the
    # solids shares the Kozeny-Carman drag of several of them, and its explicit bound 0.5 / sum gamma is far
    # below the DEM step (in the pores ~50x at nu = 0.2 m^2/s; on top of the bed 2-6 sub-steps per DEM
    # step). Measured on the default mixer (LIGGGHTS, two seeds each, 2026-12-21): the seed-mean xi(t) of
    # the two solvers differs by RMS 0.017, inside the seed scatter (2 sigma = 0.020), with 1 liquid
    # sub-step instead of 2-3 (docs/mixer.md).
    liq.setdefault("viscosity_solver", "implicit")
    liq["regions"] = [{"cylinder": {"center": [cx, cy, bottom], "axis": [0, 0, 1],
                                    "radius": r - 0.5 * dx, "length": layers * dx}}]
    liq["count"] = count
    liq["count_seed"] = m["seed"]

    cp = raw.setdefault("coupling", {})
    # eq 19's C: the paper used its fitted 8.07e-7 m^2 in the mixer too. Our U-tube calibration (C = 70.9 m^2)
    # is tied to that case's R = 0.5 m and h = 2.6 m; applied to 5-10 mm solids it gives lambda ~ 1e5 and a
    # liquid step of 1e-7 s. How C carries over between scales is not settled (it has units of m^2 while
    # lambda should depend on h/R), so the mixer follows the paper unless the scene says otherwise.
    cp.setdefault("darcy_constant", 8.07e-7)
    # YADE exchanges only the solids within reach of the liquid, refreshed every 20 DEM steps, and every
    # solid around each /mixer frame (yade_scripts/mixer_scene.py): FoamCoupling's exchange costs ~1 us
    # per solid and step, and on top of the bed the liquid reaches 7-30 % of them. Checkpoints need the
    # whole list (sphdem/yade/coupled_run.py), so a scene that writes them exchanges every solid.
    wants_checkpoints = bool((raw.get("output") or {}).get("checkpoint_interval"))
    cp.setdefault("reach_update_steps", 0 if wants_checkpoints else MIXER_REACH_UPDATE_STEPS)
    dem = raw.setdefault("dem", {})
    if m["blades_from_dem"]:
        if not isinstance(m["blades_from_dem"], bool):
            raise SceneError(f"scene key 'mixer.blades_from_dem' = {m['blades_from_dem']!r}: must be true or false")
        # The blade mesh of the generated LIGGGHTS script (sphdem/liggghts/script.py: fix sphdem_blades).
        dem["walls_to_liquid"] = True
        dem["wall_sheets"] = {"sphdem_blades": float(m["blade_thickness"])}
    schedule = BladeSchedule.from_scene(m)
    contact = _fill(dem.get("contact") or {}, CONTACT_SCHEMA, "dem.contact")
    contact = resolve_contact(contact, d, float(sol["density"]), schedule.tip_speed(geo.tip_radius))
    if dem.get("dt") is None:
        dem["dt"] = contact["default_dt"]
    dt = _number(dem["dt"], "dem.dt", positive=True, unit="s")
    g = abs(float(raw.get("gravity", [0, 0, -9.81])[2]))
    contact["notes"] = check_contact(contact, dt, d, float(sol["density"]), bed_height, g)
    dem["contact"] = contact
    m["bed_top"] = bed_top
    m["liquid_count"] = count
    out = raw.setdefault("output", {})
    out.setdefault("snapshot_interval", 0)  # the /mixer frames hold the particles; no liquid-only snapshots
    return raw
