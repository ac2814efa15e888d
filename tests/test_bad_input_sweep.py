"""A sweep of bad inputs through the command line, as a user meets them: each one exits 2 with a single
line that names the scene key (or the sphere, region or wall) and the rule it broke, and no traceback.
`sphdem check` runs every check a run makes before its first step (sphdem.liquid.preflight), so the sweep goes
through `check`; a few cases are run through `run` and `coupled` too, which must refuse them alike.
(Single rules at the API level: tests/test_bad_input.py.)"""
import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO
from sphdem.scene import set_dotted

OUT = {"box": {"lo": [5.0, 5.0, 5.0], "hi": [6.0, 6.0, 6.0]}}
# Values built from the base scene (the settling sphere: R = 0.5 m at (0, 0, 5) in a domain -5..5, 0..9 m).
PLACEHOLDERS = {
    "APPEND_OUTSIDE": lambda raw: raw["liquid"]["regions"] + [OUT],
    "SAME_CENTRE": lambda raw: [{"center": [0.0, 0.0, 5.0], "radius": 0.5}, {"center": [0.0, 0.0, 5.0], "radius": 0.5}],
    "BELOW_FLOOR": lambda raw: [{"center": [0.0, 0.0, 0.2], "radius": 0.5}],
    "OUTSIDE_DOMAIN": lambda raw: [{"center": [0.0, 0.0, 12.0], "radius": 0.5}],
    "NAN_CENTRE": lambda raw: [{"center": [0.0, float("nan"), 5.0], "radius": 0.5}],
    "LATTICE_OVERLAP": lambda raw: [dict(raw["solids"]["lattices"][0], radius=0.6)],
}
CASES = [
    # (base study, {dotted key: value}, text the one-line error must contain)
    ("dam_break", {"liquid.kinematic_viscosity": 0.0}, "'liquid.kinematic_viscosity' = 0.0: must be > 0"),
    ("dam_break", {"liquid.kinematic_viscosity": -1e-6}, "'liquid.kinematic_viscosity'"),
    ("dam_break", {"liquid.rest_density": 0}, "'liquid.rest_density'"),
    ("dam_break", {"liquid.sound_speed": -30}, "'liquid.sound_speed'"),
    ("dam_break", {"liquid.particle_spacing": "fine"}, "'liquid.particle_spacing'"),
    ("dam_break", {"liquid.particle_spacing": 0}, "'liquid.particle_spacing'"),
    ("dam_break", {"liquid.smoothing_length_factor": 0}, "'liquid.smoothing_length_factor'"),
    ("dam_break", {"time.courant": 0.5}, "'time.courant'"),
    ("dam_break", {"time.end": -1}, "'time.end'"),
    ("dam_break", {"time.dt": 1.0}, "'dt' = 1"),
    ("dam_break", {"time.dt": "fast"}, "'time.dt'"),
    ("dam_break", {"time.max_steps": -5}, "'time.max_steps'"),
    ("dam_break", {"wall_model.layers": 2}, "'wall_model.layers'"),
    ("dam_break", {"wall_model.type": "magic"}, "'wall_model.type'"),
    ("dam_break", {"liquid.shifting.enabled": "yes"}, "'liquid.shifting.enabled'"),
    ("dam_break", {"liquid.shifting.coefficient": 0}, "'liquid.shifting.coefficient'"),
    ("dam_break", {"liquid.density.method": "integrated"}, "'liquid.density.method'"),
    ("dam_break", {"liquid.density.diffusion": 2}, "'liquid.density.diffusion' = 2"),
    ("dam_break", {"liquid.density.hydrostatic_correction": "on"}, "'liquid.density.hydrostatic_correction'"),
    ("settling_sphere", {"liquid.density.method": "continuity"}, "'liquid.density.method' = 'continuity': not available with solids"),
    ("dam_break", {"output.snapshot_interval": -1}, "'output.snapshot_interval'"),
    ("dam_break", {"output.series_interval": -1}, "'output.series_interval'"),
    ("dam_break", {"liquid.viscosity": 1e-6}, "unknown scene key(s) ['viscosity'] in 'liquid'"),
    ("dam_break", {"gravity": [0, 0]}, "'gravity'"),
    ("dam_break", {"gravity": [0, 0, "down"]}, "'gravity'"),
    ("dam_break", {"domain.lo": [0, 0]}, "'domain.lo'"),
    ("dam_break", {"domain.hi": [-1.0, -1.0, -1.0]}, "'domain"),
    ("dam_break", {"domain.periodic": [True, False]}, "'domain.periodic'"),
    ("dam_break", {"liquid.regions": []}, "'liquid.regions'"),
    ("dam_break", {"liquid.regions": [OUT]}, "liquid.regions[0]"),
    ("dam_break", {"liquid.regions": "APPEND_OUTSIDE"}, "liquid.regions[1]"),
    ("dam_break", {"liquid.regions": [{"sphere": {"r": 1}}]}, "liquid.regions[0]"),
    ("dam_break", {"walls": [{"plane": {"point": [0, 0, 0]}}]}, "walls[0]"),
    ("dam_break", {"walls": [{"plane": {"point": [0, 0, 0], "normal": [0, 0, 0]}}]}, "walls[0]"),
    ("dam_break", {"stability.max_density_ratio": 1.0}, "'stability.max_density_ratio'"),
    ("dam_break", {"coupling.drag_law": "magic"}, "'coupling.drag_law'"),
    ("dam_break", {"coupling.sphere_model": "cube"}, "'coupling.sphere_model'"),
    ("dam_break", {"coupling.reach_update_steps": -1}, "'coupling.reach_update_steps'"),
    ("dam_break", {"dem.threads": 0}, "'dem.threads'"),
    ("dam_break", {"dem.dt": -1}, "'dem.dt'"),
    ("settling_sphere", {"solids.spheres": [{"center": [0.0, 0.0, 0.1], "radius": 0}]}, "'solids.spheres[0].radius'"),
    ("settling_sphere", {"solids.spheres": [{"center": [0.0, 0.0]}]}, "solids.spheres[0]"),
    ("settling_sphere", {"solids.spheres": "SAME_CENTRE"}, "solids.spheres[0] and solids.spheres[1] overlap"),
    ("settling_sphere", {"solids.spheres": "BELOW_FLOOR"}, "solids.spheres[0]"),
    ("settling_sphere", {"solids.spheres": "OUTSIDE_DOMAIN"}, "solids.spheres[0]"),
    ("settling_sphere", {"solids.spheres": "NAN_CENTRE"}, "solids.spheres[0].center"),
    ("settling_sphere", {"solids.density": 0}, "'solids.density'"),
    ("settling_sphere", {"solids.release_time": -1}, "'solids.release_time'"),
    ("settling_sphere", {"dem.dt": None}, "'dem.dt' is required"),
    ("u_tube", {"solids.lattices": "LATTICE_OVERLAP"}, "'solids.lattices[0].radius'"),
    ("couette", {"walls": [{"plane": {"point": [0, 0, 0], "normal": [0, 0, 1]}, "velocity": [0, 0, 1e-3]}]},
     "'walls[0].velocity' = [0.0, 0.0, 0.001]: must lie in the plane"),
    ("couette", {"walls": [{"cylinder": {"center": [0, 0, 0], "radius": 1.0}, "velocity": [1e-3, 0, 0]}]},
     "'walls[0].velocity': only a plane wall may have a velocity"),
    ("couette", {"walls": [{"plane": {"point": [0, 0, 0], "normal": [0, 0, 1]}, "velocity": "fast"}]},
     "'walls[0].velocity'"),
    ("mixer", {"mixer.solid_count": 0}, "mixer.solid_count = 0"),
    ("mixer", {"mixer.vessel_diameter": -1}, "'mixer.vessel_diameter'"),
    ("mixer", {"mixer.liquid_content": 2}, "mixer.liquid_content = 2"),
    ("mixer", {"mixer.blade_speed": 1}, "unknown scene key(s) ['blade_speed'] in 'mixer'"),
]


