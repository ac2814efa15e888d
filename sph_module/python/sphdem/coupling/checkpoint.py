"""Checkpoints of a coupled run: the DEM's own save file and the liquid's checkpoint, written at the same
DEM step by the two programs, and found again as a pair.

Both sides know the step from the scene: every `output.checkpoint_interval / dem.dt` DEM steps (at least
one), counted as the DEM's iteration after the step. The DEM writes `<out>.checkpoint.<iter>.dem<ext>`
(YADE: O.save), the liquid `<out>.checkpoint.<iter>.liquid.h5` (sphdem/liquid/checkpoint.py plus the coupled
counters). The two are written by different processes, so a run stopped at any moment may hold the newer
one of either side only: each side keeps its two newest, and a restart takes the newest iteration that
both sides hold.

A restarted run continues to the same result as an uninterrupted one with the same thread counts; what
each backend guarantees is tested in tests/test_restart.py.
"""
from __future__ import annotations

import math
import re
from pathlib import Path

from sphdem import _core, scene as scene_mod

KEEP = 2  # generations kept per side: the newest complete pair is then always on disk
_NAME = re.compile(r"\.checkpoint\.(\d+)\.(liquid|dem)(\..+)$")


def every_steps(scene: dict) -> int:
    """DEM steps between checkpoints; 0 when the scene asks for none."""
    interval = scene["output"]["checkpoint_interval"]
    if not interval:
        return 0
    return max(1, int(math.floor(interval / scene["dem"]["dt"] + 1e-9)))


def total_steps(scene: dict) -> int:
    """DEM steps of the whole run (both sides stop checkpointing before the last)."""
    return scene_mod.dem_steps(scene["time"]["end"], scene["dem"]["dt"])


def due(scene: dict, dem_iter: int) -> bool:
    """Whether the step ending at DEM iteration `dem_iter` is followed by a checkpoint."""
    k = every_steps(scene)
    return bool(k) and dem_iter % k == 0 and dem_iter < total_steps(scene)


def liquid_path(out, dem_iter: int) -> Path:
    return Path(f"{out}.checkpoint.{dem_iter:010d}.liquid.h5")


def dem_path(out, dem_iter: int, extension: str = ".yade") -> Path:
    return Path(f"{out}.checkpoint.{dem_iter:010d}.dem{extension}")


def existing(out) -> dict:
    """{'liquid': {iter: path}, 'dem': {iter: path}} of the checkpoints of result file `out`."""
    out = Path(out)
    found = {"liquid": {}, "dem": {}}
    if not out.parent.is_dir():
        return found
    for p in out.parent.glob(out.name + ".checkpoint.*"):
        m = _NAME.search(p.name[len(out.name):])
        if m and not p.name.endswith(".tmp") and ".tmp." not in p.name:
            found[m.group(2)][int(m.group(1))] = p
    return found


def latest_pair(out) -> tuple[int, Path, Path]:
    """(DEM iteration, liquid checkpoint, DEM save) of the newest step both sides checkpointed."""
    found = existing(out)
    common = sorted(set(found["liquid"]) & set(found["dem"]))
    if not common:
        sides = {k: sorted(v) for k, v in found.items()}
        raise _core.ParameterError(
            f"no coupled checkpoint to restart from next to {out} (liquid iterations {sides['liquid']}, DEM "
            f"iterations {sides['dem']}): the interrupted run needs output.checkpoint_interval > 0 and must have "
            "reached its first checkpoint")
    it = common[-1]
    return it, found["liquid"][it], found["dem"][it]


def prune(out, side: str) -> None:
    """Removes all but the KEEP newest checkpoints of one side ('liquid' or 'dem')."""
    files = existing(out)[side]
    for it in sorted(files)[:-KEEP]:
        files[it].unlink(missing_ok=True)


def remove_all(out) -> None:
    """A fresh (not restarted) run starts without an earlier run's checkpoints, which could pair with its own."""
    for side in existing(out).values():
        for p in side.values():
            p.unlink(missing_ok=True)
