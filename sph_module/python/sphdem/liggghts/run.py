"""`--dem liggghts`: a scene run with LIGGGHTS as the DEM, in process, on 1 or more MPI ranks.

The scene (overrides applied) is written next to the output as `<out>.scene.json`; a LIGGGHTS input script
`<out>.in` is generated from it (sphdem.liggghts.script) and run by `python3 -m sphdem liggghts`, under
`mpirun -np N` for N > 1 ranks. The script is an ordinary LIGGGHTS input script: edit it and run it again
with the same command. LIGGGHTS' screen output goes to `<out>.liggghts.screen`.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from sphdem import scene as scene_mod
from sphdem.liggghts import script
from sphdem.liggghts.liquid import refuse_checkpoints
from sphdem.scene.mixer_geometry import MixerGeometry
from sphdem.liquid.preflight import preflight
from sphdem.scene.solids import sphere_list
from sphdem.coupling.jobs import coupled_env, run_job

REPO = Path(__file__).resolve().parents[4]


def log(msg: str) -> None:
    print(f"[sphdem] {msg}", flush=True)


def environment() -> dict:
    """The liquid on one OpenMP thread unless OMP_NUM_THREADS says otherwise. A coupled scene's liquid is
    small beside its solids (132-1,060 particles in the mixers), and passive OpenMP threads wake up for
    each of a step's parallel regions: measured with 264 liquid particles and 4,860 solids, the liquid
    stage took 2.58 ms per step on 2 threads and 1.27 ms on 1. Set OMP_NUM_THREADS for a large liquid."""
    return coupled_env(1)


def fill_mixer_bed(resolved_scene: Path, packing: Path, ranks: int) -> None:
    """The mixer's settled bed made by LIGGGHTS alone (sphdem.liggghts.fill) on `ranks` MPI ranks."""
    if launch(["sphdem.liggghts.fill", str(resolved_scene), "--out", str(packing)], ranks, None) != 0 \
            or not Path(packing).exists():
        raise RuntimeError("the LIGGGHTS fill failed; see its [mixer-fill] lines above")


def launch(argv: list[str], ranks: int, timeout_s: float | None) -> int:
    cmd = [sys.executable, "-m", *argv]
    if ranks > 1:
        cmd = ["mpirun", "-np", str(ranks), "--bind-to", "none", *cmd]
    log(" ".join(cmd))
    rc = run_job(cmd, env=environment(), cwd=REPO, timeout_s=timeout_s)
    if rc is None:
        print(f"[sphdem] LIGGGHTS run stopped after {timeout_s} s (wall-clock limit)", file=sys.stderr)
        return 124
    return rc


def coupled_script(scene: dict, scene_path: Path, out: Path) -> str:
    """The input text of a coupled run of `scene` (its file: scene_path) writing the liquid to `out`."""
    script.check_supported(scene)
    dt, m = scene["dem"]["dt"], scene["mixer"]
    density = scene["solids"]["density"]
    data = out.with_suffix(".data")
    if m is not None:
        with np.load(scene["solids"]["packing_file"]) as bed:
            centres, radii, types = bed["centres"], bed["radii"], bed["species"].astype(int) + 1
        n_types, contact = 2, scene["dem"]["contact"]
        lo, hi = scene["domain"]["lo"], scene["domain"]["hi"]
        text = [script.header(lo, hi, n_types, 0.5 * float(radii.max()), data),
                script.contact_lines(contact, n_types),
                script.mixer_walls(m, out.with_suffix(".blades.stl"), moving=True, dt=dt),
                script.motion_lines(scene["gravity"], dt)]
    else:
        centres, radii = sphere_list(scene)
        if len(radii) == 0:
            raise scene_mod.SceneError("the scene has no solids: nothing to couple")
        types, n_types = np.ones(len(radii), int), 1
        margin = 2 * float(radii.max())
        lo = np.minimum(scene["domain"]["lo"], (centres - radii[:, None]).min(axis=0)) - margin
        hi = np.maximum(scene["domain"]["hi"], (centres + radii[:, None]).max(axis=0)) + margin
        # Shrink-wrapped with the domain as its minimum: a sphere that leaves the liquid is not lost.
        text = [script.header(lo, hi, n_types, 0.5 * float(radii.max()), data, boundary="m m m"),
                script.contact_lines(script.linear_contact_like_yade(radii), n_types)]
        if not scene["solids"]["fixed"]:
            text.append(script.motion_lines(scene["gravity"], dt))
        else:
            text.append(f"timestep {dt:.17g}")
    script.write_data(data, centres, radii, types, density, lo, hi, n_types)
    text.append(f"fix sphdem_liquid all sphdem/coupling scene {scene_path} out {out}")
    text.append(f"thermo {max(1, scene_mod.dem_steps(0.1, dt))}")
    steps = scene_mod.dem_steps(scene["time"]["end"], dt)
    release = scene["solids"]["release_time"]
    if m is None and release > 0 and not scene["solids"]["fixed"]:
        held = min(steps, scene_mod.dem_steps(release, dt))
        text += ["fix sphdem_hold all setforce 0.0 0.0 0.0", f"run {held}", "unfix sphdem_hold"]
        steps -= held
    if steps > 0:
        if m is not None:  # the blades' final pose, to check that LIGGGHTS turned them by the schedule
            text.append(f"dump sphdem_blade_pose all mesh/stl {steps} {blade_dump_pattern(out)} sphdem_blades")
        text.append(f"run {steps}")
    return "\n".join(text) + "\n"


