"""Do two DEM backends give the same mixing? The mixing-index curves of the same experiment under each
backend, each run with two seeds, compared against the run-to-run scatter.

Band. The difference d(t) = xi_1 - xi_2 of two runs of one backend (two seeds, or 1 and 2 ranks, whose
round-off the sheared bed amplifies the same way) has a standard deviation sqrt(2) sigma, sigma being one
run's scatter. If the backends agree, the difference of their means over n_a and n_b runs scatters by
sigma sqrt(1/n_a + 1/n_b). So they agree at k sigma when RMS_t(mean_A - mean_B) <= k sigma
sqrt(1/n_a + 1/n_b), with sigma = RMS_t(d) / sqrt(2), d pooled over the backends that have two runs, over
the frames where the blades turn (t >= mixer.start_time). Reported: k = 2; the CI test uses k = 3.

    python3 -m sphdem.analysis.backend_agreement --a lig_s1.h5 lig_s2.h5 --b yade_s1.h5 yade_s2.h5 \\
        --out docs/liggghts/agreement.png
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import h5py
import numpy as np


def curve(path) -> tuple[np.ndarray, np.ndarray, str]:
    with h5py.File(path, "r") as f:
        return f["mixer/time"][:], f["mixer/mixing_index"][:], str(f.attrs.get("dem_backend", "yade"))


def compare(runs_a: list, runs_b: list, start_time: float = 0.0, k_sigma: float = 2.0) -> dict:
    curves = [curve(p) for p in [*runs_a, *runs_b]]
    n = min(len(c[0]) for c in curves)
    t = curves[0][0][:n]
    for c in curves[1:]:
        if not np.allclose(c[0][:n], t, atol=1e-9):
            raise ValueError("the runs were recorded at different times (mixer.record_interval): compare like with like")
    xi = np.array([c[1][:n] for c in curves])
    a, b = xi[: len(runs_a)], xi[len(runs_a):]
    moving = t >= start_time - 1e-12
    diffs = [r[0] - r[1] for r in (a, b) if len(r) == 2]
    seed_rms = float(np.sqrt(np.mean(np.concatenate([d[moving] for d in diffs]) ** 2))) if diffs else float("nan")
    mean_diff = a.mean(axis=0) - b.mean(axis=0)
    rms = float(np.sqrt(np.mean(mean_diff[moving] ** 2)))
    sigma = seed_rms / np.sqrt(2)
    band = float(k_sigma * sigma * np.sqrt(1 / len(a) + 1 / len(b)))
    return {"backends": [curves[0][2], curves[len(runs_a)][2]], "frames": int(n), "time": t.tolist(),
            "xi_a": a.tolist(), "xi_b": b.tolist(), "seed_difference_rms": seed_rms,
            "backend_difference_rms": rms, "backend_difference_max": float(np.max(np.abs(mean_diff[moving]))),
            "k_sigma": k_sigma, "band": band, "agree": bool(rms <= band),
            "final_xi_a": a[:, -1].tolist(), "final_xi_b": b[:, -1].tolist()}


def plot(result: dict, png: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = np.array(result["time"])
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for rows, colour, name in ((result["xi_a"], "tab:blue", result["backends"][0]),
                               (result["xi_b"], "tab:red", result["backends"][1])):
        for k, row in enumerate(rows):
            ax.plot(t, row, color=colour, lw=1.2, ls="-" if k == 0 else "--", label=f"{name}, seed {k + 1}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("mixing index ξ (eq 25, 1 = segregated)")
    ax.set_title(f"Backends: RMS of mean difference {result['backend_difference_rms']:.3f}, "
                 f"{result['k_sigma']:g}σ band {result['band']:.3f}", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=120)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--a", nargs="+", required=True, type=Path, help="HDF5 results of backend A (1 or 2 seeds)")
    ap.add_argument("--b", nargs="+", required=True, type=Path, help="HDF5 results of backend B")
    ap.add_argument("--start-time", type=float, default=None, help="blade start [s] (default: the scene's)")
    ap.add_argument("--out", type=Path, default=None, help="plot; the JSON goes beside it")
    args = ap.parse_args(argv)
    start = args.start_time
    if start is None:
        with h5py.File(args.a[0], "r") as f:
            start = json.loads(f.attrs["scene"])["mixer"]["start_time"] if "scene" in f.attrs else 0.0
    result = compare(args.a, args.b, start)
    summary = {k: v for k, v in result.items() if k not in ("time", "xi_a", "xi_b")}
    print(json.dumps(summary, indent=1))
    if args.out:
        plot(result, args.out)
        args.out.with_suffix(".json").write_text(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
