"""The liquid's Python side (it mirrors sph_module/): particles and engine configuration from a scene
(build.py, fill_mass.py, wall_particles.py), the run loop (run.py), walls that move during a run
(wall_motion.py), checks before the first step (preflight.py), checkpoints and the HDF5/XDMF output."""
