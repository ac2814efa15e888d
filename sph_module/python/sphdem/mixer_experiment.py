"""`python3 -m sphdem mixer SCENE.json`: the whole virtual experiment in one command.

    1. fill    the vessel with the two species and let them settle (YADE alone; skipped when the
               packing file exists for the same fill parameters)
    2. scene   write the resolved scene (overrides applied, packing file named) that both sides read
    3. run     the coupled run: YADE (solids, walls, blades) <-> FoamCoupling <-> SPH liquid, every step
    4. report  DEM statistics into the HDF5 file, the plots (mixing index, Figs 9-11), a summary line
"""
from __future__ import annotations

import ast
import hashlib
import json
import os
import time
from pathlib import Path

import h5py
import numpy as np

from sphdem import scene as scene_mod
from sphdem.dem_backends import backend
from sphdem.scene.mixer_section import expand

# Keys that change the settled bed; anything else (liquid, schedule, time) reuses it.
FILL_KEYS = ("vessel_diameter", "vessel_height", "axis_center", "floor_z", "vessel_segments", "blade_count",
             "blade_length", "blade_height", "blade_rake_angle_deg", "blade_thickness", "blade_clearance",
             "hub_radius", "initial_angle_deg", "solid_diameter", "solid_count", "solid_rotation", "fill_spacing",
             "fill_jitter", "fill_damping", "fill_max_time", "fill_rest_speed", "seed")


def log(msg: str) -> None:
    print(f"[sphdem-mixer] {msg}", flush=True)


def fill_key(scene: dict, dem: str = "yade") -> str:
    m, c = scene["mixer"], scene["dem"]["contact"]
    data = {k: m[k] for k in FILL_KEYS}
    if dem != "yade":  # each backend settles its own bed (YADE's keys stay as they were: cached beds hold)
        data["backend"] = dem
    data |= {"density": scene["solids"]["density"], "gravity": scene["gravity"], "dt": scene["dem"]["dt"],
             "contact": {k: c[k] for k in ("normal_stiffness", "normal_damping", "tangential_stiffness",
                                           "tangential_damping", "friction")}}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def packing_is_current(path: Path, key: str) -> bool:
    if not path.exists():
        return False
    with np.load(path) as data:
        return "fill_key" in data.files and str(data["fill_key"]) == key


def stamp_fill_key(packing: Path, key: str) -> None:
    """Records the fill parameters' key in the packing, so a later run knows whether it may reuse it."""
    with np.load(packing) as data:
        arrays = {k: data[k] for k in data.files if k != "fill_key"}
    # Written beside it and renamed, so a run reading the bed at the same moment sees the old or the new file.
    tmp = packing.with_name(packing.stem + ".stamp.tmp.npz")
    np.savez(tmp, **arrays, fill_key=key)
    os.replace(tmp, packing)


def record_dem_statistics(out: Path) -> dict:
    stats_file = Path(str(out) + ".dem.json")
    if not stats_file.exists():
        return {}
    stats = json.loads(stats_file.read_text())
    with h5py.File(out, "a") as f:
        f.attrs["dem_statistics"] = json.dumps(stats)
    stats_file.unlink()
    return stats


def time_split(out: Path, stats: dict, dem: str = "yade") -> str:
    """Where the wall time went, in the backend's own terms (DEM, exchange, liquid + coupling physics)."""
    with h5py.File(out, "r") as f:
        wall = float(f.attrs.get("wall_time_s", float("nan")))
        stages = ast.literal_eval(str(f.attrs.get("stage_seconds", "{}")))  # written as a dict's repr
    return backend(stats.get("backend", dem)).time_split(wall, stages, stats)


def resolved_scene(scene_path: Path, sets: dict, packing: Path, resolved_path: Path) -> dict:
    """Writes the scene both sides read (overrides applied, packing file named); returns it validated."""
    raw = scene_mod.read_raw(scene_path, sets)
    if raw.get("mixer") is None:
        raise scene_mod.SceneError(f"{scene_path} has no 'mixer' section: run it with `sphdem coupled` or `sphdem run`")
    raw["mixer"]["packing_file"] = str(packing)
    resolved_path.write_text(json.dumps(raw, indent=1))
    return scene_mod.validate(expand(raw))  # every check, before anything starts


