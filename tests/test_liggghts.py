"""LIGGGHTS as the second DEM backend (in process, `fix sphdem/coupling`): errors reach the user, the
contact law is the paper's linear spring-dashpot, the settling sphere agrees with YADE and with 2 ranks,
and the tiny mixer runs from the same scene description as under YADE."""
import json
import math
import subprocess
import sys

import h5py
import numpy as np
import pytest

from conftest import REPO
from sphdem.scene import overrides_from
from sphdem import verification
from sphdem.analysis import settling
from sphdem.yade.coupled_run import run_coupled_scene
from sphdem.liggghts.run import environment, run_coupled
from sphdem.mixer_experiment import run_mixer

SETTLING = REPO / "studies" / "settling_sphere" / "scene.json"
MIXER = REPO / "studies" / "mixer" / "scene.json"
TINY = ["mixer.vessel_diameter=0.2", "mixer.vessel_height=0.2", "mixer.blade_length=0.096",
        "mixer.blade_height=0.0225", "mixer.solid_count=250", "mixer.start_time=0.05", "mixer.ramp_time=0.1",
        "mixer.rve_size=[0.06,0.06,0.06]", "mixer.record_interval=0.025", "time.end=0.3"]
WET = ["mixer.liquid_placement=in_bed", "mixer.liquid_content=0.3"]


def frontend(tmp_path, text, *extra):
    script = tmp_path / "case.in"
    script.write_text(text)
    return subprocess.run([sys.executable, "-m", "sphdem", "liggghts", str(script), *extra], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120, env=environment())


def test_liggghts_error_is_a_message_and_exit_2(tmp_path):
    # Stock LIGGGHTS would exit(1) from inside the library, and with -screen to a file say nothing.
    r = frontend(tmp_path, "units si\natom_style granular\nregion b block 0 1 0 1 0 1 units box\ncreate_box 1 b\n"
                 "fix bad all nosuchstyle\n", "--screen",
                 str(tmp_path / "screen"))
    assert r.returncode == 2, r.stderr
    assert 'Invalid fix style: "nosuchstyle"' in r.stderr


def test_coupling_fix_with_a_bad_scene_stops_with_the_scene_error(tmp_path):
    text = ("units si\natom_style granular\nregion b block 0 1 0 1 0 1 units box\ncreate_box 1 b\n"
            f"fix liquid all sphdem/coupling scene {tmp_path / 'missing.json'} out {tmp_path / 'o.h5'}\n")
    r = frontend(tmp_path, text, "--screen", str(tmp_path / "screen"))
    assert r.returncode == 2 and "missing.json" in r.stderr, r.stderr


RESTITUTION_PROBE = """
import json, sys
import numpy as np
from sphdem.liggghts import instance, script
contact = json.loads(sys.argv[1]); d, rho, dt = 0.02, 1000.0, float(sys.argv[2])
lmp = instance.open_instance(sys.argv[3])
instance.commands(lmp, "\\n".join([script.header([-0.1, -0.1, 0], [0.1, 0.1, 0.3], 1, 0.2 * d),
    script.contact_lines(contact, 1),
    f"fix floor all wall/gran {script.WALL_MODEL} primitive type 1 zplane 0.0 {script.WALL_SETTINGS}",
    f"create_atoms 1 single 0 0 {0.5 * d + 1e-3} units box", f"set group all density {rho} diameter {d}",
    script.motion_lines([0, 0, 0], dt), "velocity all set 0 0 -1.0 units box"]))
lmp.command("run 300")
print(json.dumps({"vz": float(lmp.gather_atoms()[0, 6])}))
"""


