#!/usr/bin/env python3
"""Run-to-run spread of a wear life over seeds (issue 25 item 4): the life, the first window's
power, toe and shoulder, their means over the steps, and the profile at the mean life.

Usage: seed_spread.py RESULT.h5[=F] [RESULT.h5[=F] ...]   (the same case with different
charge.seed; =F multiplies a run's hours, e.g. a calibrating run's trial hours by W_trial / W)
The profile at time t is interpolated linearly in service hours between a run's steps; its spread
is the rms over the nodes of the standard deviation over the runs."""
import sys

import h5py
import numpy as np


def read(spec):
    path, _, fac = spec.partition("=")
    fac = float(fac) if fac else 1.0
    with h5py.File(path, "r") as f:
        w = f["/wear"]
        n = int(w.attrs["steps"])
        g = [w[f"step_{k:03d}"].attrs for k in range(n)]
        t = np.array([float(w.attrs["start_service_hours"])] + [float(a["service_hours"]) for a in g])
        y = np.array([w[f"step_{k:03d}/height"][()][:, 0] for k in range(n + 1)])
        load = np.array([[float(a["power_W"]), float(a["toe_deg"]), float(a["shoulder_deg"])]
                         for a in g])
        return float(w.attrs["life_hours"]) * fac, n, t * fac, y, load


def at(t, y, x):
    k = min(max(np.searchsorted(t, x) - 1, 0), len(t) - 2)
    return y[k] + (x - t[k]) / (t[k + 1] - t[k]) * (y[k + 1] - y[k])


runs = [read(p) for p in sys.argv[1:]]
life = np.array([r[0] for r in runs])
print("file,steps,life_h,power0_W,toe0_deg,shoulder0_deg,power_mean_W,toe_mean_deg,shoulder_mean_deg")
for p, (lf, n, t, y, load) in zip(sys.argv[1:], runs):
    m = load.mean(axis=0)
    print(f"{p},{n},{lf:.6g},{load[0, 0]:.5g},{load[0, 1]:.4g},{load[0, 2]:.4g},{m[0]:.5g},{m[1]:.4g},{m[2]:.4g}")


def spread(v):
    v = np.asarray(v, float)
    return f"mean {v.mean():.6g}, sd {v.std(ddof=1):.3g} ({100 * v.std(ddof=1) / abs(v.mean()):.2f} %), range {v.min():.6g}-{v.max():.6g}"


print("life_h:", spread(life))
for j, name in enumerate(["power0_W", "toe0_deg", "shoulder0_deg"]):
    print(f"{name}:", spread([r[4][0, j] for r in runs]))
for j, name in enumerate(["power_mean_W", "toe_mean_deg", "shoulder_mean_deg"]):
    print(f"{name}:", spread([r[4][:, j].mean() for r in runs]))
tl = life.mean()
prof = np.array([at(r[2], r[3], tl) for r in runs])
print(f"profile at {tl:.6g} h: rms over nodes of the sd over runs {1000 * np.sqrt((prof.std(axis=0, ddof=1) ** 2).mean()):.3g} mm, "
      f"largest {1000 * prof.std(axis=0, ddof=1).max():.3g} mm")
