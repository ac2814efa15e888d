"""Checkpoints of a liquid run: the whole particle state, the clock and the output bookkeeping in one HDF5
file, written atomically (write + rename), so a run stopped at any moment restarts from its last one.

A restarted run continues to the same result as an uninterrupted one: bit for bit with one thread, and
with more within the round-off by which two multi-threaded runs differ anyway (the pair loops are
scheduled dynamically; ~1e-15 m after 0.12 s of dam break). Before writing, the run sorts its particles and rebuilds its neighbour list (as a Simulation
built from the saved arrays does), and the accelerations, densities, pressures and the viscous velocity
estimate are restored, not recomputed. The result file is cut back to what it held at the checkpoint.

Coupled runs (sphdem/coupling/checkpoint.py) store their sphere states and forces as `extra` arrays next
to the liquid's, and rebuild the moving blade walls with `extra_walls`.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import h5py
import numpy as np

from sphdem import _core
from sphdem.liquid.build import make_config

STATE = ("position", "velocity", "acceleration", "density", "pressure", "mass", "kind", "id", "viscous_velocity")


def default_path(result_path: Path) -> Path:
    return Path(str(result_path) + ".checkpoint.h5")


def write(path: Path, sim, scene: dict, smoothing_length: float, counters: dict,
          extra: dict | None = None) -> None:
    """Writes the checkpoint atomically; `extra`: more named arrays to keep (read back by read())."""
    sim.rebuild_neighbours()
    tmp = Path(str(path) + ".tmp")
    with h5py.File(tmp, "w") as f:
        f.attrs["scene"] = json.dumps(scene)
        f.attrs["time"], f.attrs["dt"], f.attrs["steps"] = sim.time, sim.dt, sim.step_count
        f.attrs["smoothing_length"] = smoothing_length
        f.attrs["counters"] = json.dumps(counters)
        for name in STATE:
            f.create_dataset(name, data=np.asarray(getattr(sim, name)))
        sums = sim.shifting_sums
        if sums.size:  # particle shifting: the next drift uses these before any evaluation
            f.create_dataset("shifting_sums", data=sums)
        rate = np.asarray(sim.density_rate)
        if rate.size:  # continuity density: the next half-kick of the density uses it
            f.create_dataset("density_rate", data=rate)
        for name, data in (extra or {}).items():
            f.create_dataset(f"extra/{name}", data=np.asarray(data))
    os.replace(tmp, path)


def read(path: Path, scene: dict, extra_walls=(), with_extra: bool = False, attach=None):
    """(Simulation at the checkpoint, particles dict, counters[, extra arrays]). Refuses a checkpoint of
    another scene. `extra_walls`: the walls the run added to the scene's (make_config). `attach(sim,
    extra)`: adds the run's external terms (a coupling) before the saved rates are restored, since adding
    a term recomputes them."""
    path = Path(path)
    if not path.exists():
        raise _core.ParameterError(f"no checkpoint to restart from: {path} does not exist")
    with h5py.File(path, "r") as f:
        saved = json.loads(f.attrs["scene"])
        if saved != json.loads(json.dumps(scene)):
            changed = sorted(k for k in set(saved) | set(scene) if saved.get(k) != json.loads(json.dumps(scene.get(k))))
            raise _core.ParameterError(f"checkpoint {path} belongs to another scene (sections differing: {changed}); "
                                       "restart with the scene and overrides of the interrupted run")
        data = {name: f[name][()] for name in STATE}
        clock = (float(f.attrs["time"]), float(f.attrs["dt"]), int(f.attrs["steps"]))
        h = float(f.attrs["smoothing_length"])
        counters = json.loads(f.attrs["counters"])
        extra = {name: f["extra"][name][()] for name in f["extra"]} if "extra" in f else {}
        sums = f["shifting_sums"][()] if "shifting_sums" in f else None
        rate = f["density_rate"][()] if "density_rate" in f else None
    particles = {k: data[k] for k in ("position", "velocity", "mass", "kind", "id")} | {"smoothing_length": h}
    sim = _core.Simulation(particles["position"], particles["velocity"], particles["mass"], particles["kind"],
                           particles["id"], make_config(scene, particles, extra_walls))
    if attach is not None:
        attach(sim, extra)
    for name in ("acceleration", "density", "pressure", "viscous_velocity"):
        np.asarray(getattr(sim, name))[...] = data[name]
    if sums is not None:
        sim.set_shifting_sums(sums)
    if rate is not None:
        np.asarray(sim.density_rate)[...] = rate
    sim.restore_clock(*clock)
    return (sim, particles, counters, extra) if with_extra else (sim, particles, counters)
