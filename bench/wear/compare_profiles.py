#!/usr/bin/env python3
"""A wear run's profiles against reference profiles at equal area loss.

Usage: compare_profiles.py RESULT.h5 REFERENCE.csv
REFERENCE.csv: s_cm and height columns in cm, the unworn profile first (e.g.
mesh/matimba/thesis_simulated.csv). For every reference column after the first: its area loss
(trapezoid rule against the first column), the service hours at which the run lost the same
fraction of its volume (linear in hours between steps), and the run's profile there against the
reference: the largest and the root-mean-square height difference (mm) on the reference's s."""
import sys

import h5py
import numpy as np

res, ref = sys.argv[1], sys.argv[2]
d = np.genfromtxt(ref, delimiter=",", names=True)
names = d.dtype.names
s_ref = d[names[0]] / 100
a0 = np.trapz(d[names[1]], d[names[0]])
with h5py.File(res, "r") as f:
    w = f["/wear"]
    n = int(w.attrs["steps"])
    s = f["/cells/s_nodes"][()]
    hours = [float(w.attrs["start_service_hours"])]
    lost = [0.0]
    prof = [w["step_000/height"][()].mean(axis=1)]
    for k in range(n):
        hours.append(float(w[f"step_{k:03d}"].attrs["service_hours"]))
        lost.append(float(w[f"step_{k:03d}"].attrs["volume_lost_fraction"]))
        prof.append(w[f"step_{k + 1:03d}/height"][()].mean(axis=1))
hours, lost = np.array(hours), np.array(lost)
print("reference,area_lost,run_hours_at_that_loss,max_abs_dh_mm,rms_dh_mm")
for c in names[2:]:
    f_ref = 1 - np.trapz(d[c], d[names[0]]) / a0
    if f_ref > lost[-1]:
        print(f"{c},{f_ref:.4f},beyond the run ({100 * lost[-1]:.2f} % lost),,")
        continue
    k = max(np.searchsorted(lost, f_ref) - 1, 0)
    t = (f_ref - lost[k]) / (lost[k + 1] - lost[k])
    y = prof[k] + t * (prof[k + 1] - prof[k])
    y_ref = d[c] / 100
    dh = (np.interp(s_ref, s, y) - y_ref) * 1000
    h = hours[k] + t * (hours[k + 1] - hours[k])
    print(f"{c},{f_ref:.4f},{h:.6g},{np.abs(dh).max():.3g},{np.sqrt(np.mean(dh**2)):.3g}")
