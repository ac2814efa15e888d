"""Command line: python3 -m sphdem run SCENE.json [--set key=value ...] [--out FILE.h5]."""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from sphdem import _core, scene as scene_mod
from sphdem.dem_backends import BACKENDS
from sphdem.scene import overrides_from
from sphdem.liquid.run import run_scene

REPO = Path(__file__).resolve().parents[3]
DEMO_SCENE = REPO / "studies" / "dam_break" / "scene.json"
MIXER_SCENE = REPO / "studies" / "mixer" / "scene.json"


def print_keys(schema: dict, prefix: str = "") -> None:
    for key, spec in schema.items():
        if isinstance(spec, dict):
            print_keys(spec, f"{prefix}{key}.")
            continue
        default, text = spec
        shown = "(required)" if default is scene_mod.REQUIRED else json.dumps(default)
        print(f"{prefix + key:34s} {shown:22s} {text}")


def add_backend_options(parser) -> None:
    parser.add_argument("--dem", choices=tuple(BACKENDS), default="yade",
                        help="DEM backend: YADE over FoamCoupling (default) or LIGGGHTS in process")
    parser.add_argument("--ranks", type=int, default=1,
                        help="MPI ranks of the LIGGGHTS DEM (--dem liggghts; the liquid runs on rank 0)")


