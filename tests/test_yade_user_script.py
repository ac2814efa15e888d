"""`sphdem yade SCRIPT.py`: a user's own YADE script coupled to a scene's liquid in one command. The
README's example (yade_scripts/falling_spheres.py: five spheres fall into a tank of viscous liquid) runs
as documented, and what a user relies on is checked: the liquid follows the script's own O.dt and
exchanges at every DEM step, a sphere feels no liquid force in the air and an upward one once in the
liquid, the spheres end on the floor, and a sphere of another density than the scene's is refused."""
import math
import re
import shutil
import subprocess
import sys

import h5py
import numpy as np
import pytest

from conftest import REPO

pytestmark = pytest.mark.skipif(shutil.which("yade") is None or shutil.which("mpirun") is None,
                                reason="needs yade and mpirun")
SCRIPT = REPO / "yade_scripts" / "falling_spheres.py"
R, SURFACE, H = 0.012, 0.08, 1.3 * 0.01  # sphere radius, liquid depth, smoothing length [m] (the scene)


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    out = tmp_path_factory.mktemp("yade_script") / "fs.h5"
    proc = subprocess.run([sys.executable, "-m", "sphdem", "yade", str(SCRIPT), "--out", str(out)],
                          capture_output=True, text=True, timeout=900, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out, proc.stdout + proc.stderr


def test_the_liquid_follows_the_scripts_time_step_every_step(example):
    out, log = example
    m = re.search(r"\[falling_spheres\] 5 spheres, dt = (\S+) s, (\d+) steps", log)
    assert m, log[-2000:]
    dt, steps = float(m.group(1)), int(m.group(2))
    assert f"after {steps} exchanges" in log  # one exchange per DEM step
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "completed"
        snaps = f["snapshots"]
        t_end = snaps[sorted(snaps)[-1]].attrs["time"]  # the final state
    assert t_end == pytest.approx(steps * dt, rel=2e-3)  # dt is printed to 3 digits


def test_spheres_fall_freely_in_air_and_are_held_up_in_the_liquid(example):
    out, _ = example
    with h5py.File(out, "r") as f:
        c = f["coupled"]
        t, z = c["time"][()], c["sphere_position"][:, :, 2]
        vz, fz = c["sphere_velocity"][:, :, 2], c["sphere_force"][:, :, 2]
    in_air = z - R > SURFACE + 2 * H + R  # beyond the finite-volume sphere's reach R + 2h above the surface
    assert in_air.sum() > 20 and np.all(fz[in_air] == 0.0)
    # Free fall out of the liquid's reach: v = -g t to within one DEM step's g dt (3e-3 m/s; YADE's
    # leapfrog velocity and the recorded time are half a step apart).
    free = in_air & (t[:, None] < 0.1)
    assert free.sum() > 10
    assert np.allclose(vz[free], -9.81 * np.broadcast_to(t[:, None], vz.shape)[free], atol=3e-3)
    # In the liquid the force is upward on average: buoyancy rho_l g V (0.071 N) plus drag, against a
    # weight of 0.178 N.
    buoyancy = 1000.0 * 9.81 * 4.0 / 3.0 * math.pi * R ** 3
    submerged = z + R < SURFACE
    assert submerged.sum() > 50 and fz[submerged].mean() > 0.5 * buoyancy


def test_the_spheres_end_on_the_floor(example):
    out, _ = example
    with h5py.File(out, "r") as f:
        z_end = f["coupled/sphere_position"][-1, :, 2]
    assert np.all(z_end > 0.9 * R) and np.all(z_end < 2 * R)  # one layer on the floor, none through it


def test_a_sphere_of_another_density_is_refused(tmp_path):
    scene = tmp_path / "heavier.scene.json"
    scene.write_text((REPO / "yade_scripts" / "falling_spheres.scene.json").read_text()
                     .replace('"density": 2500.0', '"density": 3000.0'))
    proc = subprocess.run([sys.executable, "-m", "sphdem", "yade", str(SCRIPT), "--scene", str(scene),
                           "--out", str(tmp_path / "o.h5")], capture_output=True, text=True, timeout=300, cwd=REPO)
    assert proc.returncode != 0
    assert "sphere 0 has material density 2500 kg/m^3, the liquid's scene says solids.density = 3000" in proc.stderr
    assert "[sphdem] coupled run failed: YADE (MPI rank 0) exited with code 1" in proc.stderr


def test_a_scene_with_its_own_solids_is_refused(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "sphdem", "yade", str(SCRIPT), "--scene",
                           str(REPO / "studies" / "settling_sphere" / "scene.json")],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 2 and "the YADE script makes the solids" in proc.stderr
    assert "Traceback" not in proc.stderr
