"""`python3 -m sphdem coupled SCENE.json`: one command that starts YADE and the SPH fluid program side
by side (MPI MPMD) with thread and binding settings that suit a small machine."""
from __future__ import annotations

import os
import sys
from pathlib import Path

from sphdem import scene as scene_mod
from sphdem.coupling import checkpoint as coupled_checkpoint
from sphdem.scene import format_overrides
from sphdem.liquid.preflight import has_solids, preflight
from sphdem.coupling.job_report import run_coupled_job
from sphdem.coupling.jobs import coupled_env
from sphdem.yade.launcher import build_command

REPO = Path(__file__).resolve().parents[4]
YADE_SCRIPT = REPO / "yade_scripts" / "coupled_scene.py"
MIXER_YADE_SCRIPT = REPO / "yade_scripts" / "mixer_scene.py"


def coupled_environment(dem_threads: int) -> dict:
    """Environment for both programs. Set on mpirun itself: its local children inherit it (the
    `-x NAME=VALUE` form did not reach the ranks of the MPMD job in Open MPI 4.1.4 here). The fluid
    program uses one OpenMP thread when YADE runs with two, so that the two processes never ask for
    more cores than the machine has (oversubscription slows coupled runs 100-fold), and both wait
    passively. An OMP_NUM_THREADS the user set is kept (launcher.coupled_env)."""
    return coupled_env(1 if dem_threads > 1 else max(1, (os.cpu_count() or 2) - 1))


def coupled_command(scene_path: Path, out: Path, sets: list[str], dem_threads: int,
                    silence_timeout: float = 60.0, yade_script: Path = YADE_SCRIPT,
                    liquid_checkpoint: Path | None = None) -> list[str]:
    set_args = [a for s in sets for a in ("--set", s)]
    fluid = [sys.executable, "-m", "sphdem.yade.fluid", str(scene_path), "--out", str(out),
             "--silence-timeout", str(silence_timeout), *set_args]
    if liquid_checkpoint:
        fluid += ["--restart", str(liquid_checkpoint)]
    return build_command(yade_script, fluid, [str(scene_path), *set_args], yade_threads=dem_threads)


def run_coupled_scene(scene_path: Path, out: Path, overrides: dict, timeout_s: float | None = None,
                      restart: bool = False) -> int:
    """Runs the coupled scene with `overrides` (dotted scene keys -> values); `restart` continues an
    interrupted run from its newest checkpoint pair."""
    sets = format_overrides(overrides)  # the two programs' --set arguments
    # Both programs run in the repository; paths the user gave relative to where they are must not
    # change meaning there.
    scene_path, out = Path(scene_path).resolve(), Path(out).resolve()
    scene = scene_mod.load(scene_path, overrides)  # fail here, before MPI starts, on a bad scene
    if not has_solids(scene):
        raise scene_mod.SceneError("scene has no solids ('solids.spheres' / 'solids.lattices'): run it with "
                                   "`sphdem run` instead")
    preflight(scene)  # every check the liquid side makes, before any program starts
    if scene["dem"]["walls_to_liquid"]:
        raise scene_mod.SceneError("dem.walls_to_liquid (or mixer.blades_from_dem) takes the walls of a DEM script: "
                                   "with YADE run your own script (`sphdem yade SCRIPT`); the scenes YADE builds "
                                   "here describe their walls themselves. `--dem liggghts` reads the meshes of the "
                                   "script it generates")
    if scene["output"]["checkpoint_interval"] and scene["coupling"]["reach_update_steps"]:
        raise scene_mod.SceneError("output.checkpoint_interval > 0 cannot be combined with "
                                   "coupling.reach_update_steps > 0 in a YADE-coupled run (the exchanged list "
                                   "follows a file the two programs share, which a checkpoint does not hold); "
                                   "set one of them to 0")
    out.parent.mkdir(parents=True, exist_ok=True)
    script = MIXER_YADE_SCRIPT if scene["mixer"] is not None else YADE_SCRIPT
    env = coupled_environment(scene["dem"]["threads"])
    env["SPHDEM_FLUID_OUT"] = str(out)  # the liquid's reach (sphdem/coupling/reach.py), checkpoints, DEM statistics
    liquid_checkpoint = None
    if restart:
        dem_iter, liquid_checkpoint, dem_save = coupled_checkpoint.latest_pair(out)
        env["SPHDEM_RESTART_DEM"] = str(dem_save)
        print(f"[sphdem] restarting from the checkpoints of DEM iteration {dem_iter}: {liquid_checkpoint.name}, "
              f"{dem_save.name}", flush=True)
    else:
        coupled_checkpoint.remove_all(out)
    cmd = coupled_command(scene_path, out, sets, scene["dem"]["threads"], yade_script=script,
                          liquid_checkpoint=liquid_checkpoint)
    return run_coupled_job(cmd, env, REPO, timeout_s, out)
