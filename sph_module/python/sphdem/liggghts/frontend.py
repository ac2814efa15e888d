"""`python3 -m sphdem liggghts SCRIPT.in`: runs an ordinary LIGGGHTS input script in this process, with
our `fix sphdem/coupling` style available to it. Under `mpirun -np N` every rank runs the script (LIGGGHTS'
own domain decomposition); the liquid lives on rank 0.

  fix liquid all sphdem/coupling scene studies/settling_sphere/scene.json out out/settling.h5

Exit codes: 0 completed; 2 a LIGGGHTS error or a bad argument (the message is printed); 3 the liquid went
unstable (its last good state is in the HDF5 file, group /last_good).
"""
from __future__ import annotations

import argparse
import json
import sys
import time

from sphdem import _core
from sphdem.liggghts import instance, liquid
from sphdem.liggghts.instance import LiggghtsError


def log(msg: str) -> None:
    print(f"[sphdem-liggghts] {msg}", file=sys.stderr, flush=True)


def statistics(fix: liquid.LiquidOfFix, wall: float, ranks: int) -> dict:
    t = instance._liggghts.exchange_timings(fix.fix_id)
    return {"backend": "liggghts", "ranks": ranks, "steps": t["steps"], "solids": t["spheres"],
            "dt": fix.scene["dem"]["dt"], "wall_seconds": wall, "liquid_seconds": t["liquid_s"] - fix.diagnostics_s,
            "diagnostics_seconds": fix.diagnostics_s,  # overlap sampling (YADE's is outside its engine times)
            "exchange_seconds": t["gather_s"],
            "mesh_pose_seconds": t["mesh_s"],  # the rigid fits of walls_to_liquid meshes (within exchange_seconds)
            "dem_seconds": max(0.0, wall - t["liquid_s"] - t["gather_s"]),
            "max_overlap_fraction": (fix.max_overlap / (2 * float(fix.liquid.bodies[:, 6].max()))
                                     if fix.liquid.bodies is not None and len(fix.liquid.bodies) else float("nan")),
            "note": "wall_seconds and dem_seconds include LIGGGHTS' set-up (read_data, walls) and the liquid's build"}


def run_script(path: str, variables: dict, screen: str) -> int:
    instance._liggghts.set_liquid_factory(liquid.factory)
    rank, ranks = instance.rank(), instance.ranks()
    status, message, rc = "completed", "", 0
    lmp = None
    start = time.perf_counter()
    try:
        lmp = instance.open_instance(screen, variables=variables)
        lmp.file(path)
    except _core.InstabilityError as err:
        status, message, rc = "unstable", str(err), 3
    except Exception as err:  # noqa: BLE001 - any error: the liquid's file still gets its status
        if rank != 0 and "liquid on rank 0 stopped" in str(err):
            return 3  # rank 0 reports it
        kind = "" if isinstance(err, (LiggghtsError, ValueError, OSError, RuntimeError)) else f"{type(err).__name__}: "
        status, message, rc = "failed", kind + str(err), 2
    wall = time.perf_counter() - start
    if rc and rank == 0:
        log(("STOPPED: " if rc == 3 else "ERROR: ") + message)
    for fix in liquid.LIQUIDS.values():
        if fix.liquid is None:  # it waited for the meshes of a run that never set up
            continue
        fix.sync()
        stats = statistics(fix, wall, ranks)
        fix.liquid.close(status, message, {"dem_statistics": json.dumps(stats)})
        log(f"{fix.fix_id}: {stats['steps']} DEM steps on {ranks} rank(s), wall {wall:.1f} s: DEM "
            f"{stats['dem_seconds']:.1f} s, liquid + coupling {stats['liquid_seconds']:.1f} s, gather/scatter "
            f"{stats['exchange_seconds']:.2f} s; largest overlap {100 * stats['max_overlap_fraction']:.3g} % of d")
    liquid.LIQUIDS.clear()  # closed: a later script in this process may use the same fix IDs
    if lmp is not None:
        lmp.close()
    return rc


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("script", help="LIGGGHTS input script")
    ap.add_argument("--var", nargs=2, action="append", default=[], metavar=("NAME", "VALUE"),
                    help="LIGGGHTS index variable, as -var NAME VALUE of the stock binary")
    ap.add_argument("--screen", default="/dev/stdout",
                    help="where LIGGGHTS writes its screen output (default: stdout)")
    args = ap.parse_args(argv)
    return run_script(args.script, dict(args.var), args.screen)


if __name__ == "__main__":
    sys.exit(main())
