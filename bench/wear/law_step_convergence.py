#!/usr/bin/env python3
"""Adaptive wear steps: the profile and the life as wear.max_depth_per_step shrinks.

Usage: law_step_convergence.py RESULT.h5 [RESULT.h5 ...]  (runs of one case with different
wear.max_depth_per_step, finest last). For each run: its steps, its life (/wear life_hours) and
the largest and the root-mean-square height difference from the finest run of the profile at the finest run's life,
interpolated linearly in service hours between the run's steps (docs/wear.md §6)."""
import sys

import h5py
import numpy as np


def profiles(path):
    with h5py.File(path, "r") as f:
        w = f["/wear"]
        n = int(w.attrs["steps"])
        hours = [float(w.attrs["start_service_hours"])]
        heights = [w["step_000/height"][()][:, 0]]
        for k in range(n):
            g = w[f"step_{k:03d}"]
            hours.append(float(g.attrs["service_hours"]))
            heights.append(w[f"step_{k + 1:03d}/height"][()][:, 0])
        return n, float(w.attrs["life_hours"]), np.array(hours), np.array(heights)


def at(hours, heights, t):
    k = min(max(np.searchsorted(hours, t) - 1, 0), len(hours) - 2)
    f = (t - hours[k]) / (hours[k + 1] - hours[k])
    return heights[k] + f * (heights[k + 1] - heights[k])


runs = [(p, *profiles(p)) for p in sys.argv[1:]]
_, _, life_ref, h_ref, y_ref = runs[-1]
ref = at(h_ref, y_ref, life_ref)
print("file,steps,life_h,max_abs_dh_mm,rms_dh_mm")
for p, n, life, hours, heights in runs:
    dh = (at(hours, heights, life_ref) - ref) * 1000
    print(f"{p},{n},{life:.6g},{np.abs(dh).max():.4g},{np.sqrt(np.mean(dh**2)):.4g}")
