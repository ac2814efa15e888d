#!/usr/bin/env python3
"""Benchmark: the default mixer's accuracy against its cost over the DEM settings that set its step.

The mixer's time step is the DEM's, dt = t_c / N (`dem.contact.steps_per_contact`, default 10), and t_c
follows k_n, which the overlap rule sizes (`dem.contact.max_overlap`, default 1 % of d at the tip speed).
This sweeps N x max_overlap, two seeds each, on the default mixer (studies/mixer/scene.json) and measures:

  error    RMS over the run of the seed-mean mixing index xi(t) (eq 25) minus that of the reference point
           (the finest: N = 20, 1 %). The run-to-run scatter sets a floor: two means of 2 seeds differ by
           sigma sqrt(1/2 + 1/2) = sigma by chance (sigma from the seed pairs, sphdem/analysis/
           backend_agreement.py), so errors below 2 sigma are reported as "within the scatter" and count
           as equal on the front;
  overlap  the largest solid overlap / d, against the rule's own target;
  contact  what the DEM step makes of a sphere-sphere impact (sphdem.scene.mixer_contact.stepped_restitution):
           the restitution averaged over where in a step the contact begins, against Table 4's e = 0.8, and
           its collision-to-collision range (0.788-0.836 at N = 10; 0.836 when it begins at a step's start);
  cost     wall time of the coupled loop (the fill is shared by nothing here and reported apart).

Two fronts are read off: on the mixing index alone (errors within the scatter equal; a point whose largest
overlap is more than twice its own rule's is not admissible), and among the points that keep the paper's
contact (sec 2.5): largest overlap <= 1 % of d and e within 5 % of 0.8. Runs use the LIGGGHTS backend (8-10x faster than YADE on this scene, and agreeing
with it within the scatter: docs/liggghts.md); `--dem yade` runs the same grid through YADE.

  nice -n 10 /usr/bin/python3 benchmarks/mixer_speed_vs_error.py            # 6 points x 2 seeds, ~15 min
  /usr/bin/python3 benchmarks/mixer_speed_vs_error.py --markdown             # the table from the JSON
  /usr/bin/python3 benchmarks/mixer_speed_vs_error.py --reanalyse            # analysis + plot again, no runs
  nice -n 10 /usr/bin/python3 benchmarks/mixer_speed_vs_error.py --dem yade --steps-per-contact 5 10 --overlaps 0.01
                                                                   # the same check through YADE, 4 runs, ~25 min
Output: benchmarks/results/mixer_speed_vs_error.json, docs/mixer/pareto_mixer.png.
"""
from __future__ import annotations

import argparse
import json
import math
import platform
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO / "sph_module" / "python"))
sys.path.insert(0, str(HERE))

from speed_vs_error import front_slack, pareto_front  # noqa: E402
from sphdem import scene as scene_mod  # noqa: E402
from sphdem.scene.mixer_contact import stepped_restitution  # noqa: E402

RESULTS = HERE / "results" / "mixer_speed_vs_error.json"
PLOT = REPO / "docs" / "mixer" / "pareto_mixer.png"
SCENE = REPO / "studies" / "mixer" / "scene.json"
STEPS_PER_CONTACT = (5, 10, 20)
MAX_OVERLAP = (0.01, 0.03)
SEEDS = (1, 2)
DEFAULT = {"steps_per_contact": 10, "max_overlap": 0.01}
CONTACT_SPEC = {"max_overlap": 0.01, "restitution_rtol": 0.05}  # paper sec 2.5 and Table 4 (e = 0.8)


def restitution_of(contact: dict) -> dict:
    """Two spheres' restitution at the run's step: mean over the contact's onset within a step, and range."""
    r = stepped_restitution(0.5 * contact["sphere_mass"], contact["normal_stiffness"], contact["normal_damping"],
                            contact["default_dt"])
    return {"restitution": r["mean"], "restitution_range": [r["min"], r["max"]],
            "restitution_target": contact["restitution"]}


def run_one(point: dict, seed: int, dem: str, workdir: Path, timeout_s: float) -> dict:
    out = workdir / f"n{point['steps_per_contact']}_ov{point['max_overlap']}_s{seed}.h5"
    sets = [f"dem.contact.steps_per_contact={point['steps_per_contact']}",
            f"dem.contact.max_overlap={point['max_overlap']}", f"mixer.seed={seed}"]
    cmd = [sys.executable, "-m", "sphdem", "mixer", "--out", str(out), "--no-plots", "--dem", dem,
           *[a for s in sets for a in ("--set", s)]]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=timeout_s)
    total = time.perf_counter() - t0
    row = {"seed": seed, "returncode": proc.returncode, "total_wall_s": total, "file": str(out)}
    if proc.returncode != 0 or not out.exists():
        row["tail"] = proc.stderr[-2000:]
        return row
    contact = scene_mod.load(out.with_suffix(".scene.json"))["dem"]["contact"]
    row.update(restitution_of(contact))
    with h5py.File(out, "r") as f:
        stats = json.loads(f.attrs.get("dem_statistics", "{}"))
        row.update(coupled_wall_s=float(f.attrs["wall_time_s"]), time=f["mixer/time"][:].tolist(),
                   xi=f["mixer/mixing_index"][:].tolist(), dem_steps=int(stats.get("steps", 0)),
                   dt=float(stats.get("dt", math.nan)), max_overlap_fraction=float(stats.get("max_overlap_fraction", math.nan)))
    return row