def blade_dump_pattern(out: Path) -> str:
    return str(out.with_suffix("")) + ".blades.*.stl"


def blade_angle_error(stl: Path, scene: dict, t: float) -> float:
    """Largest distance of a dumped blade vertex from the schedule's blades at time t, over the tip radius
    [rad] (the dump carries 6 significant digits: a few 1e-6 rad at the mixers' sizes)."""
    from sphdem.scene.rotation_schedule import BladeSchedule
    geo = MixerGeometry.from_scene(scene["mixer"])
    expected = geo.blade_corners(BladeSchedule.from_scene(scene["mixer"]).angle(t)).reshape(-1, 3)
    dumped = np.array([[float(v) for v in line.split()[1:4]] for line in stl.read_text().splitlines()
                       if line.strip().startswith("vertex")])
    gaps = np.linalg.norm(dumped[:, None, :] - expected[None, :, :], axis=2).min(axis=1)
    return float(gaps.max() / geo.tip_radius)


def add_blade_check(out: Path, scene: dict) -> None:
    """Blade angle error into the run's dem_statistics; the dumped meshes are removed."""
    import h5py
    dumps = sorted(out.parent.glob(Path(blade_dump_pattern(out)).name), key=lambda p: int(p.suffixes[-2][1:]))
    if not out.exists() or not dumps:
        return
    with h5py.File(out, "a") as f:
        stats = json.loads(f.attrs.get("dem_statistics", "{}"))
        t = float(f["mixer/time"][-1]) if "mixer" in f and f["mixer/time"].shape[0] else None
        if t is not None and f.attrs.get("status") == "completed":
            stats["blade_angle_error_rad"] = blade_angle_error(dumps[-1], scene, t)
            f.attrs["dem_statistics"] = json.dumps(stats)
    for d in dumps:
        d.unlink()


def resolved_scene_file(scene_path: Path, sets: dict, out: Path) -> Path:
    path = out.with_suffix(".scene.json")
    path.write_text(json.dumps(scene_mod.read_raw(scene_path, sets), indent=1))
    return path


def run_coupled(scene_path: Path, out: Path, sets: dict, ranks: int = 1, timeout_s: float | None = None,
                restart: bool = False) -> int:
    """Generates and runs the coupled script; returns the exit code (0 completed, 2 error, 3 unstable)."""
    out = Path(out).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    resolved = resolved_scene_file(Path(scene_path).resolve(), sets, out)
    scene = scene_mod.load(resolved)
    preflight(scene)  # every check the liquid side makes, before any program starts
    refuse_checkpoints(scene, restart)  # before LIGGGHTS starts
    input_path = out.with_suffix(".in")
    input_path.write_text(coupled_script(scene, resolved, out))
    rc = launch(["sphdem", "liggghts", str(input_path), "--screen", str(out.with_suffix(".liggghts.screen"))],
                ranks, timeout_s)
    if scene["mixer"] is not None:
        add_blade_check(out, scene)
    return rc
