# YADE side of the coupled mixer (sec 4): the settled bed of the scene's packing file, the vessel and the
# blades (facets turned by a RotationEngine that follows the scene's schedule), coupled to the liquid
# through FoamCoupling every step. Writes its timing and contact statistics next to the fluid's HDF5.
#
#   Started by `python3 -m sphdem mixer SCENE.json` (through `sphdem coupled`; never by hand).
import json
import math
import os
import sys
import time

from sphdem import scene as scene_mod
from sphdem.coupling import checkpoint as coupled_checkpoint
from sphdem.scene import overrides_from
from sphdem.mixer import yade_build
from sphdem.scene.mixer_geometry import MixerGeometry
from sphdem.scene.rotation_schedule import BladeSchedule
from sphdem.scene.mixer_section import read_packing
from sphdem.yade import attach, dem_checkpoint

from yade import O

attach.init_mpi()
args = sys.argv[1:]
sets = [args[i + 1] for i, a in enumerate(args) if a == "--set"]
try:
    scene = scene_mod.load(args[0], overrides_from(sets))
    m, contact = scene["mixer"], scene["dem"]["contact"]
    if not scene["solids"]["packing_file"]:
        raise scene_mod.SceneError("mixer.packing_file is missing: run the scene with `python3 -m sphdem mixer`, "
                                   "which fills the vessel first")
    bed = read_packing(scene["solids"]["packing_file"])
except Exception as err:
    attach.abort(f"mixer_scene.py: {err}")

geo = MixerGeometry.from_scene(m)
schedule = BladeSchedule.from_scene(m)
out = os.environ.get("SPHDEM_FLUID_OUT")  # the result file; checkpoints and statistics sit next to it
restart = os.environ.get("SPHDEM_RESTART_DEM")  # a save of this scene (sphdem/coupling/checkpoint.py)
if restart:
    state = dem_checkpoint.load(restart)
    ids, blades, max_overlap, wall_before = state["ids"], state["blades"], state["max_overlap"], state["wall"]
    seconds_before = state["engine_seconds"]
    print(f"[yade] restarted from {restart} at t = {O.time:.6g} s, iteration {O.iter}", file=sys.stderr, flush=True)
else:
    material = yade_build.contact_material(contact, scene["solids"]["density"])
    _, blades = yade_build.add_walls(geo, m, material)
    ids = yade_build.add_solids(bed["centres"], bed["radii"], material, m["solid_rotation"])
    yade_build.set_engines(scene["gravity"], 0.0, blades, geo.axis_point)
    O.dt = scene["dem"]["dt"]
    max_overlap, wall_before, seconds_before = 0.0, 0.0, {}
attach.couple(ids)
rotation = [e for e in O.engines if e.label == "blades"][0]
steps = coupled_checkpoint.total_steps(scene)
for note in contact["notes"]:
    print(f"[yade] {note}", file=sys.stderr, flush=True)
print(f"[yade] mixer: {len(ids)} solids, {len(blades) // 2} blades, dt = {O.dt:.4g} s, {steps} steps",
      file=sys.stderr, flush=True)
O.timingEnabled = True


def engine_seconds():
    """Wall time per engine [s] since the start, over the segments between checkpoint reloads."""
    seconds = dict(seconds_before)
    for e in O.engines:  # execTime starts again at 0 after each reload
        name = e.label or type(e).__name__
        seconds[name] = seconds.get(name, 0.0) + e.execTime * 1e-9
    return seconds


overlap_every = max(1, int(round(0.05 / O.dt)))
# Only the solids within reach of the liquid are exchanged (coupling.reach_update_steps, the mixer's
# default): the fluid side writes where its liquid is (sphdem/coupling/reach.py) and the list follows it
# every reach_steps steps. A /mixer frame holds every solid, so the steps around each frame time and the
# last steps (the final state's frame) exchange them all: the fluid records a frame from the exchange
# that ends at the first time >= the frame's, which lies in that window whatever the two sides'
# rounding of the time.
reach_steps = scene["coupling"]["reach_update_steps"]
if reach_steps:
    from sphdem.coupling.reach import spheres_in_reach
    import numpy as np
    reach_file = out + ".reach.npz" if out else None
    ids_array = np.array(ids)
    exchanged = list(ids)
    refresh = True  # the list is to follow the liquid's reach at the next chance (the start, after a frame)
    frame_window = 3 * O.dt
    next_frame = 0.0
    while next_frame + frame_window < O.time + O.dt:  # frames before this (re)start's first step are written
        next_frame += m["record_interval"]
exchanged_total = 0
start = time.perf_counter()
while O.iter < steps:
    if reach_steps:
        t_end = O.time + O.dt
        while t_end > next_frame + frame_window:
            next_frame += m["record_interval"]
        wanted = exchanged
        if t_end >= next_frame - frame_window or O.iter >= steps - 4:  # a frame, or the final state's
            wanted, refresh = ids, True
        elif (refresh or O.iter % reach_steps == 0) and reach_file and os.path.exists(reach_file):
            mask = spheres_in_reach(reach_file, np.array([O.bodies[i].state.pos for i in ids]))
            if mask is not None:
                wanted, refresh = ids_array[mask].tolist(), False
        if wanted is not exchanged and wanted != exchanged:
            attach.set_bodies(wanted)
            exchanged = wanted
        exchanged_total += len(exchanged)
    # The engine turns the blades by omega dt within this step: omega at the step's middle makes the sum
    # over steps the schedule's integral (exact on the ramp and the plateau).
    rotation.angularVelocity = schedule.angular_velocity(O.time + 0.5 * O.dt)
    O.step()
    if (O.iter - 1) % overlap_every == 0:
        max_overlap = max(max_overlap, yade_build.max_overlap(0.5 * m["solid_diameter"]))
    if out and coupled_checkpoint.due(scene, O.iter):
        seconds_before = engine_seconds()
        dem_checkpoint.save(out, O.iter, {"ids": ids, "blades": blades, "max_overlap": max_overlap,
                                          "wall": wall_before + time.perf_counter() - start,
                                          "engine_seconds": seconds_before})
        attach.couple(ids)  # the save is reloaded: a new scene, new engines
        rotation = [e for e in O.engines if e.label == "blades"][0]
wall = wall_before + time.perf_counter() - start
angle_error = math.remainder(yade_build.blade_angle(blades[0], math.radians(m["initial_angle_deg"]))
                             - schedule.angle(O.time), 2 * math.pi)
if out:
    with open(out + ".dem.json", "w") as f:
        json.dump({"steps": O.iter, "time": O.time, "wall_seconds": wall, "engine_seconds": engine_seconds(),
                   "mean_exchanged_solids": exchanged_total / max(1, O.iter) if reach_steps else len(ids),
                   "max_overlap_fraction": max_overlap, "blade_angle_error_rad": angle_error,
                   "solids": len(ids), "dt": O.dt}, f, indent=1)
print(f"[yade] done: {O.iter} steps in {wall:.1f} s; largest overlap {100 * max_overlap:.3g} % of d; blade angle "
      f"vs schedule {angle_error:.2e} rad", file=sys.stderr, flush=True)
attach.finish()
