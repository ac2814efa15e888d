#!/usr/bin/env python3
"""The lid-driven cavity against Ghia, Ghia & Shin (1982), with the centreline plot.

  /usr/bin/python3 studies/lid_driven_cavity/run_and_plot.py --re 1000 --layers 30 --end 30 \\
      --variant plain --variant continuity+shifting        # ~30 / ~50 min on one core each

Runs each variant (scene overrides: plain = the defaults; continuity = liquid.density.method
'continuity'; shifting = liquid.shifting.enabled) side by side, one core each, and writes
docs/validation/cavity_re<Re>.png and a JSON line per variant with the largest centreline errors
(units of the lid speed) and the cost.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "sph_module" / "python"))

from sphdem import verification  # noqa: E402
from sphdem.analysis.mixer_plots import _pyplot  # noqa: E402

TERMS = {"continuity": {"liquid.density.method": "continuity"}, "shifting": {"liquid.shifting.enabled": True}}


def overrides(variant: str) -> dict:
    out = {}
    for term in variant.split("+"):
        if term != "plain" and term not in TERMS:
            raise SystemExit(f"--variant {variant!r}: unknown term {term!r} (plain, {', '.join(TERMS)} or a '+' of them)")
        out.update(TERMS.get(term, {}))
    return out


def run(args) -> dict:
    variant, layers, end, re, workdir = args
    return {"variant": variant, **verification.lid_driven_cavity(layers, end, workdir, reynolds=re,
                                                                   overrides=overrides(variant), label="_" + variant)}


def plot(rows: list[dict], re: int, path: Path) -> None:
    plt = _pyplot()
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4.5))
    table = verification.ghia(re)
    left.plot(table["u_vertical"][1], table["u_vertical"][0], "ko", label="Ghia et al. 1982")
    right.plot(table["v_horizontal"][0], table["v_horizontal"][1], "ko", label="Ghia et al. 1982")
    for row in rows:
        u, v = row["u_vertical"], row["v_horizontal"]
        label = f"{row['variant']}, L/dx = {row['layers']}"
        left.plot(u["sph"], u["positions"], "-", marker=".", label=label)
        right.plot(v["positions"], v["sph"], "-", marker=".", label=label)
    left.set(xlabel="u / U on x = L/2", ylabel="y / L", title=f"Re = {re}")
    right.set(xlabel="x / L", ylabel="v / U on y = L/2", title=f"Re = {re}")
    for ax in (left, right):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--re", type=int, default=1000, choices=(100, 1000))
    ap.add_argument("--layers", type=int, default=30)
    ap.add_argument("--end", type=float, default=30.0, help="simulated time [s]; the last 3 s are averaged")
    ap.add_argument("--variant", action="append", help="plain, continuity, shifting or a '+' of them")
    ap.add_argument("--out", type=Path, default=REPO / "docs" / "validation")
    args = ap.parse_args(argv)
    variants = args.variant or ["plain"]
    for v in variants:
        overrides(v)  # an unknown term fails before anything runs
    with tempfile.TemporaryDirectory() as tmp, ProcessPoolExecutor(len(variants)) as pool:
        rows = list(pool.map(run, [(v, args.layers, args.end, args.re, Path(tmp)) for v in variants]))
    for row in rows:
        print(json.dumps({k: row[k] for k in ("variant", "reynolds", "layers", "status", "wall_time_s",
                                               "us_per_liquid_particle_step")}
                         | {f"{n}_max_error": row[n]["max_error"] for n in ("u_vertical", "v_horizontal")}))
    args.out.mkdir(parents=True, exist_ok=True)
    plot(rows, args.re, args.out / f"cavity_re{args.re}.png")
    print(f"wrote {args.out / f'cavity_re{args.re}.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
