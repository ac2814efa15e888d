"""LIGGGHTS input text from a scene description: the same scene a YADE run reads, as LIGGGHTS commands.

Contact: the linear spring-dashpot of the paper (eqs 9-11) is LIGGGHTS' `hooke/stiffness` normal model
with `absolute_damping on`: F_n = k_n delta - c_n v_n with the scene's k_n [N/m] and c_n [N s/m] taken
as they are (no Young's modulus, no mass scaling), tangential `history` (a spring k_t with Coulomb cap
mu F_n, dashpot c_t). The same values serve sphere-sphere and sphere-wall contacts, as in the YADE scene.
Walls: the vessel and floor/lid are LIGGGHTS primitives (`wall/gran` zcylinder, zplane; meshes dominate
LIGGGHTS' cost), the blades a coarse mesh (two triangles per plate) turned by `move/mesh rotate/variable`
with omega(t) of the scene's schedule.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from sphdem.scene.mixer_geometry import MixerGeometry
from sphdem.scene import SceneError

# Atom types: 1 and 2 are the mixer's two species (one type elsewhere); walls use type 1's material.
WALL_TYPE = 1


def header(lo, hi, n_types: int, skin: float, data_file: Path | None = None, boundary: str = "f f f") -> str:
    """Units, atom style, the box [lo, hi] (from `data_file` when given, which then holds the atoms)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    lines = ["units si", "atom_style granular", "atom_modify map array", f"boundary {boundary}", "newton off",
             "communicate single vel yes"]
    if data_file is not None:
        lines.append(f"read_data {data_file}")
    else:
        lines += [f"region sphdem_box block {lo[0]:.17g} {hi[0]:.17g} {lo[1]:.17g} {hi[1]:.17g} {lo[2]:.17g} "
                  f"{hi[2]:.17g} units box", f"create_box {n_types} sphdem_box"]
    lines += [f"neighbor {skin:.17g} bin", "neigh_modify delay 0"]
    return "\n".join(lines)


def contact_lines(contact: dict, n_types: int) -> str:
    def per_pair(name: str, value: float) -> str:
        return (f"fix sphdem_{name} all property/global {name} peratomtypepair {n_types} "
                + " ".join([f"{value:.17g}"] * (n_types * n_types)))
    return "\n".join([
        per_pair("kn", contact["normal_stiffness"]),
        per_pair("kt", contact["tangential_stiffness"]),
        per_pair("gamman_abs", contact["normal_damping"]),
        per_pair("gammat_abs", contact["tangential_damping"]),
        per_pair("coefficientFriction", contact["friction"]),
        "pair_style gran model hooke/stiffness tangential history absolute_damping on",
        "pair_coeff * *",
    ])


WALL_MODEL = "model hooke/stiffness tangential history"
# wall/gran takes model settings after its own keywords (measured: before "primitive" they are refused).
WALL_SETTINGS = "absolute_damping on"


def linear_contact_like_yade(radii: np.ndarray) -> dict:
    """Sphere-sphere contact of the generic coupled scenes, as yade_scripts/coupled_scene.py has it:
    FrictMat(young 1e7 Pa, poisson 0.3, friction 0.5) gives YADE's linear k_n = E R for equal spheres and
    k_t = 0.3 k_n, no damping. One value for all pairs (the mean radius): YADE's k_n follows each pair's
    radii; the coupled benchmarks have equal spheres."""
    k = 1e7 * float(np.mean(radii))
    return {"normal_stiffness": k, "tangential_stiffness": 0.3 * k, "normal_damping": 0.0, "tangential_damping": 0.0,
            "friction": 0.5}


def write_data(path: Path, centres: np.ndarray, radii: np.ndarray, types: np.ndarray, density: float,
               lo, hi, n_types: int) -> None:
    """A LIGGGHTS data file (atom_style granular: id type diameter density x y z), ids 1..N in order."""
    lines = ["sphdem solids", "", f"{len(radii)} atoms", f"{n_types} atom types", ""]
    for axis, (a, b) in zip("xyz", zip(lo, hi)):
        lines.append(f"{a:.17g} {b:.17g} {axis}lo {axis}hi")
    lines += ["", "Atoms", ""]
    for i, (c, r, t) in enumerate(zip(centres, radii, types)):
        lines.append(f"{i + 1} {int(t)} {2 * r:.17g} {density:.17g} {c[0]:.17g} {c[1]:.17g} {c[2]:.17g}")
    Path(path).write_text("\n".join(lines) + "\n")


