"""The drum of drum.in seen along its axis at the last snapshot: the liquid coloured by speed, the tracked
spheres, and the drum's profile turned as LIGGGHTS turned it (2 rad/s, period pi s).

    /usr/bin/python3 studies/mesh_drum/plot.py out/mesh_drum.h5 [--png docs/liggghts_mesh_drum.png]"""
import argparse
import math

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from make_drum_stl import profile  # noqa: E402

OMEGA = 2 * math.pi / 3.14159265358979  # drum.in's move/mesh period [rad/s]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("result")
    ap.add_argument("--png", default=None)
    args = ap.parse_args()
    with h5py.File(args.result, "r") as f:
        snaps = f["snapshots"]
        last = snaps[sorted(snaps, key=lambda k: snaps[k].attrs["time"])[-1]]
        t, x, v = float(last.attrs["time"]), last["position"][()], last["velocity"][()]
        times = f["coupled/time"][()]
        k = int(np.argmin(abs(times - t)))
        spheres = f["coupled/sphere_position"][k]
    fig, ax = plt.subplots(figsize=(5.5, 5))
    sc = ax.scatter(x[:, 0], x[:, 1], c=np.linalg.norm(v, axis=1), s=4, cmap="viridis")
    fig.colorbar(sc, ax=ax, label="liquid speed [m/s]")
    ax.scatter(spheres[:, 0], spheres[:, 1], s=40, facecolors="none", edgecolors="tab:red", label="tracked spheres")
    ring = np.array(profile() + profile()[:1])
    c, s = math.cos(OMEGA * t), math.sin(OMEGA * t)
    turned = ring @ np.array([[c, s], [-s, c]])
    ax.plot(turned[:, 0], turned[:, 1], "k-", lw=1.2, label="drum (LIGGGHTS mesh) at t")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"studies/mesh_drum at t = {t:.2f} s (seen along z)")
    ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    out = args.png or args.result.rsplit(".", 1)[0] + ".png"
    fig.savefig(out, dpi=90)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