def write_case(tmp_path, base: str, sets: dict, name: str = "bad.json"):
    raw = json.loads((REPO / "studies" / base / "scene.json").read_text())
    for key, value in sets.items():
        set_dotted(raw, key, PLACEHOLDERS[value](raw) if isinstance(value, str) and value in PLACEHOLDERS else value)
    path = tmp_path / name
    path.write_text(json.dumps(raw))
    return path


def sphdem(*args, cwd):
    return subprocess.run([sys.executable, "-m", "sphdem", *map(str, args)], capture_output=True, text=True,
                          timeout=120, cwd=cwd)


def assert_refused(proc, expected: str):
    err = proc.stderr.strip()
    assert proc.returncode == 2, (proc.returncode, err[-2000:])
    assert "Traceback" not in err and len(err.splitlines()) == 1, err[-2000:]
    assert err.startswith("sphdem: error: ") and expected in err, err


def test_the_sweep_has_at_least_40_cases():
    assert len(CASES) >= 40


@pytest.mark.parametrize("base,sets,expected", CASES, ids=[f"{b}:{','.join(s)}" for b, s, _ in CASES])
def test_check_refuses_by_name(tmp_path, base, sets, expected):
    assert_refused(sphdem("check", write_case(tmp_path, base, sets), cwd=tmp_path), expected)


def test_an_overlapping_packing_file_is_refused(tmp_path):
    # A bed from a file (as the mixer's fill writes it): two of its spheres 10 % of d into each other.
    bed = tmp_path / "bed.npz"
    np.savez(bed, centres=np.array([[0.0, 0.0, 5.0], [0.9, 0.0, 5.0]]), radii=np.array([0.5, 0.5]),
             species=np.zeros(2, np.int8))
    scene = write_case(tmp_path, "settling_sphere", {"solids.spheres": [], "solids.packing_file": str(bed)})
    assert_refused(sphdem("check", scene, cwd=tmp_path),
                   "solids.packing_file sphere 0 and solids.packing_file sphere 1 overlap by 0.1 of the smaller diameter")


def test_a_good_scene_passes_check_with_a_summary(tmp_path):
    proc = sphdem("check", REPO / "studies" / "settling_sphere" / "scene.json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "ok: " in proc.stderr and "1 solid spheres" in proc.stderr
    json.loads(proc.stdout)  # the scene with its defaults, as before


@pytest.mark.parametrize("command,base,sets,expected", [
    ("run", "dam_break", {"liquid.regions": "APPEND_OUTSIDE"}, "liquid.regions[1] gives no particle"),
    ("run", "dam_break", {"time.max_steps": 0}, "'time.max_steps'"),
    ("coupled", "settling_sphere", {"solids.spheres": "SAME_CENTRE"}, "solids.spheres[0] and solids.spheres[1] overlap"),
    ("coupled", "settling_sphere", {"solids.spheres": "OUTSIDE_DOMAIN"}, "outside the domain"),
])
def test_runs_refuse_what_check_refuses(tmp_path, command, base, sets, expected):
    scene = write_case(tmp_path, base, sets)
    extra = ["--out", tmp_path / "out.h5"]
    assert_refused(sphdem(command, scene, *extra, cwd=tmp_path), expected)
    assert_refused(sphdem("check", scene, cwd=tmp_path), expected)
    assert not (tmp_path / "out.h5").exists()  # refused before anything ran