def prepare_packing(scene_path: Path, sets: dict, packing: Path, dem: str = "yade", ranks: int = 1) -> None:
    """Makes the settled bed at `packing` (with the `dem` backend) unless it exists for the same fill
    parameters."""
    packing = Path(packing).resolve()
    packing.parent.mkdir(parents=True, exist_ok=True)
    resolved_path = packing.with_suffix(".fill.scene.json")
    scene = resolved_scene(scene_path, sets, packing, resolved_path)
    key = fill_key(scene, dem)
    if packing_is_current(packing, key):
        log(f"reusing the settled bed {packing}")
    elif packing.exists() and scene["mixer"]["refill"] == "never":
        log(f"using the settled bed {packing} as it is (mixer.refill = 'never'; it was filled with other "
            "parameters)")
    else:
        backend(dem).fill_mixer(resolved_path, packing, scene, ranks)
        stamp_fill_key(packing, key)
    resolved_path.unlink(missing_ok=True)


def dem_statistics(out: Path) -> dict:
    """The DEM side's statistics: YADE writes them beside the HDF5 file, LIGGGHTS' front end into it."""
    stats = record_dem_statistics(out)
    if not stats and out.exists():
        with h5py.File(out, "r") as f:
            stats = json.loads(f.attrs.get("dem_statistics", "{}"))
    return stats


def run_mixer(scene_path: Path, out: Path, overrides: dict, timeout_s: float | None = None,
              plots: bool = True, dem: str = "yade", ranks: int = 1, restart: bool = False) -> int:
    """Fill (or reuse the bed), coupled run, plots; `overrides`: dotted scene keys -> values; `restart`
    continues an interrupted coupled run from its newest checkpoints (the bed is the one it ran with:
    same fill key)."""
    scene_path, out = Path(scene_path).resolve(), Path(out).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    dem_backend = backend(dem)
    default_packing = out.with_suffix((f".{dem}" if dem_backend.result_suffix else "") + ".packing.npz")
    packing = Path(overrides.get("mixer.packing_file") or default_packing).resolve()
    resolved_path = out.with_suffix(".scene.json")
    scene = resolved_scene(scene_path, overrides, packing, resolved_path)
    for note in scene["dem"]["contact"]["notes"]:
        log(note)
    prepare_packing(scene_path, overrides, packing, dem, ranks)
    scene = scene_mod.load(resolved_path)
    m = scene["mixer"]
    log(f"{m['solid_count']} solids (d = {m['solid_diameter']} m), {m['liquid_count']} liquid particles "
        f"(liquid content {m['liquid_content']:.3g}), bed top {m['bed_top']:.3f} m; blades from t = "
        f"{m['start_time']} s to {m['omega']} rad/s over {m['ramp_time']} s; end {scene['time']['end']} s")
    start = time.perf_counter()
    rc = dem_backend.run_coupled(resolved_path, out, {}, ranks, timeout_s, restart)
    stats = dem_statistics(out)
    if not out.exists():
        return rc or 1
    log(f"coupled run exit {rc} after {time.perf_counter() - start:.0f} s; " + time_split(out, stats, dem))
    if stats:
        log(f"largest solid overlap {100 * stats['max_overlap_fraction']:.3g} % of d{dem_backend.overlap_sampling}; "
            f"{dem} blade angle vs the liquid's schedule {stats.get('blade_angle_error_rad', float('nan')):.1e} rad")
    with h5py.File(out, "r") as f:
        if "mixer" in f and f["mixer/time"].shape[0]:
            xi = f["mixer/mixing_index"][:]
            log(f"mixing index (eq 25, 1 = segregated): {xi[0]:.3f} at t = 0 -> {xi[-1]:.3f} at "
                f"t = {f['mixer/time'][-1]:.3g} s")
    if plots:
        from sphdem.analysis.mixer_plots import make_all
        out_dir = out.parent / (out.stem + "_plots")
        for png in make_all(out, out_dir):
            log(f"plot {png}")
    return rc

