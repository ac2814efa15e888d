"""Hard cases (issue: numerical stability on hard cases), short versions; SPHDEM_FULL=1 runs the long ones.

Each must run to its end with bounded energy and density error, or stop with the diagnosis where that is
the right answer. The dense bed at Phi = 0.9 (lambda ~ 50) is in test_implicit_viscosity.py; Table 4's
contact values, refused with the reason, in test_mixer_setup.py.
"""
import json
import os

import h5py
import numpy as np
import pytest

from conftest import REPO
from sphdem.scene import overrides_from
from sphdem import scene as scene_mod
from sphdem.liquid.output import read_series, read_snapshots
from sphdem.liquid.run import run_scene

HARD = REPO / "studies" / "hard_cases"
FULL = os.environ.get("SPHDEM_FULL") == "1"


def energy(series):
    return series["kinetic_energy"] + series["potential_energy"]


def test_drop_hits_the_floor_at_five_metres_per_second(tmp_path):
    scene = scene_mod.load(HARD / "drop_impact.json")
    out = tmp_path / "drop.h5"
    result = run_scene(scene, out, quiet=True)
    assert result["status"] == "completed", result["message"]
    s = read_series(out)
    # Water hammer: the impact compresses the contact zone by rho c0 v / (rho c0^2) = v / c0 = 0.167 (linear
    # acoustics). SPH smears the front over 2h, so the peak may fall short; measured 0.164.
    v_over_c = 5.0 / scene["liquid"]["sound_speed"]
    assert 0.6 * v_over_c < s["max_density_error"].max() < 1.3 * v_over_c
    e = energy(s)
    assert e.max() <= e[0] * (1 + 1e-3)  # artificial viscosity and the wall only take energy out
    for snap in read_snapshots(out):
        assert snap["position"][:, 2].min() > 0.0, "a particle went through the floor"


def test_very_viscous_column_steps_far_above_the_explicit_viscous_limit(tmp_path):
    end = 0.5 if FULL else 0.1
    scene = scene_mod.load(HARD / "viscous_column.json", {"time.end": end})
    out = tmp_path / "column.h5"
    result = run_scene(scene, out, quiet=True)
    assert result["status"] == "completed", result["message"]
    s = read_series(out)
    h = scene["liquid"]["smoothing_length_factor"] * scene["liquid"]["particle_spacing"]
    explicit_limit = 0.125 * h * h / scene["liquid"]["kinematic_viscosity"]
    assert np.median(s["dt"]) > 10 * explicit_limit  # measured 27 x
    assert s["max_density_error"].max() < 0.03
    e = energy(s)
    assert np.all(np.diff(e) <= 1e-6 * abs(e[0]))  # a viscous slump only dissipates
    if FULL:  # the same slump with the explicit step (14,000 steps to 0.1 s)
        ref = run_scene(scene_mod.load(HARD / "viscous_column.json", {"time.end": 0.1, "liquid.viscosity_solver": "explicit"}),
                        tmp_path / "explicit.h5", quiet=True)
        assert ref["status"] == "completed"
        a = read_series(out)
        b = read_series(tmp_path / "explicit.h5")
        k = np.searchsorted(a["time"], 0.1)
        assert a["kinetic_energy"][k] == pytest.approx(b["kinetic_energy"][-1], rel=0.1)


# --- the mixer at its hardest: through real YADE and through LIGGGHTS, tiny vessel (see test_mixer_run.py) ---

from test_mixer_run import SCENE as MIXER_SCENE, TINY  # noqa: E402


def mixer_run(tmp_path, name, *sets, dem="yade"):
    from sphdem.mixer_experiment import run_mixer
    out = tmp_path / f"{name}.h5"
    rc = run_mixer(MIXER_SCENE, out, overrides_from(TINY + list(sets)), timeout_s=900, plots=False, dem=dem)
    return rc, out