def motion_lines(gravity, dt: float, group: str = "all") -> str:
    g = np.asarray(gravity, float)
    gn = float(np.linalg.norm(g))
    lines = [f"timestep {dt:.17g}"]
    if gn > 0:
        u = g / gn
        lines.append(f"fix sphdem_gravity all gravity {gn:.17g} vector {u[0]:.17g} {u[1]:.17g} {u[2]:.17g}")
    lines.append(f"fix sphdem_integrate {group} nve/sphere")
    return "\n".join(lines)


def blade_stl(geo: MixerGeometry, theta: float) -> str:
    """The blades at angle theta [rad] as an ASCII STL: each plate's mid-plane as two triangles."""
    out = ["solid blades"]
    for c in geo.blade_corners(theta):
        for tri in ((c[0], c[1], c[2]), (c[0], c[2], c[3])):
            n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
            n /= np.linalg.norm(n)
            out.append(f"facet normal {n[0]:.9e} {n[1]:.9e} {n[2]:.9e}")
            out.append("outer loop")
            out += [f"vertex {v[0]:.17g} {v[1]:.17g} {v[2]:.17g}" for v in tri]
            out += ["endloop", "endfacet"]
    out.append("endsolid blades")
    return "\n".join(out) + "\n"


def omega_expression(m: dict, dt: float) -> str:
    """omega(t) [rad/s] of sphdem.scene.rotation_schedule.BladeSchedule as a LIGGGHTS equal-style formula, taken
    at the middle of the step, as the YADE scene does, so the angle turned is the schedule's integral.
    move/mesh evaluates it with `time` already at the end of the step, so the middle is time - dt/2
    (measured: with time + dt/2 the blades led the schedule by omega dt = 4.7e-4 rad; with time - dt/2
    they match it to the 6-digit dump, 6e-6 rad). LIGGGHTS 3.8 formulas have no scalar min/max: the
    ramp's clamp of x to [0, 1] is (|x| - |x - 1| + 1) / 2."""
    t = f"(time-{0.5 * dt:.17g})"
    if m["ramp_time"] > 0:
        x = f"(({t}-{m['start_time']:.17g})/{m['ramp_time']:.17g})"
        ramp = f"0.5*(abs({x})-abs({x}-1)+1)"
    else:
        ramp = f"({t}>{m['start_time']:.17g})"
    expr = f"{m['omega']:.17g}*{ramp}"
    if m["stop_time"] is not None:
        expr += f"*({t}<{m['stop_time']:.17g})"
    return f'"{expr}"'


def mixer_walls(m: dict, stl_path: Path, moving: bool, dt: float = 0.0) -> str:
    """Floor, lid and vessel as primitives; the blades as a mesh, turning when `moving`."""
    geo = MixerGeometry.from_scene(m)
    stl_path.write_text(blade_stl(geo, math.radians(m["initial_angle_deg"])))
    cx, cy = geo.axis_center
    z0, z1 = geo.floor_z, geo.floor_z + geo.vessel_height
    lines = [
        f"fix sphdem_floor all wall/gran {WALL_MODEL} primitive type {WALL_TYPE} zplane {z0:.17g} {WALL_SETTINGS}",
        f"fix sphdem_lid all wall/gran {WALL_MODEL} primitive type {WALL_TYPE} zplane {z1:.17g} {WALL_SETTINGS}",
        f"fix sphdem_vessel all wall/gran {WALL_MODEL} primitive type {WALL_TYPE} zcylinder "
        f"{geo.vessel_radius:.17g} {cx:.17g} {cy:.17g} {WALL_SETTINGS}",
        f"fix sphdem_blades all mesh/surface file {stl_path} type {WALL_TYPE}",
        f"fix sphdem_blade_wall all wall/gran {WALL_MODEL} mesh n_meshes 1 meshes sphdem_blades {WALL_SETTINGS}",
    ]
    if moving:
        lines += [f"variable sphdem_omega equal {omega_expression(m, dt)}",
                  f"fix sphdem_turn all move/mesh mesh sphdem_blades rotate/variable origin {cx:.17g} {cy:.17g} "
                  f"{z0:.17g} axis 0 0 1 omega v_sphdem_omega"]
    return "\n".join(lines)


def check_supported(scene: dict) -> None:
    m = scene["mixer"]
    if m is not None and not m["solid_rotation"]:
        raise SceneError("mixer.solid_rotation = false is not available with --dem liggghts (LIGGGHTS 3.8 has no "
                         "fix that blocks rotations only); use --dem yade, or leave it true")
