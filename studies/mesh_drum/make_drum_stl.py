"""Writes drum.stl beside this file: the closed drum of drum.in (radius 0.1 m, 0.06 m long, axis z from
z = 0, four lifters: triangular bumps 15 mm high), as a LIGGGHTS user would bring it from a CAD tool.
Run it again only to change the drum: the file is committed."""
import math
from pathlib import Path

RADIUS, LENGTH, SEGMENTS, LIFTERS, LIFTER_HEIGHT = 0.1, 0.06, 64, 4, 0.015


def profile():
    """(x, y) of the drum's cross-section, counter-clockwise: a circle with every (SEGMENTS / LIFTERS)-th
    vertex pulled in by LIFTER_HEIGHT (star-shaped about the axis, so the end caps are fans)."""
    out = []
    for k in range(SEGMENTS):
        phi = 2 * math.pi * k / SEGMENTS
        r = RADIUS - (LIFTER_HEIGHT if k % (SEGMENTS // LIFTERS) == 0 else 0.0)
        out.append((r * math.cos(phi), r * math.sin(phi)))
    return out


def triangles():
    ring = profile()
    n = len(ring)
    bottom = [(x, y, 0.0) for x, y in ring]
    top = [(x, y, LENGTH) for x, y in ring]
    out = []
    for k in range(n):
        j = (k + 1) % n
        out += [(bottom[k], top[j], bottom[j]), (bottom[k], top[k], top[j])]  # side, facing the axis
        out += [((0.0, 0.0, 0.0), bottom[k], bottom[j]), ((0.0, 0.0, LENGTH), top[j], top[k])]  # caps, inwards
    return out


def main():
    from sphdem.scene.mesh_file import write_ascii_stl
    write_ascii_stl(Path(__file__).parent / "drum.stl", triangles(), "drum")


if __name__ == "__main__":
    main()