def build_parser() -> argparse.ArgumentParser:
    """Every command and its options (the LIGGGHTS front end parses its own)."""
    ap = argparse.ArgumentParser(prog="sphdem", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a scene file")
    r.add_argument("scene", type=Path)
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key, e.g. --set liquid.particle_spacing=0.005")
    r.add_argument("--out", type=Path, help="HDF5 output path")
    r.add_argument("--quiet", action="store_true")
    r.add_argument("--restart", action="store_true",
                   help="continue from the checkpoint (output.checkpoint_interval) of an interrupted run")
    d = sub.add_parser("demo", help="the liquid-only dam break against Martin & Moyce (30 s)")
    d.add_argument("--out", type=Path, default=Path("out/demo.h5"))
    cp = sub.add_parser("coupled", help="run a scene with solids: YADE (DEM) + the SPH fluid program over MPI")
    cp.add_argument("scene", type=Path)
    cp.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    cp.add_argument("--out", type=Path, required=True, help="HDF5 output of the fluid side")
    cp.add_argument("--timeout", type=float, default=None, help="wall-clock limit [s]")
    cp.add_argument("--restart", action="store_true", help="continue an interrupted run from its newest checkpoints "
                                                           "(output.checkpoint_interval; YADE backend)")
    add_backend_options(cp)
    mx = sub.add_parser("mixer", help="the default experiment: high-shear mixer (fill, coupled YADE + SPH run, plots)")
    mx.add_argument("scene", type=Path, nargs="?", default=MIXER_SCENE)
    mx.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    mx.add_argument("--out", type=Path, default=Path("out/mixer.h5"), help="HDF5 result (default out/mixer.h5)")
    mx.add_argument("--timeout", type=float, default=None, help="wall-clock limit of the coupled run [s]")
    mx.add_argument("--no-plots", action="store_true")
    mx.add_argument("--restart", action="store_true", help="continue an interrupted run from its newest checkpoints "
                                                           "(output.checkpoint_interval; YADE backend)")
    add_backend_options(mx)
    sub.add_parser("liggghts", help="run a LIGGGHTS input script with the sphdem/coupling fix style "
                                    "(`sphdem liggghts SCRIPT.in --help`)")
    st = sub.add_parser("study", help="a parametric study: one mixer run per row of DIR/cases.csv, one comparison plot")
    st.add_argument("study_dir", type=Path)
    st.add_argument("--size", choices=("reduced", "paper"), default="reduced")
    st.add_argument("--jobs", type=int, default=None, help="cases at a time (default: cores / 2)")
    st.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override for every case")
    st.add_argument("--timeout", type=float, default=None, help="wall-clock limit per case [s]")
    st.add_argument("--cases", default=None, metavar="NAME,NAME",
                    help="run only these rows of cases.csv (comma-separated; a replicate needs its original)")
    st.add_argument("--until", type=float, default=None, metavar="T",
                    help="judge every case over t <= T [s] (cases run to different end times)")
    st.add_argument("--dem", choices=tuple(BACKENDS), default="yade",
                    help="DEM backend of every case (--dem of `sphdem mixer`); LIGGGHTS results go to results/SIZE_liggghts")
    cal = sub.add_parser("calibrate", help="fit the coupling constants (docs/coupling.md)")
    cal.add_argument("--law", choices=("kozeny_carman", "paper"), default="kozeny_carman",
                     help="drag law whose constants to fit (default: the default law, jointly)")
    cal.add_argument("--full", action="store_true", help="paper law: paper-size settling box (long)")
    cal.add_argument("--only", choices=("viscous", "darcy"), help="paper law: calibrate one constant only")
    cal.add_argument("--darcy-target", type=float, default=1 / 45,
                     help="eq-29 C the U-tube must show (default 1/45, Kozeny-Carman)")
    c = sub.add_parser("check", help="validate a scene file and print it with defaults filled in")
    c.add_argument("scene", type=Path)
    ys = sub.add_parser("yade", help="run your own YADE script coupled to the liquid of a scene "
                                     "(sphdem.yade.user_script; example: yade_scripts/falling_spheres.py)")
    ys.add_argument("script", type=Path, help="the YADE script (it calls sphdem.yade.attach)")
    ys.add_argument("--scene", type=Path, default=None,
                    help="the liquid's scene (default: SCRIPT.scene.json beside the script)")
    ys.add_argument("--out", type=Path, default=None, help="HDF5 result (default out/SCRIPT.h5)")
    ys.add_argument("--threads", type=int, default=1, help="YADE's OpenMP threads (-jN)")
    ys.add_argument("--timeout", type=float, default=None, help="wall-clock limit [s]")
    vx = sub.add_parser("xdmf", help="write the ParaView views (XDMF) of HDF5 results; runs write them when they end")
    vx.add_argument("results", type=Path, nargs="+", metavar="RESULT.h5")
    k = sub.add_parser("keys", help="list every scene key with its default and unit")
    k.add_argument("--mixer", action="store_true", help="the keys of the 'mixer' and 'dem.contact' sections")
    return ap


def _keys(args) -> int:
    if args.mixer:
        from sphdem.scene.mixer_contact import CONTACT_SCHEMA
        from sphdem.scene.mixer_section import MIXER_SCHEMA
        print_keys(MIXER_SCHEMA, "mixer.")
        print_keys(CONTACT_SCHEMA, "dem.contact.")
    else:
        print_keys(scene_mod.SCHEMA)
    return 0


def _yade(args) -> int:
    from sphdem.yade.user_script import run_user_script
    return run_user_script(args.script, args.scene, args.out, args.threads, args.timeout)


def _xdmf(args) -> int:
    from sphdem.liquid.xdmf import write_xdmf
    for path in args.results:
        if not path.is_file():
            print(f"sphdem: error: results: no such file {path}", file=sys.stderr)
            return 2
        for view in write_xdmf(path):
            print(view)
    return 0


def _check(args) -> int:
    from sphdem.liquid.preflight import preflight
    scene = scene_mod.load(args.scene)
    summary = preflight(scene)  # every check a run makes before its first step
    print(json.dumps(scene, indent=2))
    print(f"sphdem: {args.scene}: ok: {summary}", file=sys.stderr)
    return 0


def _calibrate(args) -> int:
    from sphdem.calibration import main as calibrate
    return calibrate(args.full, args.only, args.darcy_target, args.law)


def _coupled(args) -> int:
    from sphdem.dem_backends import backend
    return backend(args.dem).run_coupled(args.scene, args.out, overrides_from(args.set), args.ranks,
                                         args.timeout, args.restart)


def _study(args) -> int:
    from sphdem.study import run_study
    return run_study(args.study_dir, args.size, args.jobs, overrides_from(args.set), args.timeout, args.dem,
                     args.cases.split(",") if args.cases else None, args.until)


def _mixer(args) -> int:
    from sphdem.mixer_experiment import run_mixer
    try:
        return run_mixer(args.scene, args.out, overrides_from(args.set), args.timeout, not args.no_plots,
                         dem=args.dem, ranks=args.ranks, restart=args.restart)
    except RuntimeError as err:  # the fill failed; YADE printed why above
        print(f"sphdem: error: {err}", file=sys.stderr)
        return 3


def _demo(args) -> int:
    from sphdem.verification import dam_break_demo
    return dam_break_demo(DEMO_SCENE, args.out)


def _run(args) -> int:
    scene = scene_mod.load(args.scene, overrides_from(args.set))
    result = run_scene(scene, args.out, quiet=args.quiet, restart=args.restart)
    return 0 if result["status"] == "completed" else 3


COMMANDS = {"run": _run, "demo": _demo, "coupled": _coupled, "mixer": _mixer, "study": _study,
            "calibrate": _calibrate, "check": _check, "yade": _yade, "xdmf": _xdmf, "keys": _keys}


def main(argv=None) -> int:
    from_command_line = argv is None
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["liggghts"]:  # its own arguments, like the stock LIGGGHTS binary
        if from_command_line and "OMP_WAIT_POLICY" not in os.environ:
            # OpenMP reads it when it loads (already done): without PASSIVE, threads that spin while LIGGGHTS
            # steps made a tiny mixer 40x slower on a busy 2-core machine. Start again with it set.
            os.execve(sys.executable, [sys.executable, "-m", "sphdem", *argv],
                      {**os.environ, "OMP_WAIT_POLICY": "PASSIVE"})
        from sphdem.liggghts.frontend import main as liggghts_main
        return liggghts_main(argv[1:])
    args = build_parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except _core.ParameterError as err:  # a scene or parameter the run refuses: the message names it
        print(f"sphdem: error: {err}", file=sys.stderr)
        return 2