def test_liggghts_contact_is_the_linear_spring_dashpot(tmp_path):
    # A sphere hits the floor at 1 m/s without gravity: a linear spring-dashpot (k_n, c_n; eqs 9-11) returns
    # it at e = exp(-pi zeta / sqrt(1 - zeta^2)), zeta = c_n / (2 sqrt(k_n m)), with the sphere's own mass on a
    # wall. 2 %: dt = t_c / 10 resolves the contact with 10 steps (measured 0.8 % off).
    from sphdem import scene as scene_mod
    from sphdem.scene.mixer_section import expand
    scene = scene_mod.validate(expand(json.loads(MIXER.read_text())))
    c, dt = scene["dem"]["contact"], scene["dem"]["dt"]
    probe = tmp_path / "probe.py"
    probe.write_text(RESTITUTION_PROBE)
    r = subprocess.run([sys.executable, str(probe), json.dumps(c), str(dt), str(tmp_path / "screen")],
                       capture_output=True, text=True, timeout=120, env=environment())
    assert r.returncode == 0, r.stderr
    e = json.loads(r.stdout.strip().splitlines()[-1])["vz"]
    m = 1000.0 * math.pi * 0.02 ** 3 / 6
    zeta = c["normal_damping"] / (2 * math.sqrt(c["normal_stiffness"] * m))
    assert e == pytest.approx(math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2)), rel=0.02)


@pytest.fixture(scope="module")
def settling_runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("settle")
    runs = {"yade": d / "yade.h5", "liggghts": d / "lig.h5", "liggghts_2": d / "lig2.h5"}
    assert run_coupled_scene(SETTLING, runs["yade"], {}, timeout_s=300) == 0
    assert run_coupled(SETTLING, runs["liggghts"], {}, 1, timeout_s=300) == 0
    assert run_coupled(SETTLING, runs["liggghts_2"], {}, 2, timeout_s=300) == 0
    return runs


def test_settling_sphere_under_liggghts_matches_yade(settling_runs):
    # Same liquid, same exchange, another integrator (LIGGGHTS velocity Verlet, YADE leapfrog): the
    # terminal velocity agrees to 0.1 % (measured 6e-5) and meets Stokes in the cylinder to 3 %
    # (tests/test_coupled_yade.py).
    scene = verification.load("settling_sphere", {})
    lig = settling.report(settling_runs["liggghts"], scene)
    yade = settling.report(settling_runs["yade"], scene)
    assert lig["terminal_velocity"] == pytest.approx(yade["terminal_velocity"], rel=1e-3)
    assert abs(lig["relative_error"]) < 0.03
    with h5py.File(settling_runs["liggghts"], "r") as f:
        assert f.attrs["dem_backend"] == "liggghts" and f.attrs["status"] == "completed"


@pytest.mark.parametrize("backend", ["yade", "liggghts"])
def test_a_coupled_result_file_holds_its_time_split(settling_runs, backend):
    # Issue 13's /timings: the parts are measured separately (the liquid's C++ stages, the coupling's,
    # recording, the Python glue, and the wall time outside the liquid's calls), so they must add up
    # to the coupled loop's wall time; 5 % covers the set-up between the clock's start and the first
    # exchange (one refresh of the rates) and the close. Under LIGGGHTS the fix adds its own DEM and
    # gather/scatter seconds.
    with h5py.File(settling_runs[backend], "r") as f:
        t = dict(f["timings"].attrs)
    parts = t["liquid_s"] + t["coupling_s"] + t["record_s"] + t["glue_s"] + t["outside_liquid_s"]
    assert parts == pytest.approx(t["wall_s"], rel=0.05), t
    assert t["coupled_steps"] > 0 and t["liquid_steps"] >= t["coupled_steps"]
    assert min(t["liquid_s"], t["coupling_s"], t["outside_liquid_s"]) > 0
    assert ("dem_s" in t) == (backend == "liggghts")


