"""YADE <-> sphdem fluid coupling over YADE's FoamCoupling engine (serial point mode).

* ``sphdem.yade.launcher``: runs ``mpirun ... yade script : fluid program`` (plain Python,
  no yade needed).
* ``sphdem.yade.attach``: imported *inside* YADE's Python by the DEM script (needs yade and
  mpi4py, i.e. Debian's /usr/bin/python3).

This package imports nothing itself; both modules only use the standard library (plus yade,
mpi4py and numpy for ``attach``), so they can also be loaded by file path.
"""
