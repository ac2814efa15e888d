"""Bad input gives a clear error naming the parameter and its limit; never a crash or a hang."""
import json
import subprocess
import sys

import pytest

from conftest import REPO, load_scene
from sphdem import ParameterError
from sphdem.liquid.build import make_simulation
from sphdem.scene import SceneError


@pytest.mark.parametrize("key,value,expected", [
    ("liquid__kinematic_viscosity", 0.0, "'liquid.kinematic_viscosity' = 0.0: must be > 0"),
    ("liquid__kinematic_viscosity", -1e-6, "'liquid.kinematic_viscosity' = -1e-06: must be > 0"),
    ("liquid__smoothing_length_factor", 0.0, "'liquid.smoothing_length_factor' = 0.0: must be > 0"),
    ("liquid__sound_speed", -30.0, "'liquid.sound_speed' = -30.0: must be > 0"),
    ("liquid__rest_density", 0.0, "'liquid.rest_density' = 0.0: must be > 0"),
    ("liquid__particle_spacing", "fine", "'liquid.particle_spacing' must be a finite number"),
    ("time__courant", 0.5, "'time.courant' = 0.5: must be <= 0.3"),
    ("wall_model__layers", 2, "'wall_model.layers' = 2: must be >= 3"),
    ("liquid__shifting__enabled", "yes", "'liquid.shifting.enabled' = 'yes': must be true or false"),
    ("liquid__shifting__surface_divergence", 3.5, "'liquid.shifting.surface_divergence' = 3.5: must lie in"),
    ("liquid__shifting__coefficient", 0.0, "'liquid.shifting.coefficient' = 0.0: must be > 0"),
    # an optional pair term's parameter, checked by its row of the engine's table (kPairTermParameters)
    ("liquid__artificial_viscosity", -0.1, "'liquid.artificial_viscosity' = -0.1: must be >= 0"),
    ("liquid__artificial_viscosity", "strong", "'liquid.artificial_viscosity' must be a finite number"),
])
def test_invalid_values_are_named(key, value, expected):
    with pytest.raises(SceneError) as err:
        load_scene("dam_break", **{key: value})
    assert expected in str(err.value)


def test_unknown_key_is_named_with_allowed_keys():
    with pytest.raises(SceneError, match=r"unknown scene key\(s\) \['viscosity'\] in 'liquid'; allowed: .*kinematic_viscosity"):
        load_scene("dam_break", liquid__viscosity=1e-6)


def test_zero_mass_and_nonpositive_h_rejected_by_engine():
    scene = load_scene("hydrostatic")
    from sphdem import _core
    from sphdem.liquid.build import make_config, make_particles
    parts = make_particles(scene)
    cfg = make_config(scene, parts)
    parts["mass"][5] = 0.0
    with pytest.raises(ParameterError, match="mass of particle 5.*must be > 0 kg"):
        _core.Simulation(parts["position"], parts["velocity"], parts["mass"], parts["kind"], parts["id"], cfg)
    parts["mass"][5] = 1e-3
    cfg.fluid.smoothing_length = -0.01
    with pytest.raises(ParameterError, match="'smoothing_length' = -0.01: must be > 0 m"):
        _core.Simulation(parts["position"], parts["velocity"], parts["mass"], parts["kind"], parts["id"], cfg)


def test_pair_term_parameters_come_from_the_engines_table():
    # One row of kPairTermParameters (fluid_model.hpp) gives the scene key with its default and unit, the check
    # above, the engine configuration and the engine's own refusal: no line of its own in the schema or build.
    from sphdem import _core
    from sphdem.liquid.build import make_config, make_particles
    from sphdem.scene import SCHEMA
    rows = {row["name"]: row for row in _core.FluidModel.pair_term_parameters()}
    assert rows["artificial_viscosity"]["minimum"] == 0.0 and rows["artificial_viscosity"]["default"] == 0.0
    default, text = SCHEMA["liquid"]["artificial_viscosity"]
    assert default == 0.0 and "Monaghan" in text and "[-]" in text
    scene = load_scene("hydrostatic", liquid__artificial_viscosity=0.07)
    parts = make_particles(scene)
    cfg = make_config(scene, parts)
    assert cfg.fluid.artificial_viscosity == 0.07
    cfg.fluid.artificial_viscosity = float("nan")  # the engine refuses it too, NaN included
    with pytest.raises(ParameterError, match="'artificial_viscosity' = nan: must be >= 0"):
        _core.Simulation(parts["position"], parts["velocity"], parts["mass"], parts["kind"], parts["id"], cfg)


def test_liquid_behind_a_wall_is_refused():
    scene = load_scene("hydrostatic")
    from sphdem import _core
    from sphdem.liquid.build import make_config, make_particles
    parts = make_particles(scene)
    cfg = make_config(scene, parts)
    parts["position"][0] = [0.05, 0.05, -0.004]  # below the floor, inside the domain box
    with pytest.raises(ParameterError, match="liquid particle 0.*is behind wall 'floor'"):
        _core.Simulation(parts["position"], parts["velocity"], parts["mass"], parts["kind"], parts["id"], cfg)


def test_fixed_dt_above_stable_limit_names_the_limit():
    # Viscous bound 0.125 h^2/nu = 0.125 (0.013)^2 / 0.02 = 1.06e-3 s; acoustic C h/c0 = 0.3*0.013/20 = 1.95e-4 s.
    scene = load_scene("hydrostatic", time__dt=1e-3)
    with pytest.raises(ParameterError, match=r"'dt' = 0.001: above the stable limit 0.000195 s set by the acoustic bound"):
        make_simulation(scene)
    sim, _ = make_simulation(load_scene("hydrostatic", time__dt=1e-4))  # below the limit: accepted
    assert sim.dt == 1e-4


def test_periodic_length_must_match_spacing():
    with pytest.raises(SceneError, match="periodic axis 0: domain length .* must be a multiple of liquid.particle_spacing"):
        load_scene("poiseuille", liquid__particle_spacing=3e-5)


def test_cli_reports_errors_without_traceback(tmp_path):
    bad = tmp_path / "bad.json"
    scene = json.loads((REPO / "studies" / "dam_break" / "scene.json").read_text())
    scene["liquid"]["sound_speed"] = 0
    bad.write_text(json.dumps(scene))
    proc = subprocess.run([sys.executable, "-m", "sphdem", "run", str(bad)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "sphdem: error: scene key 'liquid.sound_speed' = 0: must be > 0 m/s" in proc.stderr
    assert "Traceback" not in proc.stderr
