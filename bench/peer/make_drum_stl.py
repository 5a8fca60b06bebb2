#!/usr/bin/python3
"""Generate the drum of the half-length Kotake mill (science.md §5) as an ASCII STL.

Cylinder of inner diameter D (default 144 mm) and length L (default 64.5 mm) along +x,
from x = 0 to x = L, axis through y = z = 0, closed by two flat end caps.

Triangulation (chosen so LIGGGHTS' mesh checks pass with `curvature 10`):
  - shell: N segments round (default 48: 7.5 deg between neighbouring faces), K rings along
    the axis (default 4), two triangles per quad (smallest angle about 30 deg);
  - each cap: a fan of N/2 triangles to an inner polygon at 0.6 R, then a ring of 3N/2
    triangles to the N shell vertices (smallest angle about 15 deg, so no sliver triangles).
Normals point into the drum (towards the particles).  Units: metres.

Usage: make_drum_stl.py [--diameter 0.144] [--length 0.0645] [--segments 48]
                        [--rings 4] [-o drum.stl]
"""
import argparse
import math
import sys


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def unit(a):
    n = math.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)
    return (a[0] / n, a[1] / n, a[2] / n)


def tri(out, a, b, c, inward):
    """Append triangle (a, b, c), reordered so its normal has positive dot with `inward`."""
    n = cross(sub(b, a), sub(c, a))
    if n[0] * inward[0] + n[1] * inward[1] + n[2] * inward[2] < 0.0:
        b, c = c, b
        n = cross(sub(b, a), sub(c, a))
    out.append((unit(n), a, b, c))


def drum(diameter, length, nseg, nring):
    if nseg < 8 or nseg % 2:
        raise ValueError("--segments must be even and >= 8")
    R = 0.5 * diameter
    ang = [2.0 * math.pi * i / nseg for i in range(nseg)]
    tris = []
    # Shell.
    for k in range(nring):
        x0 = length * k / nring
        x1 = length * (k + 1) / nring
        for i in range(nseg):
            j = (i + 1) % nseg
            p00 = (x0, R * math.cos(ang[i]), R * math.sin(ang[i]))
            p01 = (x0, R * math.cos(ang[j]), R * math.sin(ang[j]))
            p10 = (x1, R * math.cos(ang[i]), R * math.sin(ang[i]))
            p11 = (x1, R * math.cos(ang[j]), R * math.sin(ang[j]))
            amid = 0.5 * (ang[i] + ang[j]) + (math.pi if j == 0 else 0.0)
            inward = (0.0, -math.cos(amid), -math.sin(amid))
            tri(tris, p00, p01, p11, inward)
            tri(tris, p00, p11, p10, inward)
    # End caps.
    r1 = 0.6 * R
    nin = nseg // 2
    for x, inward in ((0.0, (1.0, 0.0, 0.0)), (length, (-1.0, 0.0, 0.0))):
        c = (x, 0.0, 0.0)
        inner = [(x, r1 * math.cos(2 * math.pi * m / nin), r1 * math.sin(2 * math.pi * m / nin))
                 for m in range(nin)]
        outer = [(x, R * math.cos(a), R * math.sin(a)) for a in ang]
        for m in range(nin):
            tri(tris, c, inner[m], inner[(m + 1) % nin], inward)
            o0, o1, o2 = outer[2 * m], outer[2 * m + 1], outer[(2 * m + 2) % nseg]
            tri(tris, inner[m], o0, o1, inward)
            tri(tris, inner[m], o1, o2, inward)
            tri(tris, inner[m], o2, inner[(m + 1) % nin], inward)
    return tris


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--diameter", type=float, default=0.144, help="inner diameter, m")
    ap.add_argument("--length", type=float, default=0.0645, help="inner length, m")
    ap.add_argument("--segments", type=int, default=48, help="segments round the shell (even)")
    ap.add_argument("--rings", type=int, default=4, help="rings along the axis")
    ap.add_argument("-o", "--output", default="-", help="output file (default stdout)")
    a = ap.parse_args()
    tris = drum(a.diameter, a.length, a.segments, a.rings)
    lines = ["solid drum"]
    for n, p, q, r in tris:
        lines.append("  facet normal %.9e %.9e %.9e" % n)
        lines.append("    outer loop")
        for v in (p, q, r):
            lines.append("      vertex %.9e %.9e %.9e" % v)
        lines.append("    endloop")
        lines.append("  endfacet")
    lines.append("endsolid drum")
    text = "\n".join(lines) + "\n"
    if a.output == "-":
        sys.stdout.write(text)
    else:
        with open(a.output, "w") as f:
            f.write(text)
        print("%s: %d triangles, D = %g m, L = %g m" % (a.output, len(tris), a.diameter, a.length),
              file=sys.stderr)


if __name__ == "__main__":
    main()
