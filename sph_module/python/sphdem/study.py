"""`python3 -m sphdem study DIR`: a parametric study of the mixer, one case per row of DIR/cases.csv.

DIR/study.json names the base scene ("scene"; "paper_scene" with --size paper), the overrides that make
the reduced size ("reduced", default size), a title and the paper's conclusion to check. Columns of
cases.csv other than "case" and "replicate_of" are dotted scene keys; a row with "replicate_of" repeats
another case with other overrides (a seed) and measures the run-to-run scatter the check is judged by. Every case writes DIR/results/<case>.h5 and a log;
a case whose file says "completed" is not run again (a batch can be stopped and restarted; an
interrupted case goes on from its newest coupled checkpoint when it wrote any, with
--set output.checkpoint_interval=S, and otherwise starts over, reusing the settled bed). Cases that share the bed's parameters share one
packing file (studies/results/packings/, shared by all studies), made once before the cases start. Cases run in parallel when --jobs > 1 (each coupled
case uses two processes). At the end: DIR/results/summary.json and DIR/results/<study>.png (one mixing
index curve per case), and the check against the paper's conclusion, printed.
"""
from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import h5py
import numpy as np

from sphdem import scene as scene_mod
from sphdem.coupling import checkpoint as coupled_checkpoint
from sphdem.dem_backends import backend
from sphdem.scene import overrides_from

REPO = Path(__file__).resolve().parents[3]


def log(msg: str) -> None:
    print(f"[sphdem-study] {msg}", flush=True)