@pytest.mark.parametrize("dem", ["yade", "liggghts"])
def test_mixer_with_very_viscous_liquid_and_blades_at_full_speed(tmp_path, dem):
    # nu = 1 m^2/s (the paper's most viscous case), h = 0.75 dx = 15 mm, the blades at 10 rad/s within
    # 0.01 s. Explicitly the liquid would be held to the smaller of 0.125 h^2/nu = 2.8e-5 s and the drag
    # bound 0.5 / sum |drag rate| (lambda of eq 19 inside it; 2.7e-4 s measured, so not binding here).
    # Implicitly it steps at its acoustic limit C h / c0 = 1.25e-4 s, which at c0 = 30 m/s is only
    # 8 C nu / (h c0) = 4.4 x the viscous one: no scheme that keeps the acoustic limit can go further, so
    # the check is that the step sits at the acoustic limit (within 10 %, for the velocity term of eq 23),
    # and is therefore 4 x above the explicit limit. (At c0 = 10 m/s the viscous column below reaches 27 x.)
    rc, out = mixer_run(tmp_path, "viscous", "liquid.kinematic_viscosity=1.0", "liquid.smoothing_length_factor=0.75",
                        "liquid.viscosity_solver=\"implicit\"", "mixer.ramp_time=0.01", "time.end=0.2", dem=dem)
    assert rc == 0
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "completed"
        assert np.all(np.isfinite(f["mixer/liquid_position"][-1]))
        assert f["series/max_density_error"][:].max() < 0.5
        dt = f["series/dt"][:]
        scene = json.loads(f.attrs["scene"])
        drag_limit = f.attrs["explicit_drag_limit_min_s"]
    h = scene["liquid"]["smoothing_length_factor"] * scene["liquid"]["particle_spacing"]
    explicit_limit = min(0.125 * h * h / 1.0, drag_limit)
    acoustic_limit = scene["time"]["courant"] * h / scene["liquid"]["sound_speed"]
    assert np.median(dt) > 0.9 * acoustic_limit, (np.median(dt), acoustic_limit)
    assert np.median(dt) > 4 * explicit_limit, (np.median(dt), 0.125 * h * h, drag_limit)


@pytest.mark.parametrize("dem", ["yade", "liggghts"])
@pytest.mark.parametrize("rule, limit", [(7e7, 1e-3), ("soft", 0.2)])
def test_mixer_with_a_stiff_and_a_soft_dem_contact(tmp_path, rule, limit, dem):
    # Stiff: Table 4's k_n = 7e7 N/m with its damping replaced by the restitution 0.8 (Table 4's own c_n is
    # over-damped and refused); the step follows, t_c / 10 = 1.7e-6 s for 20 mm solids. Soft: k_n for
    # 10 % overlap at the tip speed (dt 10x larger than the default's). Both run on the same settled bed
    # with the blades at full speed after 0.01 s (the stiff one for 0.02 s, 11,600 steps); the overlap is
    # measured.
    # The bed is the default contact's (mixer.refill = never): settling it with k_n = 7e7 would take 3e5 steps.
    bed = tmp_path / "bed.packing.npz"
    from sphdem.scene import overrides_from
    from sphdem.mixer_experiment import prepare_packing
    prepare_packing(MIXER_SCENE, overrides_from(TINY), bed, dem=dem)
    sets = [f"mixer.packing_file=\"{bed}\"", "mixer.refill=\"never\""]
    sets += ["mixer.start_time=0.0", "mixer.ramp_time=0.01"]  # blades at full speed from 0.01 s
    sets += ["time.end=0.02", f"dem.contact.normal_stiffness={rule}"] if rule != "soft" else ["dem.contact.max_overlap=0.1"]
    rc, out = mixer_run(tmp_path, f"contact_{rule}", *sets, dem=dem)
    assert rc == 0
    with h5py.File(out, "r") as f:
        stats = json.loads(f.attrs["dem_statistics"])
    assert stats["max_overlap_fraction"] < limit
