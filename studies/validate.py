#!/usr/bin/env python3
"""Full verification runs of the SPH core; writes docs/validation/results.json and the plots there.

  /usr/bin/python3 studies/validate.py            # all cases at full resolution (~5 min on 2 cores)
  /usr/bin/python3 studies/validate.py --quick    # the CI resolutions
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "sph_module" / "python"))

from sphdem import verification  # noqa: E402
from sphdem.analysis import dam_break  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", type=Path, default=REPO / "docs" / "validation")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        continuity = {"liquid.density.method": "continuity"}  # with delta-SPH diffusion (its default)
        rows.append(verification.hydrostatic(0.01, 0.5 if args.quick else 1.0, tmp))
        rows.append(verification.hydrostatic(0.01, 0.5 if args.quick else 1.0, tmp, continuity, label="_continuity"))
        for layers in ((10, 20) if args.quick else (10, 20, 40)):
            rows.append(verification.poiseuille(layers, 0.5, tmp, plot=(layers == 20)))
        histories = {}
        for dx in ((0.02,) if args.quick else (0.02, 0.01)):
            rows.append(verification.dam_break_front(dx, 0.3, tmp, plot=False))
            histories[f"sphdem, dx = {dx * 1000:g} mm"] = dam_break.front_history(tmp / f"dam_break_{dx}.h5", 0.2, dx)
            for label, sets in (("_continuity", continuity), ("_shifting", {"liquid.shifting.enabled": True})):
                rows.append(verification.dam_break_front(dx, 0.3, tmp, plot=False, overrides=sets, label=label))
        dam_break.plot(histories, args.out / "dam_break_front.png")
        for row in rows:
            if row.get("plot"):
                target = args.out / Path(row["plot"]).name
                Path(row["plot"]).replace(target)
                row["plot"] = str(target.relative_to(REPO) if target.is_relative_to(REPO) else target)
            print(json.dumps({k: v for k, v in row.items() if not isinstance(v, list)}), flush=True)
    meta = {"date": time.strftime("%Y-%m-%d %H:%M"), "machine": platform.node(), "cpu_count": os.cpu_count(),
            "omp_threads": os.environ.get("OMP_NUM_THREADS", "all"), "quick": args.quick}
    (args.out / "results.json").write_text(json.dumps({"meta": meta, "cases": rows}, indent=1))
    print(f"wrote {args.out / 'results.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
