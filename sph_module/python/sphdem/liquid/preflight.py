"""Every check a run makes before its first step, in one place, so `sphdem check` refuses exactly what
`sphdem run`, `sphdem coupled` and `sphdem mixer` refuse: the scene's keys (sphdem.scene.load, done by the
caller), the liquid regions, walls and solids as built (sphdem.liquid.build: a region that gives no particle, a
sphere outside the domain, behind a wall or overlapping another), the fixed time step against the stable
limit (the engine), and what a coupled run needs besides (dem.dt)."""
from __future__ import annotations

from sphdem.scene import SceneError, has_solids  # noqa: F401 (has_solids: re-exported for the launchers)


def require_dem_dt(scene: dict) -> None:
    """A coupled run's DEM step: the scene's (a mixer scene derives it from its contact)."""
    if scene["dem"]["dt"] is None:
        raise SceneError("scene key 'dem.dt' is required for a coupled run (DEM time step [s])")


def preflight(scene: dict) -> str:
    """Builds the liquid, walls and solids of a validated scene as a run would (no step is taken) and
    raises the run's own error (SceneError, _core.ParameterError) if it would refuse; returns a one-line
    summary of what would run."""
    from sphdem.liquid.build import make_simulation  # the engine's module: loaded only when a check needs it
    if has_solids(scene) or scene.get("mixer"):
        require_dem_dt(scene)
    sim, particles = make_simulation(scene)
    n_liquid = int((particles["kind"] == 0).sum())
    summary = (f"{n_liquid} liquid + {len(particles['kind']) - n_liquid} wall particles, "
               f"time step {sim.dt:.3g} s")
    if has_solids(scene):
        from sphdem.scene.solids import sphere_list
        summary += f", {len(sphere_list(scene)[1])} solid spheres (DEM step {scene['dem']['dt']:.3g} s)"
    return summary
