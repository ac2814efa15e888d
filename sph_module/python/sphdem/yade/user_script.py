"""`sphdem yade SCRIPT.py`: a user's own YADE script, coupled to the liquid of a scene, in one command.

The script builds its bodies and engines as any YADE script does and hands the spheres to the liquid with
three calls (yade_scripts/falling_spheres.py is a complete example):

    from sphdem.yade import attach
    attach.init_mpi()            # first
    ...                          # O.bodies, O.engines (with a NewtonIntegrator), O.dt
    attach.couple(sphere_ids)    # FoamCoupling before the NewtonIntegrator
    O.run(steps, True)
    attach.finish()              # tells the liquid the run is over; does not return

The scene gives the liquid (liquid, walls, domain, time, output, coupling) and solids.density, the
spheres' density (FoamCoupling sends no masses; a sphere of another density is refused at couple()).
Its solids.spheres / lattices / packing_file must be empty: the script makes the solids. The DEM step is
the script's O.dt (the liquid follows it, sub-stepping when its own stable step is shorter); the run
lasts as long as the script runs.
"""
from __future__ import annotations

import sys
from pathlib import Path

from sphdem import scene as scene_mod
from sphdem.coupling.job_report import run_coupled_job
from sphdem.liquid.preflight import has_solids
from sphdem.coupling.jobs import coupled_env
from sphdem.yade.launcher import build_command



def default_scene(script: Path) -> Path:
    """SCRIPT.scene.json beside the script."""
    return script.with_name(script.stem + ".scene.json")


def run_user_script(script: Path, scene_path: Path | None, out: Path | None, threads: int = 1,
                    timeout_s: float | None = None, silence_timeout_s: float = 60.0) -> int:
    script = Path(script).resolve()
    if not script.is_file():
        raise scene_mod.SceneError(f"script: no such YADE script {script}")
    scene_path = Path(scene_path).resolve() if scene_path else default_scene(script)
    if not scene_path.is_file():
        raise scene_mod.SceneError(f"--scene: no scene file {scene_path} (give the liquid's scene with --scene, "
                                   f"or put it beside the script as {default_scene(script).name})")
    if threads < 1:
        raise scene_mod.SceneError(f"--threads = {threads}: must be >= 1")
    scene = scene_mod.load(scene_path)
    if has_solids(scene):
        raise scene_mod.SceneError("solids.spheres / solids.lattices / solids.packing_file must be empty for "
                                   "`sphdem yade`: the YADE script makes the solids")
    from sphdem.liquid.build import make_simulation
    make_simulation(scene)  # the liquid's own checks (sphdem.liquid.preflight), before MPI starts
    out = Path(out).resolve() if out else Path.cwd() / "out" / f"{script.stem}.h5"
    out.parent.mkdir(parents=True, exist_ok=True)
    fluid = [sys.executable, "-m", "sphdem.yade.fluid", str(scene_path), "--out", str(out),
             "--silence-timeout", str(silence_timeout_s)]
    env = coupled_env(1)
    env["SPHDEM_FLUID_OUT"] = str(out)
    export = {"SPHDEM_SOLID_DENSITY": repr(float(scene["solids"]["density"]))}
    if scene["dem"]["walls_to_liquid"]:
        export["SPHDEM_WALLS_FROM_DEM"] = "1"  # attach.couple() hands the liquid the script's facets
    cmd = build_command(script, fluid, yade_threads=threads, export=export)
    rc = run_coupled_job(cmd, env, script.parent, timeout_s, out)
    if rc == 0:
        print(f"[sphdem] results: {out}", flush=True)
    return rc
