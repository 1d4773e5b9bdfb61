#!/usr/bin/python3
"""Write the Moys-mill liner (shell, two end walls, N rectangular lifters) as one ASCII STL for
LIGGGHTS' `fix mesh/surface`, in millwear's frames (include/millwear/liner/mill.hpp):

  mill angle theta = atan2(-x, y) (0 at the top, growing anticlockwise seen from +z);
  lifter k's leading edge at theta_k = theta0 + k 2 pi / N; a lifter node (s, h, z) sits at mill
  angle theta_k - s / R and radius R - h, so a `rectangle` lifter (width w, height h) is the
  annular sector between radii R - h and R and angles [theta_k - w / R, theta_k].

The shell (millwear: exact cylinder) is an inscribed polygon of `--shell-segments` sides (the
sagitta R (1 - cos(pi / n)) is printed); facets are subdivided to about `--edge` metres so that
LIGGGHTS' mesh neighbour bins stay ball-sized.

usage: make_mesh.py --radius 0.275 --length 0.023 --lifters 12 --width 0.022 --height 0.022 \
                    --segments 22 -o mill.stl
"""
import argparse
import math
import sys


def pt(theta, r, z):
    return (-r * math.sin(theta), r * math.cos(theta), z)


def quad(tris, a, b, c, d):
    """Two triangles of the quad a-b-c-d (in order)."""
    tris.append((a, b, c))
    tris.append((a, c, d))


def strip(tris, p0, p1, nz, length):
    """Quads between the 2D edge (p0 -> p1, each (theta, r)) extruded over z in nz pieces."""
    for k in range(nz):
        z0, z1 = length * k / nz, length * (k + 1) / nz
        quad(tris, pt(p0[0], p0[1], z0), pt(p1[0], p1[1], z0), pt(p1[0], p1[1], z1),
             pt(p0[0], p0[1], z1))


def disc(tris, radius, z, edge):
    """Disc of `radius` at height z from rings of about `edge` spacing, stitched by angle."""
    n_rings = max(1, math.ceil(radius / edge))
    rings = [[(0.0, 0.0)]]
    for i in range(1, n_rings + 1):
        r = radius * i / n_rings
        n = max(6, math.ceil(2 * math.pi * r / edge))
        rings.append([(2 * math.pi * j / n, r) for j in range(n)])
    for inner, outer in zip(rings[:-1], rings[1:]):
        if len(inner) == 1:
            c = pt(0.0, 0.0, z)
            for j in range(len(outer)):
                a, b = outer[j], outer[(j + 1) % len(outer)]
                tris.append((c, pt(a[0], a[1], z), pt(b[0], b[1], z)))
            continue
        i = j = 0
        ni, no = len(inner), len(outer)
        while i < ni or j < no:
            ai1 = inner[(i + 1) % ni][0] + (2 * math.pi if i + 1 >= ni else 0)
            ao1 = outer[(j + 1) % no][0] + (2 * math.pi if j + 1 >= no else 0)
            p_i, p_o = inner[i % ni], outer[j % no]
            if j < no and (i >= ni or ao1 <= ai1):
                q = outer[(j + 1) % no]
                tris.append((pt(p_i[0], p_i[1], z), pt(p_o[0], p_o[1], z), pt(q[0], q[1], z)))
                j += 1
            else:
                q = inner[(i + 1) % ni]
                tris.append((pt(p_i[0], p_i[1], z), pt(p_o[0], p_o[1], z), pt(q[0], q[1], z)))
                i += 1


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--radius", type=float, required=True)
    ap.add_argument("--length", type=float, required=True)
    ap.add_argument("--lifters", type=int, default=12)
    ap.add_argument("--width", type=float, default=0.022)
    ap.add_argument("--height", type=float, default=0.022)
    ap.add_argument("--segments", type=int, default=22)
    ap.add_argument("--theta0-deg", type=float, default=0.0)
    ap.add_argument("--shell-segments", type=int, default=720)
    ap.add_argument("--edge", type=float, default=0.008)
    ap.add_argument("-o", "--output", required=True)
    a = ap.parse_args()
    R, L = a.radius, a.length
    if not (R > 0 and L > 0 and a.height < R and a.lifters >= 0):
        sys.exit("make_mesh.py: need radius > 0, length > 0, height < radius, lifters >= 0")
    nz = max(1, math.ceil(L / a.edge))
    tris = []
    # shell: inscribed polygon
    n = a.shell_segments
    for j in range(n):
        strip(tris, (2 * math.pi * j / n, R), (2 * math.pi * (j + 1) / n, R), nz, L)
    # end walls
    disc(tris, R, 0.0, a.edge)
    disc(tris, R, L, a.edge)
    # lifters: leading flank, top arc, trailing flank
    pitch = 2 * math.pi / max(1, a.lifters)
    nh = max(1, math.ceil(a.height / a.edge))
    for k in range(a.lifters):
        tk = math.radians(a.theta0_deg) + k * pitch
        tt = tk - a.width / R
        for q in range(nh):
            r0, r1 = R - a.height * q / nh, R - a.height * (q + 1) / nh
            strip(tris, (tk, r0), (tk, r1), nz, L)
            strip(tris, (tt, r1), (tt, r0), nz, L)
        for q in range(a.segments):
            t0 = tk - (a.width / R) * q / a.segments
            t1 = tk - (a.width / R) * (q + 1) / a.segments
            strip(tris, (t0, R - a.height), (t1, R - a.height), nz, L)
    with open(a.output, "w") as f:
        f.write("solid mill\n")
        for t in tris:
            f.write(" facet normal 0 0 0\n  outer loop\n")
            for v in t:
                f.write("   vertex %.9e %.9e %.9e\n" % v)
            f.write("  endloop\n endfacet\n")
        f.write("endsolid mill\n")
    print("make_mesh.py: %d triangles, shell sagitta %.3g m -> %s"
          % (len(tris), R * (1 - math.cos(math.pi / n)), a.output))


if __name__ == "__main__":
    main()