def test_settling_sphere_two_ranks_match_one(settling_runs):
    # The liquid sees the spheres in atom-ID order whatever the rank count, and one sphere has no contact
    # sums to reorder. 1e-12 m/s: round-off only (measured 6e-15 when the 1-rank liquid ran on 2 OpenMP
    # threads; both run on one now).
    with h5py.File(settling_runs["liggghts"], "r") as a, h5py.File(settling_runs["liggghts_2"], "r") as b:
        va, vb = a["coupled/sphere_velocity"][:], b["coupled/sphere_velocity"][:]
    assert va.shape == vb.shape and np.max(np.abs(va - vb)) < 1e-12


def test_paraview_opens_the_tracked_spheres(settling_runs):
    # A coupled run's view of its tracked spheres (/coupled) at every series sample, with velocity and
    # the liquid's force, through ParaView's reader; sums against the HDF5 rows.
    from paraview_probe import probe
    path = settling_runs["liggghts"]
    seen = probe(path.with_name(path.stem + ".spheres.xdmf"))
    with h5py.File(path, "r") as f:
        c = f["coupled"]
        assert seen["times"] == pytest.approx(c["time"][()], rel=1e-12)
        for (block,), k in zip(seen["steps"], (0, c["time"].shape[0] - 1)):
            assert block["points"] == block["cells"] == c["sphere_position"].shape[1]
            assert block["coordinate_sum"] == pytest.approx(c["sphere_position"][k].sum(), rel=1e-12)
            assert block["arrays"]["velocity"][1] == pytest.approx(c["sphere_velocity"][k].sum(), rel=1e-12, abs=1e-15)
            assert block["arrays"]["liquid_force"][1] == pytest.approx(c["sphere_force"][k].sum(), rel=1e-12, abs=1e-15)
        assert c["sphere_force"][-1][0, 2] > 0  # the liquid holds the settling sphere up: a real row was read


@pytest.fixture(scope="module")
def tiny_mixers(tmp_path_factory):
    d = tmp_path_factory.mktemp("lmixer")
    bed = [f"mixer.packing_file={d / 'bed.npz'}"]
    runs = {name: d / f"{name}.h5" for name in ("one", "two", "seed2", "yade", "wet", "wet_dem", "wet_seed2")}
    assert run_mixer(MIXER, runs["one"], overrides_from(TINY + bed), timeout_s=600, plots=False, dem="liggghts") == 0
    assert run_mixer(MIXER, runs["two"], overrides_from(TINY + bed), timeout_s=600, plots=False, dem="liggghts", ranks=2) == 0
    # Another seed: another fill (its own bed) and another liquid thinning, for the run-to-run scatter.
    assert run_mixer(MIXER, runs["seed2"], overrides_from(TINY + ["mixer.seed=2", f"mixer.packing_file={d / 'bed2.npz'}"]),
                     timeout_s=600, plots=False, dem="liggghts") == 0
    assert run_mixer(MIXER, runs["yade"], overrides_from(TINY + bed + ["mixer.refill=never"]), timeout_s=600, plots=False) == 0
    # The liquid in the bed's pores, where the blades sweep it (on top of the tiny bed it never meets them),
    # with the scene's blade boxes and with the blades from LIGGGHTS' mesh (mixer.blades_from_dem).
    wet = TINY + WET + ["mixer.refill=never"]
    for name, extra in (("wet", bed), ("wet_dem", bed + ["mixer.blades_from_dem=true"]),
                        ("wet_seed2", ["mixer.seed=2", f"mixer.packing_file={d / 'bed2.npz'}"])):
        assert run_mixer(MIXER, runs[name], overrides_from(wet + extra), timeout_s=600, plots=False, dem="liggghts") == 0
    return runs


