"""Verification cases as functions: each runs a study scene at a given resolution and returns its
error against the reference, the cost, and (optionally) a plot. The tests call these at coarse
settings; `python3 studies/validate.py` calls them at full settings and writes the table in
docs/validation.md.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import h5py
import numpy as np

from sphdem import scene as scene_mod
from sphdem.analysis import dam_break
from sphdem.analysis.analytic import couette_startup, hydrostatic_pressure, poiseuille_startup
from sphdem.analysis.probes import interpolate
from sphdem.liquid.output import read_snapshots
from sphdem.liquid.run import run_scene

STUDIES = Path(__file__).resolve().parents[3] / "studies"


def load(name: str, overrides: dict) -> dict:
    return scene_mod.load(STUDIES / name / "scene.json", overrides)


def _cost(result: dict) -> dict:
    return {"wall_time_s": result["wall_time_s"], "steps": result["steps"],
            "us_per_liquid_particle_step": result["us_per_liquid_particle_step"], "n_liquid": result["n_liquid"]}


def _run_between_plates(case: str, gap: float, layers: int, t_end: float, workdir: Path) -> tuple[Path, dict]:
    """Runs studies/<case> (liquid between two plates, periodic in x and y) with the gap [m] resolved by
    `layers` particles, five snapshots; returns (result file, run result)."""
    dx = gap / layers
    side = 10 * dx  # periodic sides must hold 3 neighbour cells of 2h + skin
    scene = load(case, {"liquid.particle_spacing": dx, "domain.hi": [side, side, gap],
                        "liquid.regions": [{"box": {"lo": [0, 0, 0], "hi": [side, side, gap]}}],
                        "time.end": t_end, "output.snapshot_interval": t_end / 5})
    out = Path(workdir) / f"{case}_{layers}.h5"
    return out, run_scene(scene, out, quiet=True)


def poiseuille(layers: int, t_end: float, workdir: Path, plot: bool = False) -> dict:
    """L2 velocity error of body-force driven Poiseuille flow, gap L = 1 mm resolved by `layers` particles."""
    gap, force, nu = 1e-3, 2e-4, 1e-6
    out, result = _run_between_plates("poiseuille", gap, layers, t_end, workdir)
    snaps = read_snapshots(out)
    errors = []
    for snap in snaps[1:]:
        exact = poiseuille_startup(snap["position"][:, 2], snap["time"], force, nu, gap)
        errors.append(float(np.sqrt(((snap["velocity"][:, 0] - exact) ** 2).sum() / (exact ** 2).sum())))
    summary = {"case": "poiseuille", "layers": layers, "t_end": t_end, "status": result["status"],
               "l2_error": errors[-1], "l2_error_history": errors, **_cost(result)}
    if plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(5.5, 4))
        z = np.linspace(0, gap, 200)
        for snap in snaps[1:]:
            line, = ax.plot(poiseuille_startup(z, snap["time"], force, nu, gap) * 1e6, z * 1e3, "-")
            ax.plot(snap["velocity"][::7, 0] * 1e6, snap["position"][::7, 2] * 1e3, ".", ms=3, color=line.get_color(),
                    label=f"t = {snap['time']:.2f} s")
        ax.set_xlabel("u_x [um/s]")
        ax.set_ylabel("z [mm]")
        ax.set_title(f"Poiseuille start-up, L/dx = {layers} (lines: series solution)")
        ax.legend(fontsize=8)
        fig.tight_layout()
        summary["plot"] = str(Path(workdir) / f"poiseuille_{layers}.png")
        fig.savefig(summary["plot"], dpi=120)
        plt.close(fig)
    return summary


def couette(layers: int, t_end: float, workdir: Path) -> dict:
    """Velocity error of Couette start-up (studies/couette: the top plate slides at U = 1 mm/s from t = 0),
    gap L = 1 mm resolved by `layers` particles: the largest |u - u_exact| / U over the particles, and the
    L2 error relative to the exact profile, at every snapshot after the start."""
    gap, speed, nu = 1e-3, 1e-3, 1e-6
    out, result = _run_between_plates("couette", gap, layers, t_end, workdir)
    max_errors, l2_errors, times = [], [], []
    for snap in read_snapshots(out)[1:]:
        exact = couette_startup(snap["position"][:, 2], snap["time"], speed, nu, gap)
        u = snap["velocity"][:, 0]
        times.append(snap["time"])
        max_errors.append(float(np.abs(u - exact).max() / speed))
        l2_errors.append(float(np.sqrt(((u - exact) ** 2).sum() / (exact ** 2).sum())))
    transverse = max(float(np.abs(snap["velocity"][:, 1:]).max()) for snap in read_snapshots(out)) / speed
    return {"case": "couette", "layers": layers, "t_end": t_end, "status": result["status"], "times": times,
            "max_error": max_errors, "l2_error": l2_errors, "transverse_speed": transverse, **_cost(result)}


def ghia(reynolds: int = 100) -> dict:
    """Ghia, Ghia & Shin (1982) at Re = 100 or 1000 (studies/lid_driven_cavity/reference/ghia1982_re*.csv):
    {'u_vertical': (heights, u / U), 'v_horizontal': (x, v / U)}, positions over the side length."""
    table = STUDIES / "lid_driven_cavity" / "reference" / f"ghia1982_re{reynolds}.csv"
    if not table.exists():
        raise ValueError(f"reynolds = {reynolds}: Ghia's tables are stored for Re = 100 and 1000 only")
    rows = [line.split(",") for line in table.read_text().splitlines() if line and not line.startswith("#")][1:]
    out = {}
    for name in ("u_vertical", "v_horizontal"):
        pts = [(float(p), float(v)) for n, p, v in rows if n == name]
        out[name] = (np.array([p for p, _ in pts]), np.array([v for _, v in pts]))
    return out


def lid_driven_cavity(layers: int, t_end: float, workdir: Path, average_last: int = 3, reynolds: int = 100,
                      overrides: dict | None = None, label: str = "") -> dict:
    """Lid-driven cavity at Re = 100 or 1000 (studies/lid_driven_cavity; nu = U L / Re with U = L = 1), the
    side resolved by `layers` particles, against Ghia, Ghia & Shin (1982): u along the vertical centreline
    and the vertical velocity along the horizontal centreline, kernel-interpolated at the table's interior
    points from the last `average_last` snapshots (1 s apart) averaged. Returns the largest deviation of
    each over the lid speed (errors in units of U, as the table gives them). `overrides`: more scene keys
    (density method, shifting)."""
    dx = 1.0 / layers
    side = 10 * dx  # periodic thickness: 3 neighbour cells of 2h + skin
    scene = load("lid_driven_cavity", {"liquid.particle_spacing": dx, "domain.hi": [1.0, side, 1.0],
                                       "liquid.regions": [{"box": {"lo": [0, 0, 0], "hi": [1.0, side, 1.0]}}],
                                       "liquid.kinematic_viscosity": 1.0 / reynolds,
                                       "time.end": t_end, "output.snapshot_interval": 1.0, **(overrides or {})})
    out = Path(workdir) / f"lid_driven_cavity_re{reynolds}_{layers}{label}.h5"
    result = run_scene(scene, out, quiet=True)
    return {"case": "lid_driven_cavity", "reynolds": reynolds, "layers": layers, "t_end": t_end,
            "status": result["status"], **cavity_centrelines(out, average_last, reynolds), **_cost(result)}


def cavity_centrelines(result_file: Path, average_last: int = 3, reynolds: int = 100) -> dict:
    """The centreline velocities of a lid-driven cavity result (unit square in x-z, periodic in y) at the
    interior points of Ghia's tables, from its last `average_last` snapshots averaged, and the largest
    deviation of each line over the lid speed (1 m/s)."""
    with h5py.File(result_file, "r") as f:
        h, m = f["parameters"].attrs["smoothing_length"], f["parameters"].attrs["particle_mass"]
        side = json.loads(f.attrs["scene"])["domain"]["hi"][1]
    snaps = read_snapshots(result_file)[-average_last:]
    table = ghia(reynolds)
    found = {"averaged_times": [s["time"] for s in snaps]}
    for name, axis_along, component in (("u_vertical", 2, 0), ("v_horizontal", 0, 2)):
        positions, reference = table[name]
        inside = (positions > 0) & (positions < 1)
        probes = np.full((inside.sum(), 3), 0.5)
        probes[:, 1] = 0.5 * side
        probes[:, axis_along] = positions[inside]
        values = np.mean([interpolate(probes, s["position"], s["velocity"][:, component], m / s["density"], h)
                          for s in snaps], axis=0)
        found[name] = {"positions": positions[inside].tolist(), "sph": values.tolist(),
                       "ghia": reference[inside].tolist(), "max_error": float(np.max(np.abs(values - reference[inside])))}
    return found


def hydrostatic(spacing: float, t_end: float, workdir: Path, overrides: dict | None = None, label: str = "") -> dict:
    """Probe pressure error on the tank axis against rho0 g (H - z), the largest single-particle error in
    the interior, and the largest spurious speed. `overrides`: more scene keys (the density method)."""
    H, g, rho0 = 0.2, 9.81, 1000.0
    scene = load("hydrostatic", {"liquid.particle_spacing": spacing, "time.end": t_end,
                                 "liquid.hydrostatic_start": True, "output.snapshot_interval": 0, **(overrides or {})})
    out = Path(workdir) / f"hydrostatic_{spacing}{label}.h5"
    result = run_scene(scene, out, quiet=True)
    h = scene["liquid"]["smoothing_length_factor"] * spacing
    last = read_snapshots(out)[-1]
    with h5py.File(out) as f:
        mass = f["parameters"].attrs["particle_mass"]
    # Probes on the tank axis, at least one kernel support (2h) from the floor and the free surface.
    z = np.linspace(2 * h, H - 2 * h, 15)
    probes = np.stack([np.full_like(z, 0.05), np.full_like(z, 0.05), z], axis=1)
    p = interpolate(probes, last["position"], last["pressure"], mass / last["density"], h)
    probe_error = np.abs(p - hydrostatic_pressure(z, H, rho0, g)) / (rho0 * g * H)
    x = last["position"]
    interior = np.all((x > 2 * h) & (x < np.array([0.1, 0.1, H]) - 2 * h), axis=1)
    particle_error = np.abs(last["pressure"] - hydrostatic_pressure(x[:, 2], H, rho0, g))[interior] / (rho0 * g * H)
    return {"case": "hydrostatic", "spacing": spacing, "t_end": t_end, "status": result["status"],
            "density_method": scene["liquid"]["density"]["method"],
            "probe_error_max": float(probe_error.max()), "particle_error_max": float(particle_error.max()),
            "probe_z": z.tolist(), "probe_pressure": p.tolist(),
            "max_speed": float(np.linalg.norm(last["velocity"], axis=1).max()),
            "speed_scale_sqrt_gH": math.sqrt(g * H), **_cost(result)}


def dam_break_front(spacing: float, t_end: float, workdir: Path, plot: bool = True, overrides: dict | None = None,
                    label: str = "") -> dict:
    """Surge front against Martin & Moyce (1952, 2.25 in column) up to t_end. `overrides`: more scene keys
    (density method, shifting), `label`: appended to the output names."""
    scene = load("dam_break", {"liquid.particle_spacing": spacing, "time.end": t_end, "output.snapshot_interval": 0.01,
                               **(overrides or {})})
    out = Path(workdir) / f"dam_break_{spacing}{label}.h5"
    result = run_scene(scene, out, quiet=True)
    report = dam_break.report(out, scene, Path(workdir) / f"dam_break_{spacing}{label}.png" if plot else None)
    return {"case": "dam_break", "spacing": spacing, "t_end": t_end, "status": result["status"],
            "density_method": scene["liquid"]["density"]["method"],
            "shifting": scene["liquid"]["shifting"]["enabled"],
            "front_max_abs_relative_error": report["max_abs_relative_error"],
            "front_relative_error": report["relative_error"], "T": report["T"], "plot": report.get("plot"),
            **_cost(result)}


def dam_break_demo(scene_path: Path, out_h5: Path) -> int:
    """`sphdem demo`: runs the dam break, writes HDF5, a front plot against Martin & Moyce and a JSON summary."""
    scene = scene_mod.load(scene_path)
    result = run_scene(scene, out_h5)
    if result["status"] != "completed":
        return 3
    out_h5 = Path(out_h5)
    summary = dam_break.report(out_h5, scene, out_h5.with_suffix(".front.png"))
    summary["run"] = dict(result)
    out_h5.with_suffix(".summary.json").write_text(json.dumps(summary, indent=1))
    print(f"[sphdem] front vs Martin & Moyce: max |dZ|/Z = {100 * summary['max_abs_relative_error']:.1f} % "
          f"over T <= {max(summary['T']):.2f}; plot {summary['plot']}")
    return 0


def u_tube(workdir: Path, scene_file: str = "scene_short.json", overrides: dict | None = None, block: bool = True,
           plot: bool = True, timeout_s: float | None = None, control: str | Path | None = None,
           dem: str = "yade", **fit_args) -> dict:
    """U-tube through a porous block (paper sec 3.2): runs studies/u_tube/<scene_file> coupled with YADE
    (sphdem.yade.coupled_run.run_coupled_scene) and returns the eq 27-29 fit of sphdem.analysis.u_tube
    (rate, R^2, window, K, permeability k, C of eq 29, or the envelope fit when the tube oscillates)
    with the wall time. `overrides`: scene keys ({'coupling.darcy_constant': 1e-2}), also named in the output
    file's name. block=False is the
    control without the porous block: the solids are removed and the scene runs through `sphdem run`
    (no YADE), the liquid filling the block's place. `control`: the HDF5 of such a control run; its
    manometer frequency then corrects the eq 27 K for inertia (`inertia_corrected`), or, for an
    oscillating run, its envelope rate is subtracted to give the block's own share (`block_share`).
    dem="liggghts" runs the block with LIGGGHTS in process instead of YADE."""
    import time as wallclock

    from sphdem.analysis import u_tube as analysis
    from sphdem.dem_backends import backend

    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    scene_path = STUDIES / "u_tube" / scene_file
    overrides = dict(overrides or {})
    tag = Path(scene_file).stem + ("" if block else "_no_block") + backend(dem).result_suffix + "".join(
        f"_{key}-{value}".replace("/", "_") for key, value in overrides.items())
    out = workdir / f"{tag}.h5"
    start = wallclock.perf_counter()
    if block:
        code = backend(dem).run_coupled(scene_path, out, overrides, 1, timeout_s, False)
        status = "completed" if code == 0 else f"exit code {code}"
    else:
        scene = scene_mod.load(scene_path, {**overrides, "solids.lattices": [], "solids.spheres": []})
        status = run_scene(scene, out, quiet=True)["status"]
    wall = wallclock.perf_counter() - start
    summary = {"case": "u_tube", "scene": scene_file, "overrides": overrides, "block": block, "status": status,
               "wall_time_s": wall, "output": str(out)}
    if not out.exists():
        return summary
    result = analysis.report(out, workdir / f"{tag}.png" if plot else None, control_path=control, **fit_args)
    run_status = result.pop("status")
    if status == "completed":
        status = run_status
    return {**result, **summary, "status": status}


def taylor_green(cells: int, t_end: float, overrides: dict | None = None, perturbation: float = 0.1,
                 samples: int = 10) -> dict:
    """Kinetic-energy decay of the doubly periodic Taylor-Green vortex (studies/taylor_green) against
    exp(-16 pi^2 nu t / L^2), with L / dx = `cells`.

    The particles start on the lattice displaced by a uniform random amount of up to `perturbation` dx
    per axis (seeded). On the exact lattice the stagnation points stretch the particle rows into a
    regular, ever more anisotropic arrangement whose concentration gradient is zero at every particle,
    so no shift can act until it breaks down all at once (measured: energy 60 % low by t = 0.25 s with
    or without shifting); the perturbation breaks that symmetry from the start, as any stirred liquid's
    disorder does. Returns the fitted decay rate's relative error and the energy error at t_end."""
    import time as _time
    from sphdem import _core
    from sphdem.liquid.build import make_config, make_particles
    L, U = 1.0, 1.0  # [m], [m/s]: the scene's box and speed scale
    dx = L / cells
    box = [L, L, 10 * dx]  # 10 layers: a periodic axis must hold three neighbour cells of 2h + skin
    scene = load("taylor_green", {"time.end": t_end, "liquid.particle_spacing": dx, "domain.hi": box,
                                  "liquid.regions": [{"box": {"lo": [0, 0, 0], "hi": box}}], **(overrides or {})})
    nu = scene["liquid"]["kinematic_viscosity"]
    parts = make_particles(scene)
    x = parts["position"]
    if perturbation:
        x += np.random.default_rng(1).uniform(-perturbation * dx, perturbation * dx, x.shape)
        x %= np.array(box)
    k = 2 * math.pi / L
    parts["velocity"][:, 0] = U * np.sin(k * x[:, 0]) * np.cos(k * x[:, 1])
    parts["velocity"][:, 1] = -U * np.cos(k * x[:, 0]) * np.sin(k * x[:, 1])
    sim = _core.Simulation(parts["position"], parts["velocity"], parts["mass"], parts["kind"], parts["id"],
                           make_config(scene, parts))
    e0 = sim.diagnostics()["kinetic_energy"]
    rate = 16 * math.pi ** 2 * nu / L ** 2
    start = _time.perf_counter()
    times, energies = [], []
    for t in np.linspace(0, t_end, samples + 1)[1:]:
        sim.advance(t, 10 ** 9)
        times.append(sim.time)
        energies.append(sim.diagnostics()["kinetic_energy"] / e0)
    wall = _time.perf_counter() - start
    times, energies = np.array(times), np.array(energies)
    fitted = -np.polyfit(times, np.log(energies), 1)[0]
    return {"case": "taylor_green", "cells": cells, "t_end": t_end, "reynolds": U * L / nu,
            "shifting": scene["liquid"]["shifting"]["enabled"], "perturbation_dx": perturbation,
            "decay_rate_error": float(fitted / rate - 1),
            "energy_error_end": float(energies[-1] / math.exp(-rate * times[-1]) - 1),
            "energy_ratio_history": [float(e / math.exp(-rate * t)) for t, e in zip(times, energies)],
            "wall_time_s": wall, "steps": sim.step_count, "n_liquid": len(x),
            "us_per_liquid_particle_step": 1e6 * wall / (sim.step_count * len(x))}
