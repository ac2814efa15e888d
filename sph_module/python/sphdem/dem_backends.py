"""The DEM backends a coupled run can use, behind one small interface, and the registry that names them.

Every caller that runs a coupled scene, fills a mixer or words a run's time split goes through
`backend(name)`; no module outside this one asks which backend it has. A third backend is its own
package (as sphdem.yade and sphdem.liggghts are) plus one entry in BACKENDS.

Overrides are a dict of dotted scene keys (sphdem.scene.overrides_from parses --set pairs into one);
only the launchers that start other programs format them back (sphdem.scene.format_overrides).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from sphdem.scene import SceneError


@dataclass(frozen=True)
class DemBackend:
    name: str
    # `ranks` in the calls below is LIGGGHTS' MPI ranks (--ranks); YADE takes its OpenMP threads from the
    # scene (dem.threads) and ignores it.
    # (scene path, result path, overrides, ranks, timeout [s] or None, restart) -> exit code
    # (0 completed, 2 error, 3 unstable)
    run_coupled: Callable[[Path, Path, dict, int, float | None, bool], int]
    # (resolved mixer scene path, packing path, the validated scene, ranks): settles the bed into `packing`
    fill_mixer: Callable[[Path, Path, dict, int], None]
    # (wall time [s], the liquid's stage seconds, the DEM side's statistics) -> one line
    time_split: Callable[[float, dict, dict], str]
    # A study case interrupted with coupled checkpoints continues with --restart.
    resumes_studies: bool
    # Appended to result names (a study's results/SIZE<suffix>, a packing file), so backends never share one.
    result_suffix: str
    # How its largest-overlap statistic was sampled, for the run's summary line.
    overlap_sampling: str = ""


def _yade_run(scene: Path, out: Path, overrides: dict, ranks: int, timeout_s: float | None, restart: bool) -> int:
    from sphdem.yade.coupled_run import run_coupled_scene
    return run_coupled_scene(scene, out, overrides, timeout_s, restart=restart)


def _yade_fill(resolved_scene: Path, packing: Path, scene: dict, ranks: int) -> None:
    from sphdem.yade.mixer_fill import fill_mixer_bed
    fill_mixer_bed(resolved_scene, packing, scene["dem"]["threads"])


def _yade_split(wall: float, stages: dict, stats: dict) -> str:
    eng = stats.get("engine_seconds", {})
    # FoamCoupling's time on the YADE side is the exchange plus the wait for the fluid's step.
    exchange_and_fluid = sum(v for k, v in eng.items() if "Foam" in k or k == "fc")
    dem = sum(eng.values()) - exchange_and_fluid
    fluid = sum(stages.values())
    return (f"wall {wall:.0f} s: DEM engines {dem:.0f} s, liquid + coupling physics {fluid:.0f} s, exchange "
            f"and waits {max(0.0, exchange_and_fluid - fluid):.0f} s")


def _liggghts_run(scene: Path, out: Path, overrides: dict, ranks: int, timeout_s: float | None, restart: bool) -> int:
    from sphdem.liggghts.run import run_coupled
    return run_coupled(scene, out, overrides, ranks, timeout_s, restart=restart)


def _liggghts_fill(resolved_scene: Path, packing: Path, scene: dict, ranks: int) -> None:
    from sphdem.liggghts.run import fill_mixer_bed
    fill_mixer_bed(resolved_scene, packing, ranks)


def _liggghts_split(wall: float, stages: dict, stats: dict) -> str:
    return (f"wall {wall:.0f} s on {stats['ranks']} rank(s): DEM {stats['dem_seconds']:.0f} s, liquid + coupling "
            f"physics {stats['liquid_seconds']:.0f} s, gather/scatter {stats['exchange_seconds']:.1f} s")


BACKENDS = {
    "yade": DemBackend("yade", _yade_run, _yade_fill, _yade_split,
                       resumes_studies=True, result_suffix=""),
    "liggghts": DemBackend("liggghts", _liggghts_run, _liggghts_fill, _liggghts_split,
                           resumes_studies=False, result_suffix="_liggghts",
                           overlap_sampling=" (sampled every min(0.05 s, end / 20))"),
}


def backend(name: str) -> DemBackend:
    try:
        return BACKENDS[name]
    except KeyError:
        raise SceneError(f"DEM backend {name!r}: must be one of {sorted(BACKENDS)}") from None
