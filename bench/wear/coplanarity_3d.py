#!/usr/bin/python3
"""Inputs and measures of bench/wear/coplanarity_3d.sh (issue 27 item 4).

  coplanarity_3d.py inputs MAP.csv WORK/      heights3d.csv and energy.csv of the real map
  coplanarity_3d.py measure MAP.csv NEW.csv   one line of measures of a profile update

The map is tests/optimise/data/lethabo_full3d_cells.csv: one full-length Lethabo lifter
(5.79 m, 42 x 20 cells) recorded by the DEM. Its flank rows (i = -1, i = 42) are left out: the
comparison is of the top cells, the surface the coplanarity rule acts on. The unworn heights are
mesh/lethabo/unworn.csv at every axial node (z = 0 .. 5.79 m in 20 cells).
"""
import os
import sys

import numpy as np

LENGTH = 5.79  # m, cases/lethabo/full3d.toml mill.length
A_IMPACT, A_ABRASION = 1.0, 0.1  # the Eskom weights of the case


def table(path):
    """A CSV with a header row after its '#' comment lines, as a structured array."""
    with open(path, encoding="utf-8") as fh:
        lines = [ln for ln in fh if not ln.startswith("#")]
    return np.genfromtxt(lines, delimiter=",", names=True)


def read_map(path):
    d = table(path)
    n = int(d["i"].max())  # the trailing flank row is i = n
    m = int(d["j"].max()) + 1
    imp, abr = np.zeros((n, m)), np.zeros((n, m))
    for r in d:
        i, j = int(r["i"]), int(r["j"])
        if 0 <= i < n:
            imp[i, j], abr[i, j] = r["impact_J"], r["abrasion_J"]
    return imp, abr


def inputs(map_csv, work):
    repo = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
    prof = table(os.path.join(repo, "mesh", "lethabo", "unworn.csv"))
    s, h = prof["s_cm"] / 100, prof["h_cm"] / 100
    imp, abr = read_map(map_csv)
    n, m = imp.shape
    assert len(s) == n + 1, (len(s), n)
    z = np.linspace(0, LENGTH, m + 1)
    with open(os.path.join(work, "heights3d.csv"), "w") as o:
        o.write("s,z,y\n")
        for i in range(n + 1):
            for j in range(m + 1):
                o.write(f"{s[i]:.9g},{z[j]:.9g},{h[i]:.9g}\n")
    with open(os.path.join(work, "energy.csv"), "w") as o:
        o.write("i,j,impact,abrasion\n")
        for i in range(n):
            for j in range(m):
                o.write(f"{i},{j},{imp[i, j]:.9g},{abr[i, j]:.9g}\n")


def measure(map_csv, new_csv):
    imp, abr = read_map(map_csv)
    e = A_IMPACT * imp + A_ABRASION * abr
    d = table(new_csv)
    s, z = np.unique(d["s"]), np.unique(d["z"])
    depth = np.zeros((len(s), len(z)))
    for r in d:
        depth[np.searchsorted(s, r["s"]), np.searchsorted(z, r["z"])] = r["y_old"] - r["y_new"]
    m = len(z) - 1
    third = slice(m // 3, 2 * m // 3 + 1)
    # the axial shape: the mean depth of each node column over the middle third's
    col = depth.mean(axis=0)
    mid = col[third].mean()
    ecol = e.sum(axis=0)
    emid = ecol[m // 3:2 * m // 3].mean()
    # the part of the depth no separable field a_i + b_j holds (0 with enforced coplanarity)
    sep = depth.mean(axis=1, keepdims=True) + depth.mean(axis=0, keepdims=True) - depth.mean()
    nonsep = np.abs(depth - sep).max()
    rough = np.abs(np.diff(depth, 2, axis=1)).max()
    # the odd-even mode along z: the largest second difference of the interior column means over the
    # mean depth (V' of a cell weighs its corners 1, 2, 1, 2, so b_j + b_{j+1} is all a
    # separable update's volumes see; only the axial smoothing holds b_j - b_{j+1})
    zigzag = np.abs(np.diff(col[2:-2], 2)).max() / depth.mean()  # interior: not the end drop
    print(f"{1e3 * depth.max():.4g},{1e3 * depth.mean():.4g},{col[0] / mid:.4g},"
          f"{col[-1] / mid:.4g},{ecol[0] / emid:.4g},{ecol[-1] / emid:.4g},{1e3 * nonsep:.4g},"
          f"{1e3 * rough:.4g},{zigzag:.4g}")


if __name__ == "__main__":
    if sys.argv[1] == "inputs":
        inputs(sys.argv[2], sys.argv[3])
    else:
        measure(sys.argv[2], sys.argv[3])
