"""Single sphere settling in a viscous liquid (paper section 3.1): terminal velocity against Stokes."""
from __future__ import annotations

import h5py
import numpy as np


def stokes_velocity(solid_density: float, liquid_density: float, kinematic_viscosity: float, radius: float,
                    g: float = 9.81) -> float:
    """Eq 26: V = 2 (rho_s - rho_l) g R^2 / (9 mu), mu = rho_l nu [m/s]."""
    return 2 * (solid_density - liquid_density) * g * radius ** 2 / (9 * liquid_density * kinematic_viscosity)


def haberman_sayre_factor(radius: float, cylinder_radius: float) -> float:
    """Drag increase of a sphere on the axis of a cylinder (Haberman & Sayre 1958); the settling speed
    in the cylinder is V_Stokes / factor. Valid for R / R_c up to about 0.6."""
    lam = radius / cylinder_radius
    return (1 - 0.75857 * lam ** 5) / (1 - 2.1050 * lam + 2.0865 * lam ** 3 - 1.7068 * lam ** 5 + 0.72603 * lam ** 6)


def terminal_velocity(path, settle_fraction: float = 0.5) -> dict:
    """Mean and spread of the first sphere's vertical speed over the last (1 - settle_fraction) of the run."""
    with h5py.File(path) as f:
        t = f["coupled/time"][()]
        vz = f["coupled/sphere_velocity"][:, 0, 2]
        z = f["coupled/sphere_position"][:, 0, 2]
    window = t >= settle_fraction * t[-1]
    return {"terminal_velocity": float(-vz[window].mean()), "spread": float(vz[window].std()),
            "window_s": [float(t[window][0]), float(t[-1])], "time": t.tolist(), "vz": vz.tolist(), "z": z.tolist()}


def report(path, scene: dict) -> dict:
    sphere = scene["solids"]["spheres"][0]
    vessel = [w for w in scene["walls"] if "cylinder" in w]
    v_stokes = stokes_velocity(scene["solids"]["density"], scene["liquid"]["rest_density"],
                               scene["liquid"]["kinematic_viscosity"], sphere["radius"],
                               float(np.linalg.norm(scene["gravity"])))
    out = terminal_velocity(path)
    out["stokes_velocity"] = v_stokes
    out["relative_error_unbounded"] = out["terminal_velocity"] / v_stokes - 1
    out["reference_velocity"] = v_stokes
    if vessel:
        # The sphere settles on the axis of a cylinder: its reference is Stokes slowed by the wall.
        factor = haberman_sayre_factor(sphere["radius"], vessel[0]["cylinder"]["radius"])
        out["wall_factor"] = factor
        out["stokes_in_cylinder"] = out["reference_velocity"] = v_stokes / factor
    out["relative_error"] = out["terminal_velocity"] / out["reference_velocity"] - 1
    return out


def plot(runs: dict, v_stokes: float, out_png) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for label, r in runs.items():
        ax.plot(r["time"], -np.array(r["vz"]), label=label)
    ax.axhline(v_stokes, color="k", ls="--", label=f"Stokes {v_stokes:.3f} m/s (eq 26)")
    ax.set_ylim(0, 3 * v_stokes)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("settling speed [m/s]")
    ax.set_title("Single sphere settling (paper sec 3.1)\nR = 0.5 m, 5000 in 1000 kg/m3, nu = 10 m2/s", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out_png, dpi=120)
    plt.close(fig)