def test_tiny_mixer_under_liggghts_follows_the_scene(tiny_mixers):
    out = tiny_mixers["one"]
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "completed" and f.attrs["dem_backend"] == "liggghts"
        g = f["mixer"]
        assert g["solid_position"].shape[1] == 250 and set(np.unique(g["solid_species"][:])) == {0, 1}
        assert g["time"][-1] == pytest.approx(0.3, abs=1e-3) and np.all(np.isfinite(g["mixing_index"][:]))
        stats = json.loads(f.attrs["dem_statistics"])
    # The blades LIGGGHTS turned are where the liquid's schedule put its walls: the mesh dump carries 6
    # digits (a few 1e-6 rad); a step of lag would show as omega dt = 4.6e-4 rad.
    assert stats["blade_angle_error_rad"] < 5e-5
    # The overlap rule (1 % of d at the blade tip speed) holds in LIGGGHTS' contacts too, blades included
    # (measured 0.4 %).
    assert stats["max_overlap_fraction"] < 0.015
    script = out.with_suffix(".in").read_text()
    assert "sphdem/coupling scene" in script and "hooke/stiffness" in script and "zcylinder" in script


def test_tiny_mixer_two_ranks_match_one(tiny_mixers):
    # Same bed, same liquid (one OpenMP thread either way): LIGGGHTS on 2 ranks gives the same solids, frame
    # for frame, over the 0.3 s with the blades turning (measured: identical). 1e-9 d leaves room for
    # round-off only. (With the liquid on 2 threads in one of them, the sheared bed amplified that
    # round-off to 2e-6 m by 0.1 s and centimetres by 0.3 s: then agreement is statistical, as between seeds.)
    with h5py.File(tiny_mixers["one"], "r") as a, h5py.File(tiny_mixers["two"], "r") as b:
        pa, pb = a["mixer/solid_position"][:], b["mixer/solid_position"][:]
        d = a["mixer"].attrs["solid_diameter"]
    assert pa.shape == pb.shape
    assert np.max(np.abs(pa - pb)) < 1e-9 * d


def test_tiny_mixer_mixes_alike_under_yade_and_liggghts(tiny_mixers):
    # Same scene, other DEM (polygonal vs true cylinder, leapfrog vs velocity Verlet). The run-to-run
    # scatter is measured from two LIGGGHTS seeds (two fills); the YADE run on the first seed's bed must
    # agree with their mean within 3 sigma of it (sphdem/analysis/backend_agreement.py). Measured: seed
    # RMS 0.046, backend difference RMS 0.023 against a band of 0.12.
    from sphdem.analysis.backend_agreement import compare
    r = compare([tiny_mixers["one"], tiny_mixers["seed2"]], [tiny_mixers["yade"]], start_time=0.05, k_sigma=3.0)
    assert r["seed_difference_rms"] > 0, "two seeds gave identical curves: the scatter estimate is void"
    assert r["agree"], {k: r[k] for k in ("seed_difference_rms", "backend_difference_rms", "band")}


def test_tiny_mixer_with_its_blades_from_liggghts_mesh_mixes_as_with_the_scenes_blades(tiny_mixers):
    # Issue 15 test 4c: the built-in mixer with the liquid's blades taken from the DEM (LIGGGHTS' blade mesh,
    # its mid-planes, as sheets blade_thickness thick, followed as move/mesh turns them) against the blade
    # boxes the scene turns on the schedule, same bed. The sheet reaches half its thickness past the plate's edges,
    # so the runs differ (measured: by 1.3e-4 m of the solids by 0.3 s) and agreement is statistical: within
    # 3 sigma of two seeds' scatter (measured: difference RMS 0.020 of xi against a band of 0.105).
    from sphdem.analysis.backend_agreement import compare
    from sphdem.scene.mixer_geometry import MixerGeometry
    with h5py.File(tiny_mixers["wet_dem"], "r") as f:
        scene = json.loads(f.attrs["scene"])
        sheets = [w for w in scene["walls"] if w["name"] == "sphdem_blades"]
        assert len(sheets) == 1 and sheets[0]["mesh"]["liquid_side"] == "both"
        assert sheets[0]["mesh"]["thickness"] == scene["mixer"]["blade_thickness"]
        geo = MixerGeometry.from_scene(scene["mixer"])
        g = f["mixer"]
        gaps = [float(geo.distance_to_blades(g["liquid_position"][k], g["blade_angle"][k], mid_plane=True).min())
                for k in range(len(g["time"]))]
        dem_solids = g["solid_position"][:]
    with h5py.File(tiny_mixers["wet"], "r") as f:
        assert not any(w["name"] == "sphdem_blades" for w in json.loads(f.attrs["scene"])["walls"])
        box_solids = f["mixer/solid_position"][:]
    assert np.max(np.abs(dem_solids - box_solids)) > 0  # the liquid met the blades (and the rims differ)
    # The liquid keeps the spring-dashpot contact distance (dx/2) from the sheet's faces, as from the boxes'
    # (measured: 11.8 mm of the 12 mm, dx/2 + thickness/2, in both runs).
    reach = 0.5 * scene["liquid"]["particle_spacing"] + 0.5 * scene["mixer"]["blade_thickness"]
    assert min(gaps) > 0.9 * reach, (min(gaps), reach)
    r = compare([tiny_mixers["wet"], tiny_mixers["wet_seed2"]], [tiny_mixers["wet_dem"]], start_time=0.05, k_sigma=3.0)
    assert r["seed_difference_rms"] > 0
    assert r["agree"], {k: r[k] for k in ("seed_difference_rms", "backend_difference_rms", "band")}


