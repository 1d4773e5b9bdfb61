#!/usr/bin/python3
"""Worn-profile evolution and per-step load behaviour of a 2D wear run (one axial cell).

    /usr/bin/python3 bench/wear/plot_profiles.py RESULT.h5 OUT.png

Reads /wear/step_NNN/{height,s} and the step attributes power_W, toe_deg, shoulder_deg; the area
is the trapezoid rule over the nodes (as wear::profile_area), signed below h = 0.
"""
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

f = h5py.File(sys.argv[1], "r")
steps = sorted(f["/wear"].keys())
fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.2), gridspec_kw={"width_ratios": [2, 1]})
a0 = None
rows = []
for k, name in enumerate(steps):
    g = f["/wear/" + name]
    s = g["s"][()][:, 0] * 100
    h = g["height"][()][:, 0] * 100
    area = float(np.sum(0.5 * (h[1:] + h[:-1]) * np.diff(s)))
    a0 = a0 if a0 is not None else area
    ax.plot(s, h, color=plt.cm.viridis(k / max(1, len(steps) - 1)),
            label=f"after {k} steps: {100 * (1 - area / a0):.1f} % lost")
    if "power_W" in g.attrs:
        rows.append((k + 1, g.attrs["power_W"], g.attrs["toe_deg"], g.attrs["shoulder_deg"]))
ax.axhline(0, color="grey", lw=0.5)
ax.set_xlabel("s (cm, from the leading edge)")
ax.set_ylabel("h (cm, from the valley line)")
ax.legend(fontsize=7)
ax.set_title("lifter profile per wear step")
r = np.array(rows)
bx.plot(r[:, 0], r[:, 1] / 1000, "o-", label="power (kW)")
bx.set_xlabel("wear step (DEM window)")
bx.set_ylabel("power (kW)")
cx = bx.twinx()
cx.plot(r[:, 0], r[:, 2], "s--", color="C1", label="toe (deg)")
cx.plot(r[:, 0], r[:, 3], "^--", color="C2", label="shoulder (deg)")
cx.set_ylabel("toe, shoulder (deg)")
bx.legend(loc="center left", fontsize=7)
cx.legend(loc="center right", fontsize=7)
bx.set_title("load behaviour per step")
fig.tight_layout()
fig.savefig(sys.argv[2], dpi=110)
