"""The /coupled group of a coupled run's result file: sphere states and coupling forces at every series
sample (the first `max_tracked` spheres of the exchanged list), and the total force on all spheres.

HDF5 layout, group /coupled: attrs tracked_spheres; time (S,) [s], sphere_position (S, n, 3) [m],
sphere_velocity (S, n, 3) [m/s], sphere_force (S, n, 3) [N], total_force_on_spheres (S, 3) [N].
"""
from __future__ import annotations

import numpy as np

from sphdem.liquid.output import ResultFile, append_row


class CoupledRecorder:
    """Sphere states and coupling forces at every series sample, next to the liquid's HDF5 series."""

    def __init__(self, result_file: ResultFile, n_spheres: int, max_tracked: int = 100, resume: bool = False):
        self.f = result_file.f
        if resume:  # a restarted run appends to the group it had
            self.n = int(self.f["coupled"].attrs["tracked_spheres"])
            return
        self.n = min(n_spheres, max_tracked)  # the first spheres of the list are tracked
        g = self.f.create_group("coupled")
        g.attrs["tracked_spheres"] = self.n
        g.create_dataset("time", shape=(0,), maxshape=(None,), dtype="f8")
        for name in ("sphere_position", "sphere_velocity", "sphere_force"):
            g.create_dataset(name, shape=(0, self.n, 3), maxshape=(None, self.n, 3), dtype="f8")
        g.create_dataset("total_force_on_spheres", shape=(0, 3), maxshape=(None, 3), dtype="f8")

    def sample(self, t: float, bodies: np.ndarray, forces: np.ndarray) -> None:
        g = self.f["coupled"]
        append_row(g["time"], t)
        # With a reach-limited list the exchanged spheres change; rows past the list are NaN.
        m = min(self.n, len(bodies))
        for name, data in (("sphere_position", bodies[:m, 0:3]), ("sphere_velocity", bodies[:m, 3:6]),
                           ("sphere_force", forces[:m])):
            row = np.full((self.n, 3), np.nan)
            row[:m] = data
            append_row(g[name], row)
        append_row(g["total_force_on_spheres"], forces.sum(axis=0))
