"""HDF5 results, one file per run. Layout (all SI):

/                       attrs: sphdem_version, scene (JSON text), status ('running'|'completed'|'unstable'),
                               message, wall_time_s, steps
/parameters             attrs: particle_spacing, smoothing_length, particle_mass, n_liquid, n_boundary, ...
/series/<name>          1-D time series, one entry per sample: time, dt, kinetic_energy, potential_energy,
                        max_speed, max_density_error, mean_density_error, neighbours_per_particle;
                        momentum is (samples, 3)
/boundary/position      (n_boundary, 3) dummy wall particles at t = 0
/snapshots/NNNNNN       liquid particles at one time: attrs time, step; datasets id, position, velocity,
                        density, pressure
/last_good              present only after an instability: the state restored before the failing step
ParaView views (XDMF text pointing into this file) are written beside it when the run ends: sphdem.liquid.xdmf.
"""
from __future__ import annotations

import json
import time

import h5py
import numpy as np

import sphdem
from sphdem.liquid.xdmf import write_xdmf

# A run killed from outside (a dead peer, a kill -9) keeps what was flushed: at most this much wall time
# of series samples is lost. A flush costs ~1 ms; samples come every few steps.
FLUSH_INTERVAL_S = 2.0

SERIES = ("time", "dt", "kinetic_energy", "potential_energy", "max_speed", "max_density_error",
          "mean_density_error", "neighbours_per_particle")


def append_row(dataset, value) -> None:
    """Appends one row (a sample) to an extendible HDF5 dataset along its first axis."""
    n = dataset.shape[0]
    dataset.resize((n + 1,) + dataset.shape[1:])
    dataset[n] = value


class ResultFile:
    def __init__(self, path, scene: dict, particles: dict, sim, resume: dict | None = None):
        """A new result file; with `resume` ({'series': n, 'snapshots': n, 'groups': {name: rows}} of a
        checkpoint), the existing file cut back to those counts (a restarted run rewrites what came after
        its checkpoint)."""
        self.path = str(path)
        self._last_flush = time.monotonic()
        if resume is not None:
            self.f = h5py.File(self.path, "a")
            self.f.attrs["status"] = "running"
            for ds in self.f["series"].values():
                ds.resize((resume["series"],) + ds.shape[1:])
            for name in list(self.f["snapshots"]):
                if int(name) >= resume["snapshots"]:
                    del self.f["snapshots"][name]
            # Groups of coupled runs (/coupled, /mixer): their extendible datasets, one row per sample.
            for group, rows in resume.get("groups", {}).items():
                for ds in self.f[group].values():
                    if isinstance(ds, h5py.Dataset) and ds.maxshape and ds.maxshape[0] is None:
                        ds.resize((rows,) + ds.shape[1:])
            if "last_good" in self.f:
                del self.f["last_good"]
            self.n_snapshots = resume["snapshots"]
            return
        self.f = h5py.File(self.path, "w")
        self.f.attrs["sphdem_version"] = sphdem.__version__
        self.f.attrs["scene"] = json.dumps(scene, indent=1)
        self.f.attrs["status"] = "running"
        self.f.attrs["message"] = ""
        fluid = particles["kind"] == 0
        p = self.f.create_group("parameters")
        p.attrs["particle_spacing"] = scene["liquid"]["particle_spacing"]
        p.attrs["smoothing_length"] = particles["smoothing_length"]
        p.attrs["particle_mass"] = float(particles["mass"][0])
        p.attrs["n_liquid"] = int(fluid.sum())
        p.attrs["n_boundary"] = int((~fluid).sum())
        for key in ("rest_density", "sound_speed", "kinematic_viscosity"):
            p.attrs[key] = scene["liquid"][key]
        self.f.create_dataset("boundary/position", data=particles["position"][~fluid])
        g = self.f.create_group("series")
        for name in SERIES:
            g.create_dataset(name, shape=(0,), maxshape=(None,), dtype="f8", chunks=(1024,))
        g.create_dataset("momentum", shape=(0, 3), maxshape=(None, 3), dtype="f8", chunks=(1024, 3))
        self.f.create_group("snapshots")
        self.n_snapshots = 0

    @property
    def n_series(self) -> int:
        return self.f["series"]["time"].shape[0]

    def sample(self, diag: dict) -> None:
        g = self.f["series"]
        for name in (*SERIES, "momentum"):
            append_row(g[name], diag[name])
        now = time.monotonic()
        if now - self._last_flush >= FLUSH_INTERVAL_S:
            self.f.flush()
            self._last_flush = now

    def _write_state(self, group, sim) -> None:
        fluid = np.asarray(sim.kind) == 0
        group.attrs["time"] = sim.time
        group.attrs["step"] = sim.step_count
        for name in ("id", "position", "velocity", "density", "pressure"):
            group.create_dataset(name, data=np.asarray(getattr(sim, name))[fluid])

    def snapshot(self, sim) -> None:
        self._write_state(self.f["snapshots"].create_group(f"{self.n_snapshots:06d}"), sim)
        self.n_snapshots += 1
        self.f.flush()

    def finish(self, status: str, message: str, wall_time: float, steps: int, sim=None) -> None:
        if status == "unstable" and sim is not None:
            self._write_state(self.f.create_group("last_good"), sim)
        self.f.attrs["status"] = status
        self.f.attrs["message"] = message
        self.f.attrs["wall_time_s"] = wall_time
        self.f.attrs["steps"] = steps
        self.f.close()
        write_xdmf(self.path)


def read_series(path) -> dict:
    with h5py.File(path, "r") as f:
        return {k: f["series"][k][()] for k in f["series"]}


def read_snapshots(path) -> list[dict]:
    with h5py.File(path, "r") as f:
        out = []
        for key in sorted(f["snapshots"]):
            g = f["snapshots"][key]
            out.append({"time": float(g.attrs["time"]), **{k: g[k][()] for k in g}})
        return out
