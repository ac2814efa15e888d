# Fills the mixer (sec 4.1): solids generated on a loose lattice, two species one per half, released to
# settle under gravity with the blades at rest; writes the settled bed once its fastest solid is slower
# than mixer.fill_rest_speed. DEM only (no liquid, no MPI).
#
#   yade -j1 -n -x yade_scripts/mixer_fill.py SCENE.json --out PACKING.npz [--set key=value ...]
#   (run by `python3 -m sphdem mixer`, which does this when the packing file is missing)
import os
import sys
import time

import numpy as np

from sphdem import scene as scene_mod
from sphdem.scene import overrides_from
from sphdem.mixer import yade_build
from sphdem.mixer.filling import bed_at_rest, fill_positions
from sphdem.scene.mixer_geometry import MixerGeometry

from yade import O


def fail(msg):
    print(f"[mixer-fill] FATAL: {msg}", file=sys.stderr, flush=True)
    os._exit(2)


args = sys.argv[1:]
try:
    scene_path, out = args[0], args[args.index("--out") + 1]
    sets = [args[i + 1] for i, a in enumerate(args) if a == "--set"]
    scene = scene_mod.load(scene_path, overrides_from(sets))
    m, contact = scene["mixer"], scene["dem"]["contact"]
    geo = MixerGeometry.from_scene(m)
    centres, species = fill_positions(m, geo)
except Exception as err:  # a bad scene: say so and stop (YADE would otherwise drop into its shell)
    fail(err)

radius = 0.5 * m["solid_diameter"]
material = yade_build.contact_material(contact, scene["solids"]["density"])
_, blades = yade_build.add_walls(geo, m, material)
ids = yade_build.add_solids(centres, np.full(len(centres), radius), material, m["solid_rotation"])
yade_build.set_engines(scene["gravity"], m["fill_damping"], blades, geo.axis_point)
O.dt = scene["dem"]["dt"]
print(f"[mixer-fill] {len(ids)} solids (d = {m['solid_diameter']} m), dt = {O.dt:.3g} s; settling until "
      f"99 % of them are slower than {m['fill_rest_speed']} m/s (at most {m['fill_max_time']} s)", file=sys.stderr, flush=True)
check_every = max(1, int(round(0.02 / O.dt)))
start, last_log = time.perf_counter(), 0.0
at_rest = False
while O.time < m["fill_max_time"]:
    for _ in range(check_every):
        O.step()
    v = yade_build.speeds(ids)
    if not np.all(np.isfinite(v)):
        fail(f"non-finite solid velocity at t = {O.time:.4g} s: the DEM is unstable at dt = {O.dt:.3g} s")
    if time.perf_counter() - last_log > 10:
        print(f"[mixer-fill] t = {O.time:.3g} s, v_max = {v.max():.3g} m/s, v_99% = {np.percentile(v, 99):.3g} m/s, wall {time.perf_counter() - start:.0f} s",
              file=sys.stderr, flush=True)
        last_log = time.perf_counter()
    if bed_at_rest(O.time, v, m):
        at_rest = True
        break
if not at_rest:
    fail(f"the bed is not at rest after mixer.fill_max_time = {m['fill_max_time']} s (99th percentile speed {np.percentile(v, 99):.3g} m/s); "
         "raise it or mixer.fill_damping")
pos = np.array([tuple(O.bodies[i].state.pos) for i in ids])
overlap = yade_build.max_overlap(radius)
wall = time.perf_counter() - start
tmp = out + ".tmp.npz"
np.savez(tmp, centres=pos, radii=np.full(len(ids), radius), species=species, settle_time=O.time,
         steps=O.iter, wall_seconds=wall, max_overlap=overlap)
os.replace(tmp, out)
print(f"[mixer-fill] at rest at t = {O.time:.3g} s ({O.iter} steps, {wall:.1f} s wall); bed top "
      f"{(pos[:, 2] + radius).max():.4g} m, largest overlap {100 * overlap:.3g} % of d -> {out}",
      file=sys.stderr, flush=True)
sys.stdout.flush()
os._exit(0)
