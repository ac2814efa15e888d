"""Opening a LIGGGHTS instance in this process. mpi4py initialises MPI (and loads Open MPI so that its
plugins resolve) before our module creates the instance on MPI_COMM_WORLD."""
from __future__ import annotations

from mpi4py import MPI  # noqa: F401  (initialises MPI; must precede _liggghts)

import atexit

from sphdem.liggghts import _liggghts

# The factory holds Python objects in a C++ static: release it while the interpreter is still alive.
atexit.register(_liggghts.clear_liquid_factory)

LiggghtsError = _liggghts.LiggghtsError


def rank() -> int:
    return MPI.COMM_WORLD.Get_rank()


def ranks() -> int:
    return MPI.COMM_WORLD.Get_size()


def open_instance(screen: str, log: str = "none", variables: dict | None = None) -> "_liggghts.Instance":
    """A LIGGGHTS instance writing its screen output to `screen` (a path; 'none' crashes LIGGGHTS once
    meshes are used) and its log to `log`; `variables` become `-var NAME VALUE`."""
    args = ["-screen", screen, "-log", log]
    for name, value in (variables or {}).items():
        args += ["-var", str(name), str(value)]
    return _liggghts.Instance(args)


def commands(lmp, text: str) -> None:
    for line in text.splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            lmp.command(line)
