"""The mixer's fill with LIGGGHTS (the same lattice, species and rest criterion as yade_scripts/mixer_fill.py):
the solids settle under gravity with the blades at rest, until 99 % of them are slower than
mixer.fill_rest_speed; the bed is written as the same packing file (centres, radii, species).
YADE's fill adds its NewtonIntegrator damping (mixer.fill_damping); LIGGGHTS has no such damping, so
here the contact damping alone settles the bed.

  python3 -m sphdem.liggghts.fill SCENE.json --out PACKING.npz      (run by `sphdem mixer --dem liggghts`)
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from sphdem import scene as scene_mod
from sphdem.liggghts import instance, script
from sphdem.liggghts.liquid import largest_overlap
from sphdem.mixer.filling import bed_at_rest, fill_positions
from sphdem.scene.mixer_geometry import MixerGeometry


def log(msg: str) -> None:
    if instance.rank() == 0:
        print(f"[mixer-fill] {msg}", file=sys.stderr, flush=True)


def fill(scene: dict, out: Path) -> int:
    m = scene["mixer"]
    script.check_supported(scene)
    geo = MixerGeometry.from_scene(m)
    centres, species = fill_positions(m, geo)
    radii = np.full(len(centres), 0.5 * m["solid_diameter"])
    dt = scene["dem"]["dt"]
    data = out.with_suffix(".fill.data")
    lo, hi = scene["domain"]["lo"], scene["domain"]["hi"]
    if instance.rank() == 0:
        script.write_data(data, centres, radii, species.astype(int) + 1, scene["solids"]["density"], lo, hi, 2)
    instance.MPI.COMM_WORLD.Barrier()
    lmp = instance.open_instance(str(out.with_suffix(".fill.screen")))
    instance.commands(lmp, "\n".join([
        script.header(lo, hi, 2, 0.5 * m["solid_diameter"], data), script.contact_lines(scene["dem"]["contact"], 2),
        script.mixer_walls(m, out.with_suffix(".fill.blades.stl"), moving=False),
        script.motion_lines(scene["gravity"], dt)]))
    log(f"{len(centres)} solids (d = {m['solid_diameter']} m), dt = {dt:.3g} s, {instance.ranks()} rank(s); settling "
        f"until 99 % are slower than {m['fill_rest_speed']} m/s (at most {m['fill_max_time']} s)")
    check_every = max(1, int(round(0.02 / dt)))
    start, last_log, at_rest, atoms, v = time.perf_counter(), 0.0, False, None, None
    while lmp.time < m["fill_max_time"]:
        lmp.command(f"run {check_every} pre no post no")
        atoms = lmp.gather_atoms()  # collective; rank 0 decides and tells the others
        verdict = None
        if atoms is not None:
            v = np.linalg.norm(atoms[:, 4:7], axis=1)
            if not np.all(np.isfinite(v)):
                verdict = "unstable"
            elif bed_at_rest(lmp.time, v, m):
                verdict = "rest"
            if time.perf_counter() - last_log > 10:
                log(f"t = {lmp.time:.3g} s, v_max = {v.max():.3g} m/s, v_99% = {np.percentile(v, 99):.3g} m/s, "
                    f"wall {time.perf_counter() - start:.0f} s")
                last_log = time.perf_counter()
        verdict = instance.MPI.COMM_WORLD.bcast(verdict, root=0)
        if verdict == "unstable":
            log(f"FATAL: non-finite solid velocity at t = {lmp.time:.4g} s: the DEM is unstable at dt = {dt:.3g} s")
            return 2
        if verdict == "rest":
            at_rest = True
            break
    wall = time.perf_counter() - start
    settle_time, steps = lmp.time, lmp.step
    lmp.close()
    if instance.rank() != 0:
        return 0 if at_rest else 2
    if not at_rest:
        log(f"FATAL: the bed is not at rest after mixer.fill_max_time = {m['fill_max_time']} s (99th percentile "
            f"speed {np.percentile(v, 99):.3g} m/s); raise it")
        return 2
    bodies = np.column_stack([atoms[:, 1:7], atoms[:, 7]])
    overlap = largest_overlap(bodies, geo, math.radians(m["initial_angle_deg"])) / m["solid_diameter"]
    tmp = out.with_suffix(".tmp.npz")
    np.savez(tmp, centres=atoms[:, 1:4], radii=atoms[:, 7], species=species, settle_time=settle_time,
             steps=steps, wall_seconds=wall, max_overlap=overlap, backend="liggghts")
    os.replace(tmp, out)
    for scratch in (data, out.with_suffix(".fill.blades.stl")):
        scratch.unlink(missing_ok=True)
    log(f"at rest at t = {settle_time:.3g} s ({steps} steps, {wall:.1f} s wall); bed top "
        f"{(atoms[:, 3] + atoms[:, 7]).max():.4g} m, largest overlap {100 * overlap:.3g} % of d -> {out}")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene")
    ap.add_argument("--out", required=True, type=Path)
    args = ap.parse_args(argv)
    try:
        scene = scene_mod.load(args.scene)
        return fill(scene, args.out.resolve())
    except (scene_mod.SceneError, instance.LiggghtsError) as err:
        log(f"FATAL: {err}")
        return 2


if __name__ == "__main__":
    sys.exit(main())
