"""YADE <-> sphdem fluid coupling over YADE's FoamCoupling engine (serial point mode).

* ``sphdem.yade.launcher``: runs ``mpirun ... yade script : fluid program`` (plain Python,
  no yade needed; the job machinery is sphdem.coupling.jobs).
* ``sphdem.yade.coupled_run``, ``user_script``, ``fluid``, ``mixer_fill``, ``dem_checkpoint``: a scene or a
  user's script coupled to the liquid, the liquid's side of it, the mixer's fill, YADE's checkpoints.
* ``sphdem.yade.attach``: imported *inside* YADE's Python by the DEM script (needs yade and
  mpi4py, i.e. Debian's /usr/bin/python3).

This package's face imports nothing; ``attach`` uses only the standard library, yade, mpi4py and numpy, so
a YADE script can also load it by file path.
"""
