"""The mixer's settled bed made by YADE alone: yade_scripts/mixer_fill.py on the resolved mixer scene."""
from __future__ import annotations

import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[4]
FILL_SCRIPT = REPO / "yade_scripts" / "mixer_fill.py"


def fill_mixer_bed(resolved_scene: Path, packing: Path, threads: int) -> None:
    """Runs the fill with `threads` OpenMP threads; raises RuntimeError unless it wrote `packing`."""
    cmd = ["yade", f"-j{threads}", "-n", "-x", str(FILL_SCRIPT), str(resolved_scene), "--out", str(packing)]
    print("[sphdem-mixer] filling: " + " ".join(cmd), flush=True)
    result = subprocess.run(cmd, cwd=REPO, stdout=subprocess.DEVNULL)
    if result.returncode != 0 or not Path(packing).exists():
        raise RuntimeError(f"the fill failed (exit {result.returncode}); see its [mixer-fill] lines above")