def analyse(points: list[dict]) -> dict:
    """Mean curves, errors against the reference, the scatter band, the front on coupled wall time."""
    ok = [p for p in points if all(r["returncode"] == 0 for r in p["runs"])]
    n = min(len(r["xi"]) for p in ok for r in p["runs"])
    for p in ok:
        xi = np.array([r["xi"][:n] for r in p["runs"]])
        p["mean_xi"] = xi.mean(axis=0).tolist()
        p["seed_difference_rms"] = float(np.sqrt(np.mean((xi[0] - xi[1]) ** 2)))
        p["cost_s"] = float(np.mean([r["coupled_wall_s"] for r in p["runs"]]))
        p["max_overlap_fraction"] = float(max(r["max_overlap_fraction"] for r in p["runs"]))
    # The reference: the finest point of the grid (most steps per contact, stiffest rule).
    reference = max((p["setting"] for p in ok), key=lambda st: (-st["max_overlap"], st["steps_per_contact"]))
    ref = next(p for p in ok if p["setting"] == reference)
    # sigma of one run: the RMS difference of two seeds is sigma sqrt(2), pooled over every point.
    sigma = float(np.sqrt(np.mean([p["seed_difference_rms"] ** 2 for p in ok])) / math.sqrt(2))
    band = 2 * sigma  # two 2-seed means differ by sigma sqrt(1/2 + 1/2) = sigma; 2 sigma ~ 95 %
    for p in ok:
        p["error"] = float(np.sqrt(np.mean((np.array(p["mean_xi"]) - np.array(ref["mean_xi"])) ** 2)))
        p["within_scatter"] = p["setting"] == reference or p["error"] <= band
        p["within_overlap_rule"] = p["max_overlap_fraction"] <= 2 * p["setting"]["max_overlap"]
    # On the front, errors within the scatter are equal (the band), and a point that breaks its own overlap
    # rule's tolerance is not admissible.
    for p in ok:
        r0 = p["runs"][0]
        p["restitution"] = r0["restitution"]
        p["restitution_range"] = r0.get("restitution_range")
        p["meets_contact_spec"] = (p["max_overlap_fraction"] <= CONTACT_SPEC["max_overlap"] and
                                   abs(r0["restitution"] / r0["restitution_target"] - 1) <= CONTACT_SPEC["restitution_rtol"])
    for suffix, admissible in (("", [p for p in ok if p["within_overlap_rule"]]),
                               ("_contact_spec", [p for p in ok if p["meets_contact_spec"]])):
        costs = [p["cost_s"] for p in admissible]
        errors = [max(p["error"], band) for p in admissible]
        front = pareto_front(costs, errors)
        for k, p in enumerate(admissible):
            p["on_front" + suffix] = k in front
            p["slack" + suffix] = front_slack(costs, errors, k)
    return {"sigma": sigma, "band": band, "reference": reference, "default": DEFAULT, "samples": n,
            "contact_spec": CONTACT_SPEC}


def outputs(dem: str) -> tuple[Path, Path]:
    """(JSON, plot) paths: the LIGGGHTS sweep is the documented one; other backends get a suffix."""
    suffix = "" if dem == "liggghts" else f"_{dem}"
    return RESULTS.with_name(RESULTS.stem + suffix + ".json"), PLOT.with_name(PLOT.stem + suffix + ".png")


def plot(res: dict) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ok = [p for p in res["points"] if "cost_s" in p]
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    ax.axhspan(0, res["band"], color="0.9", label=f"within the run-to-run scatter (2σ = {res['band']:.3f})")
    for p in ok:
        s = p["setting"]
        marker = "o" if s["max_overlap"] == 0.01 else "s"
        colour = "tab:red" if p.get("on_front") else ("0.4" if p["within_overlap_rule"] else "tab:orange")
        ax.scatter(p["cost_s"], p["error"], marker="*" if s == DEFAULT else marker, s=160 if s == DEFAULT else 50,
                   color=colour, zorder=3)
        if p.get("on_front_contact_spec"):
            ax.scatter(p["cost_s"], p["error"], marker="o", s=420, facecolors="none", edgecolors="k", zorder=2)
        ax.annotate(f"N={s['steps_per_contact']}, {100 * s['max_overlap']:.0f} %\noverlap {100 * p['max_overlap_fraction']:.2g} %",
                    (p["cost_s"], p["error"]), textcoords="offset points", xytext=(6, 4), fontsize=7)
    ax.set_xscale("log")
    ax.set_xlabel("coupled wall time per run [s]")
    r = res["reference"]
    ax.set_ylabel(f"RMS of mean ξ(t) − reference (N = {r['steps_per_contact']}, {100 * r['max_overlap']:.0f} %)")
    ax.set_title("default mixer: accuracy vs cost (red: ξ front; ringed: front keeping the paper's contact;\n"
                 "★ default; squares: 3 % overlap rule)", fontsize=9)
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    png = outputs(res["dem"])[1]
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=120)