def read_cases(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows or "case" not in rows[0]:
        raise scene_mod.SceneError(f"{path}: needs a header row with a 'case' column and one row per case")
    cases = []
    for k, row in enumerate(rows):
        # Cells parse as --set values do: JSON where it parses, else a string.
        sets = overrides_from([f"{key}={text}" for key, text in row.items() if key not in ("case", "replicate_of")])
        if not row["case"]:
            raise scene_mod.SceneError(f"{path}: row {k + 2} has an empty 'case' name")
        cases.append({"case": row["case"], "sets": sets, "replicate_of": row.get("replicate_of") or None})
    return cases


def select_cases(cases: list[dict], only: list[str] | None) -> list[dict]:
    """The rows named in `only` (all rows when None), in the table's order. A replicate row needs its
    original in the selection, since the scatter band is measured between the two."""
    if not only:
        return cases
    names = {c["case"] for c in cases}
    unknown = [name for name in only if name not in names]
    if unknown:
        raise scene_mod.SceneError(f"--cases: no case {', '.join(map(repr, unknown))} in cases.csv "
                                   f"(cases: {', '.join(sorted(names))})")
    chosen = [c for c in cases if c["case"] in only]
    orphans = [c["case"] for c in chosen if c["replicate_of"] and c["replicate_of"] not in only]
    if orphans:
        raise scene_mod.SceneError(f"--cases: replicate {', '.join(orphans)} needs its original case selected too")
    return chosen


def case_status(h5: Path) -> str:
    if not h5.exists():
        return "missing"
    try:
        with h5py.File(h5, "r") as f:
            return str(f.attrs.get("status", "unknown"))
    except OSError:
        return "unreadable"


def case_metrics(h5: Path, scene: dict, until: float | None = None) -> dict:
    """Numbers the conclusions are checked on: the mixing index late in the run (mean over the last
    third of the blade-running time), the share of the liquid within 0.2 R of the vessel wall, and where
    the liquid is: the share of liquid particles inside the bed (liquid_in_bed, late mean; see
    liquid_in_bed()) and, where the run recorded its force budget, the share of the bed's weight the
    liquid carries in its lower half (liquid_support_lower_bed, late mean). `until` [s]: judge the run as
    if it had ended there, so that cases of different lengths are compared over the same window."""
    with h5py.File(h5, "r") as f:
        g = f["mixer"]
        t, xi, lacey = g["time"][:], g["mixing_index"][:], g["lacey_index"][:]
        if until is not None:
            frames = t <= until + 1e-9
            t, xi, lacey = t[frames], xi[frames], lacey[frames]
        r_vessel, centre = g.attrs["vessel_radius"], np.asarray(g.attrs["axis_center"])
        d = float(g.attrs["solid_diameter"])
        start = scene["mixer"]["start_time"]
        late = t >= start + 2.0 / 3.0 * (t[-1] - start)
        liquid = g["liquid_position"][len(t) - 1]
        in_bed = [liquid_in_bed(g["solid_position"][k], g["liquid_position"][k], d) for k in np.flatnonzero(late)]
        support = float("nan")
        if "force_budget" in g and g["force_budget"].shape[0] == g["time"].shape[0]:  # one row per frame
            budget = g["force_budget"][: len(t)][late]     # (frames, bins, 4)
            lower = budget[:, : budget.shape[1] // 2, 3]
            support = float(np.nanmean(lower)) if np.isfinite(lower).any() else float("nan")
        wall = float(f.attrs.get("wall_time_s", np.nan))
    r = np.hypot(liquid[:, 0] - centre[0], liquid[:, 1] - centre[1])
    return {"late_mixing_index": float(np.nanmean(xi[late])), "final_mixing_index": float(xi[-1]),
            "final_lacey_index": float(lacey[-1]), "liquid_at_rim": float(np.mean(r > 0.8 * r_vessel)),
            "liquid_in_bed": float(np.mean(in_bed)) if in_bed else float("nan"),
            "liquid_support_lower_bed": support, "end_time": float(t[-1]), "wall_time_s": wall}


def liquid_in_bed(solids: np.ndarray, liquid: np.ndarray, diameter: float, threshold: float = 0.3) -> float:
    """Share of the liquid particles inside the bed: where the solid fraction counted from the solid
    centres within 2 d (their volume over that sphere's) is at least `threshold`: inside a settled bed
    ~0.6, at its surface ~0.3, one diameter above it ~0.1 (geometry of the 2 d sphere's cap)."""
    if len(liquid) == 0 or len(solids) == 0:
        return float("nan")
    from scipy.spatial import cKDTree
    radius = 2.0 * diameter
    counts = np.array([len(n) for n in cKDTree(solids).query_ball_point(liquid, radius)])
    phi = counts * (diameter / (2 * radius)) ** 3
    return float(np.mean(phi >= threshold))


def check_trend(values: list[float], metrics: list[float], expect: str, scatter: float) -> tuple[bool, str]:
    """Does the metric follow the expected trend with the parameter, beyond the run-to-run scatter?"""
    order = np.argsort(values)
    m = np.asarray(metrics)[order]
    steps = np.diff(m)
    if expect == "increasing":
        ok = bool(np.all(steps > -scatter)) and m[-1] - m[0] > scatter
    elif expect == "decreasing":
        ok = bool(np.all(steps < scatter)) and m[0] - m[-1] > scatter
    elif expect == "converged":
        ok = bool(np.ptp(m) < 3 * scatter)
    else:
        raise ValueError(f"unknown trend {expect!r}")
    return bool(ok), "metric by increasing parameter: " + ", ".join(f"{v:.3g}" for v in m)


def run_case(case: dict, scene_path: Path, out_dir: Path, sets: dict, timeout: float | None, dem: str = "yade") -> dict:
    h5 = out_dir / f"{case['case']}.h5"
    status = case_status(h5)
    if status == "completed":
        log(f"{case['case']}: already completed, kept")
        return {"case": case["case"], "status": "completed", "reused": True}
    args = [sys.executable, "-m", "sphdem", "mixer", str(scene_path), "--out", str(h5), "--no-plots", "--dem", dem]
    for key, value in {**sets, **case["sets"]}.items():
        args += ["--set", f"{key}={json.dumps(value)}"]
    if timeout:
        args += ["--timeout", str(timeout)]
    # An interrupted case that wrote coupled checkpoints (--set output.checkpoint_interval=...) goes on
    # from the newest pair instead of starting over.
    found = coupled_checkpoint.existing(h5)
    resume = backend(dem).resumes_studies and status == "running" and bool(set(found["liquid"]) & set(found["dem"]))
    if resume:
        args.append("--restart")
    log(f"{case['case']}: {'resuming from its checkpoint' if resume else 'running'} "
        f"({' '.join(f'{k}={v}' for k, v in case['sets'].items())}); log {h5.with_suffix('.log')}")
    start = time.perf_counter()
    with open(h5.with_suffix(".log"), "a" if resume else "w") as logf:
        rc = subprocess.run(args, stdout=logf, stderr=subprocess.STDOUT, cwd=REPO).returncode
    status = case_status(h5)
    log(f"{case['case']}: {status} (exit {rc}) after {time.perf_counter() - start:.0f} s")
    return {"case": case["case"], "status": status, "exit": rc}


def run_study(study_dir: Path, size: str = "reduced", jobs: int | None = None, extra_sets: dict | None = None,
              timeout: float | None = None, dem: str = "yade", only: list[str] | None = None,
              until: float | None = None) -> int:
    from sphdem.mixer_experiment import fill_key, prepare_packing
    study_dir = Path(study_dir).resolve()
    spec = json.loads((study_dir / "study.json").read_text())
    cases = select_cases(read_cases(study_dir / "cases.csv"), only)
    scene_path = (study_dir / spec["paper_scene" if size == "paper" else "scene"]).resolve()
    base_sets = dict(spec.get("reduced", {})) if size == "reduced" else {}
    base_sets.update(extra_sets or {})
    out_dir = study_dir / "results" / f"{size}{backend(dem).result_suffix}"
    out_dir.mkdir(parents=True, exist_ok=True)
    jobs = jobs or max(1, (os.cpu_count() or 2) // 2)
    log(f"{spec['title']}: {len(cases)} cases, size {size}, DEM {dem}, {jobs} at a time -> {out_dir}")
    # One settled bed per distinct set of fill parameters, made before the cases start (no races).
    scenes = {}
    for case in cases:
        sets = {**base_sets, **case["sets"]}
        scene = scene_mod.load(scene_path, sets)
        # Filled by the cases' own DEM backend: a bed of the other one has another key, and every case
        # would refill it, two at a time, into the same file.
        packing = REPO / "studies" / "results" / "packings" / f"packing_{fill_key(scene, dem)}.npz"
        case["sets"] = {**case["sets"], "mixer.packing_file": str(packing)}
        prepare_packing(scene_path, sets, packing, dem)
        scenes[case["case"]] = scene
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        results = list(pool.map(lambda c: run_case(c, scene_path, out_dir, base_sets, timeout, dem), cases))
    done = [(c, r) for c, r in zip(cases, results) if r["status"] == "completed"]
    summary = {"title": spec["title"], "size": size, "dem": dem, "scene": str(scene_path), "base_overrides": base_sets,
               "judged_until_s": until, "cases": []}
    for case, result in zip(cases, results):
        entry = {**result, "overrides": case["sets"]}
        if result["status"] == "completed":
            entry["metrics"] = case_metrics(out_dir / f"{case['case']}.h5", scenes[case["case"]], until)
        summary["cases"].append(entry)
    if done:
        from sphdem.analysis.mixer_plots import plot_study
        png = out_dir / f"{study_dir.name}.png"
        plot_study([(out_dir / f"{c['case']}.h5", c["case"]) for c, _ in done], png,
                   f"{spec['title']}\n[{size} size]")
        summary["plot"] = str(png)
        log(f"comparison plot {png}")
    checks = []
    if len(done) == len(cases) and "check" in spec:
        by_name = {e["case"]: e for e in summary["cases"]}
        trend_cases = [c for c in cases if not c["replicate_of"]]
        for chk in [spec["check"], *([spec["check"]["also"]] if "also" in spec["check"] else [])]:
            key = spec["check"]["key"]
            values = [float(c["sets"][key]) for c in trend_cases]
            metrics = [by_name[c["case"]]["metrics"][chk["metric"]] for c in trend_cases]
            # Run-to-run scatter: a replicate row (same parameters, another seed for the fill and the
            # liquid's placement) against its original; without one, the study's stated band.
            diffs = [abs(by_name[c["case"]]["metrics"][chk["metric"]] - by_name[c["replicate_of"]]["metrics"][chk["metric"]])
                     for c in cases if c["replicate_of"]]
            scatter = max(diffs) if diffs else float(spec.get("scatter", {}).get(chk["metric"], 0.02))
            ok, text = check_trend(values, metrics, chk["expect"], scatter)
            checks.append({"metric": chk["metric"], "expect": chk["expect"], "paper": chk["paper"],
                           "agrees": ok, "detail": text, "scatter_band": scatter,
                           "scatter_from": "replicate" if diffs else "stated"})
            log(f"check '{chk['paper']}': {'AGREES' if ok else 'DOES NOT AGREE'} ({chk['metric']} expected "
                f"{chk['expect']} with {key}; {text}; band {scatter})")
    summary["checks"] = checks
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=1))
    log(f"summary {out_dir / 'summary.json'}")
    return 0 if len(done) == len(cases) else 3

