"""LIGGGHTS 3.8 as an in-process DEM backend (see docs/liggghts.md).

    _liggghts    C++ module: a LIGGGHTS instance in this process, our `fix sphdem/coupling` style
                 registered in it, LIGGGHTS errors as LiggghtsError
    instance     opening an instance (MPI initialised through mpi4py first)
    liquid       the liquid factory that `fix sphdem/coupling scene FILE out FILE` calls on rank 0
    script       LIGGGHTS input text from a scene description (atoms, contact model, walls, blades)
    frontend     `python3 -m sphdem liggghts SCRIPT.in`: any LIGGGHTS input script, with our styles
    run          `--dem liggghts`: a scene run (generated script) under mpirun with 1 or more ranks
"""
