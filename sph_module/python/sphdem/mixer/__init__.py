"""The high-shear mixer virtual experiment (paper sec 4): one scene section read by the DEM side (walls,
blades, solids) and the liquid side (the same walls as analytic primitives), the blade schedule both
follow, the DEM contact parameters and their stability check, the filling, and the orchestration.

    scene_section  the 'mixer' scene keys and their expansion into walls, liquid and solids
    geometry       vessel and blade shapes at a given blade angle
    schedule       blade angular velocity and angle against time (linear ramp)
    contact        DEM contact stiffness / damping / time step, and the check of a given set
    filling        where solids are generated before they settle, and the liquid's count
    yade_build     YADE bodies and engines of the mixer (imported inside YADE only)
    fluid_side     moving blade walls of the liquid and the per-frame recorder of the HDF5 /mixer group
    experiment     fill -> resolved scene -> coupled run -> plots (`python3 -m sphdem mixer`)
"""
