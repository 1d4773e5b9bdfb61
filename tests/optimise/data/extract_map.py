#!/usr/bin/python3
"""Writes the cell energy map of a millwear result (mean over the lifters, top cells from /cells,
flanks per axial cell summed from /facets) as the CSV that test_worn_lifter.cpp reads.

    /usr/bin/python3 extract_map.py RESULT.h5 lethabo_full3d_cells.csv
"""
import sys

import h5py
import numpy as np

src, out = sys.argv[1], sys.argv[2]
with h5py.File(src, "r") as f:
    imp = f["/cells/impact_energy"][...]
    abr = f["/cells/abrasion_energy"][...]
    cell = f["/facets/cell"][...]
    lifter = f["/facets/lifter"][...]
    fi = f["/facets/impact_energy"][...]
    fa = f["/facets/abrasion_energy"][...]
n, m = imp.shape
nl = int(lifter.max()) + 1
flank_i, flank_a = np.zeros((2, m)), np.zeros((2, m))
for q in range(len(cell)):
    i, j = cell[q]
    if lifter[q] >= 0 and (i < 0 or i >= n):
        k = 0 if i < 0 else 1
        flank_i[k, j] += fi[q] / nl
        flank_a[k, j] += fa[q] / nl
with open(out, "w") as o:
    o.write("# Energy map of one Lethabo lifter [J], mean over the 30 lifters: cases/lethabo/full3d.toml\n")
    o.write("# (183,684 balls, 5.79 m, 42 x 20 wear cells) run without its [wear] table (the same DEM\n")
    o.write("# window as the first wear step) with --set run.settle_revolutions=0.5 --set\n")
    o.write("# run.record_revolutions=0.5 on 2 ranks, binary of 7f2f764, 2026-12-25; written by\n")
    o.write("# extract_map.py. i = -1: the leading flank of axial cell j; i = 42: the trailing flank.\n")
    o.write("i,j,impact_J,abrasion_J\n")
    for j in range(m):
        o.write(f"-1,{j},{flank_i[0, j]:.6e},{flank_a[0, j]:.6e}\n")
    for i in range(n):
        for j in range(m):
            o.write(f"{i},{j},{imp[i, j]:.6e},{abr[i, j]:.6e}\n")
    for j in range(m):
        o.write(f"{n},{j},{flank_i[1, j]:.6e},{flank_a[1, j]:.6e}\n")
print(f"{n} x {m} cells, {nl} lifters, {int((imp + abr == 0).sum())} cells without energy; "
      f"top impact {imp.sum():.6g} J, abrasion {abr.sum():.6g} J; "
      f"flanks impact {flank_i.sum():.6g} J, abrasion {flank_a.sum():.6g} J")