def markdown(res: dict) -> str:
    rows = ["| N (steps per contact) | overlap rule | dt [s] | DEM steps | coupled wall [s] (mean of 2) | largest overlap | "
            "e of the stepped contact (mean over the onset; range) | error (RMS of mean ξ − reference) | within scatter? | on the ξ front? | "
            "on the front that keeps the contact? |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for p in res["points"]:
        s = p["setting"]
        if "cost_s" not in p:
            rows.append(f"| {s['steps_per_contact']} | {100 * s['max_overlap']:.0f} % | – | – | – | – | – | failed | – | – | – |")
            continue
        tag = (" **(default)**" if s == DEFAULT else "") + (" (reference)" if s == res["reference"] else "")

        def front(suffix, admissible, why):
            if not admissible:
                return why
            return "**yes**" if p.get("on_front" + suffix) else f"no ({p['slack' + suffix]:.2f}×)"
        r0 = p["runs"][0]

        def restitution(p):
            r = p.get("restitution_range")
            return f"{p['restitution']:.3f}" + (f" ({r[0]:.3f}–{r[1]:.3f})" if r else "")
        rows.append(f"| {s['steps_per_contact']}{tag} | {100 * s['max_overlap']:.0f} % | {r0['dt']:.3g} | {r0['dem_steps']} | "
                    f"{p['cost_s']:.0f} | {100 * p['max_overlap_fraction']:.2f} % | {restitution(p)} | {p['error']:.4f} | "
                    f"{'yes' if p['within_scatter'] else 'no'} | {front('', p['within_overlap_rule'], 'overlap > 2 x its rule')} | "
                    f"{front('_contact_spec', p['meets_contact_spec'], 'breaks it')} |")
    return "\n".join(rows) + f"\n\nScatter: σ = {res['sigma']:.4f} per run, band 2σ = {res['band']:.4f}."


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dem", choices=("liggghts", "yade"), default="liggghts")
    ap.add_argument("--workdir", type=Path, default=None, help="default out/mixer_speed_vs_error[_DEM]")
    ap.add_argument("--timeout", type=float, default=3600.0, help="per run [s]")
    ap.add_argument("--steps-per-contact", type=int, nargs="+", default=list(STEPS_PER_CONTACT))
    ap.add_argument("--overlaps", type=float, nargs="+", default=list(MAX_OVERLAP), help="overlap rules (fractions of d)")
    ap.add_argument("--markdown", action="store_true", help="print the table from the saved JSON and stop")
    ap.add_argument("--reanalyse", action="store_true",
                    help="redo the analysis and the plot from the saved JSON (the runs' files must still exist)")
    args = ap.parse_args(argv)
    results, _ = outputs(args.dem)
    if args.markdown:
        print(markdown(json.loads(results.read_text())))
        return 0
    if args.reanalyse:
        res = json.loads(results.read_text())
        res.setdefault("dem", args.dem)
        for p in res["points"]:
            for r in p["runs"]:
                r.update(restitution_of(scene_mod.load(Path(r["file"]).with_suffix(".scene.json"))["dem"]["contact"]))
        res.update(analyse(res["points"]))
        results.write_text(json.dumps(res, indent=1))
        plot(res)
        print(markdown(res))
        return 0
    args.workdir = args.workdir or REPO / "out" / ("mixer_speed_vs_error" + ("" if args.dem == "liggghts" else f"_{args.dem}"))
    args.workdir.mkdir(parents=True, exist_ok=True)
    points = []
    for ov in args.overlaps:
        for n in args.steps_per_contact:
            setting = {"steps_per_contact": n, "max_overlap": ov}
            runs = []
            for seed in SEEDS:
                print(f"[mixer-sve] N = {n}, overlap rule {ov}, seed {seed} ...", flush=True)
                runs.append(run_one(setting, seed, args.dem, args.workdir, args.timeout))
                print(f"[mixer-sve]   exit {runs[-1]['returncode']}, coupled wall {runs[-1].get('coupled_wall_s', math.nan):.1f} s, "
                      f"overlap {100 * runs[-1].get('max_overlap_fraction', math.nan):.2f} % of d", flush=True)
            points.append({"setting": setting, "runs": runs})
    res = {"points": points, "dem": args.dem,
           "machine": {"node": platform.node(), "cpu": platform.processor() or platform.machine(), "python": platform.python_version()},
           "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
           "commit": subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True).stdout.strip()}
    res.update(analyse(points))
    results.parent.mkdir(parents=True, exist_ok=True)
    results.write_text(json.dumps(res, indent=1))
    plot(res)
    print(markdown(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
