"""Dam break: surge-front position against Martin & Moyce (1952), and the comparison plot."""
from __future__ import annotations

import csv
import math
import os
from pathlib import Path

import numpy as np

from sphdem.liquid.output import read_snapshots

REFERENCE_DIR = Path(__file__).resolve().parents[4] / "studies" / "dam_break" / "reference"


def reference_dir() -> Path:
    """studies/dam_break/reference of the checkout (the experiments, with their citations), or
    $SPHDEM_REFERENCE_DIR."""
    env = os.environ.get("SPHDEM_REFERENCE_DIR")
    for candidate in ([Path(env)] if env else []) + [REFERENCE_DIR]:
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"dam-break reference data not found (looked for {REFERENCE_DIR})")


def load_reference(name: str = "martin-moyce-1952-a2.25in.csv") -> np.ndarray:
    """(k, 2) array of nondimensional (T = t sqrt(2 g / a), Z = front / a)."""
    with open(reference_dir() / name) as f:
        rows = [(float(r["T"]), float(r["Z"])) for r in csv.DictReader(f)]
    return np.array(rows)


def front_history(path, column_width: float, spacing: float, g: float = 9.81) -> np.ndarray:
    """(snapshots, 2) nondimensional (T, Z). The front is the leading particle's centre plus dx/2,
    the edge of the volume it stands for."""
    out = []
    for snap in read_snapshots(path):
        front = snap["position"][:, 0].max() + 0.5 * spacing
        out.append((snap["time"] * math.sqrt(2 * g / column_width), front / column_width))
    return np.array(out)


def compare(history: np.ndarray, reference: np.ndarray, t_max: float | None = None) -> dict:
    """Relative front error |Z_sim - Z_exp| / Z_exp at the reference times the run covers."""
    t_max = history[:, 0].max() if t_max is None else t_max
    ref = reference[(reference[:, 0] <= t_max) & (reference[:, 0] >= history[0, 0])]
    z_sim = np.interp(ref[:, 0], history[:, 0], history[:, 1])
    rel = (z_sim - ref[:, 1]) / ref[:, 1]
    return {"T": ref[:, 0].tolist(), "Z_reference": ref[:, 1].tolist(), "Z_simulated": z_sim.tolist(),
            "relative_error": rel.tolist(), "max_abs_relative_error": float(np.abs(rel).max()) if len(rel) else math.nan}


def plot(histories: dict, out_png, title="Dam break surge front") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.2))
    t_end = max(h[:, 0].max() for h in histories.values())
    for name, marker in (("martin-moyce-1952-a2.25in.csv", "o"), ("martin-moyce-1952-a1.125in.csv", "s")):
        ref = load_reference(name)
        ref = ref[ref[:, 0] <= t_end * 1.05]
        ax.plot(ref[:, 0], ref[:, 1], marker, mfc="none", color="k", label=f"Martin & Moyce 1952, {name.split('-')[-1][:-4]}")
    for label, hist in histories.items():
        ax.plot(hist[:, 0], hist[:, 1], "-", label=label)
    ax.set_xlabel(r"$T = t\,\sqrt{2g/a}$")
    ax.set_ylabel(r"$Z = x_{front}/a$")
    ax.set_xlim(0, t_end * 1.05)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(out_png, dpi=120)
    plt.close(fig)


def report(h5_path, scene: dict, out_png=None) -> dict:
    a = scene["liquid"]["regions"][0]["box"]["hi"][0] - scene["liquid"]["regions"][0]["box"]["lo"][0]
    dx = scene["liquid"]["particle_spacing"]
    g = float(np.linalg.norm(scene["gravity"]))
    hist = front_history(h5_path, a, dx, g)
    result = compare(hist, load_reference())
    if out_png:
        plot({f"sphdem, dx = {dx * 1000:g} mm": hist}, out_png)
        result["plot"] = str(out_png)
    return result
