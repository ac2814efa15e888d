"""The high-shear mixer virtual experiment (paper sec 4): the parts that run. Its scene section (keys,
expansion into walls, liquid and solids), contact parameters and geometry are part of the scene layer
(sphdem/scene/mixer_section.py, mixer_contact.py, mixer_geometry.py); its orchestration (fill -> resolved
scene -> coupled run -> plots, `python3 -m sphdem mixer`) is sphdem/mixer_experiment.py, beside the other
applications, because it runs the DEM backends.

    filling        where solids are generated before they settle, and the liquid's count
    yade_build     YADE bodies and engines of the mixer (imported inside YADE only)
    fluid_side     the liquid's driver: moving blade walls and the per-frame recorder of the HDF5 /mixer group
"""