def test_a_very_light_sphere_relaxes_without_overshoot_through_both_backends(tmp_path):
    # The settling sphere made 10,000 x lighter than the liquid (0.5 kg/m^3): K = 6 pi rho nu R (1 - Phi) F_hat
    # ~ 1.4e5 kg/s on M = 0.26 kg, so the DEM step of 2 ms has K dt / M ~ 1,000 once it is released at
    # t = 1 s. The plain explicit drag would multiply its slip by ~ -1,000 per step (and the run used to stop
    # there); with the relaxation factor both DEMs integrate it exactly: the sphere takes the velocity of the
    # liquid around it plus the slip its net buoyancy sustains, within a step. That liquid first swings
    # (measured: -0.11 m/s 0.01 s after the release, back through zero within 0.05 s, as the liquid the held
    # sphere had stopped is set free and takes the buoyancy the sphere hands it) and then rises with the
    # sphere at 0.028 m/s. Bounds: never faster than 0.5 m/s (an exploding explicit drag is at 1e3^n), rising
    # over the last 0.15 s and below twice Stokes' rise speed in the cylinder there (0.043 m/s; the tank's own
    # circulation adds ~0.01 m/s either way), and the same in both backends to 3 % (measured 1.3 %: YADE hands
    # the coupling v(n - 1/2) with x(n), LIGGGHTS v(n + 1/2) with x(n + 1), and at K dt / M = 1,000 the
    # sphere's velocity is the liquid's at that half step; the dense settling sphere agrees to 6e-5).
    sets = {"solids.density": 0.5, "time.end": 1.3, "output.series_interval": 0.01}
    yade_out, lig_out = tmp_path / "yade.h5", tmp_path / "lig.h5"
    assert run_coupled_scene(SETTLING, yade_out, sets, timeout_s=300) == 0
    assert run_coupled(SETTLING, lig_out, sets, 1, timeout_s=300) == 0
    rise = {}
    for name, out in (("yade", yade_out), ("liggghts", lig_out)):
        with h5py.File(out, "r") as f:
            assert f.attrs["status"] == "completed"
            t = f["coupled/time"][()]
            vz = f["coupled/sphere_velocity"][:, 0, 2]
        assert np.abs(vz).max() < 0.5, (name, np.abs(vz).max())
        late = vz[t > 1.15]
        assert len(late) > 10 and np.all(late > 0), (name, late)
        assert late.max() < 2 * 0.0545 / 1.263, (name, late.max())
        rise[name] = late.mean()
    assert rise["liggghts"] == pytest.approx(rise["yade"], rel=0.03), rise
