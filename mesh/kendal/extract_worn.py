#!/usr/bin/env python3
"""Writes the worn-out Kendal lifter of the Kendal study as a lifters.profile CSV (s_mm,h_mm):
the last wear step of the study's life stage (cases/kendal/study.toml),

  extract_worn.py KENDAL_DIR/life.h5 mesh/kendal/worn.csv

/wear/step_NNN/height of the last step, at the first z node (the slice has one axial cell; every
z node holds the same height, checked), s from /wear/step_NNN/s; mm with 6 decimals (1 nm)."""
import sys

import h5py
import numpy as np


def main():
    src, out = sys.argv[1], sys.argv[2]
    with h5py.File(src, "r") as f:
        w = f["/wear"]
        n = int(w.attrs["steps"])
        g = w[f"step_{n:03d}"]
        h, s = g["height"][()], g["s"][()]
        hours = float(w[f"step_{n - 1:03d}"].attrs["service_hours"])
        crit = w.attrs["life_criterion"]
        crit = crit.decode() if isinstance(crit, bytes) else crit
        commit = f["/provenance"].attrs["git_commit"]
        commit = commit.decode() if isinstance(commit, bytes) else commit
    if not (np.array_equal(h[:, 0], h[:, -1]) and np.array_equal(s[:, 0], s[:, -1])):
        sys.exit("extract_worn.py: the heights differ along z: not a one-cell slice")
    with open(out, "w") as o:
        o.write("# Kendal lifter, worn out: the ASSUMED unworn profile (unworn.csv) worn with the\n"
                "# Eskom law by the Kendal study (cases/kendal/study.toml, stage life) to Kendal's\n"
                f"# replacement criterion ({crit}); /wear/step_{n:03d} of its\n"
                f"# life.h5 after {hours:.0f} service hours, millwear git {commit[:7]};\n"
                "# written by mesh/kendal/extract_worn.py\n")
        o.write("s_mm,h_mm\n")
        for si, hi in zip(s[:, 0], h[:, 0]):
            o.write(f"{si * 1e3:.6f},{hi * 1e3:.6f}\n")
    print(f"wrote {out}: {len(h)} nodes, max height {h[:, 0].max() * 1e3:.2f} mm, step {n}, "
          f"{hours:.0f} h")


if __name__ == "__main__":
    main()
