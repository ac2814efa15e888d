"""The coupled liquid, whatever the DEM backend (it mirrors coupling/): the liquid of a coupled run
(coupled_liquid.py) with its drivers and recorder, the coupling term's set-up, which spheres the liquid can
reach, a coupled run's checkpoints, and running and reporting a coupled job (jobs.py, job_report.py)."""
