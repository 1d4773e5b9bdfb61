#!/usr/bin/env python3
"""The wear life of result files in real time (docs/wear.md §6): one figure per case with the
cumulative volume loss against operating time (left; measured points and curves optional) and the
lifter profile (mean over z) of every step with its service hours (right), and a CSV table of the
steps on stdout.

  wear_life_plot.py OUT.png RESULT.h5[=LABEL] [RESULT.h5[=LABEL] ...]
      [--measured "LABEL:h1,f1;h2,f2"] [--curve "LABEL:EXPR"] [--hours-unit h|min]
      [--profiles CSV] [--time-scale F]

--measured: points (hours, fraction lost); --curve: a Python expression of t (in the plot's time
unit) giving the loss in %, e.g. "-0.0074*t**2+1.24*t"; --profiles: a CSV of s_cm and height
columns in cm (e.g. mesh/matimba/thesis_simulated.csv) drawn dashed beside the profiles of the
first result file."""
import argparse

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read(path):
    with h5py.File(path, "r") as f:
        w = f["/wear"]
        n = int(w.attrs["steps"])
        s = f["/cells/s_nodes"][()]
        t = [float(w.attrs.get("start_service_hours", 0.0))]
        lost = [0.0]
        prof = [w["step_000/height"][()].mean(axis=1)]
        rows = []
        for k in range(n):
            g = w[f"step_{k:03d}"]
            a = g.attrs
            t.append(float(a["service_hours"]))
            lost.append(float(a["volume_lost_fraction"]))
            prof.append(w[f"step_{k + 1:03d}/height"][()].mean(axis=1))
            rows.append((k + 1, float(a["hours"]), t[-1], lost[-1], float(a["max_height_m"]),
                         float(a.get("power_W", np.nan)), float(a.get("toe_deg", np.nan)),
                         float(a.get("shoulder_deg", np.nan)),
                         float(a.get("charge_angle_deg", np.nan))))
        life = float(w.attrs["life_hours"])
        crit = w.attrs["life_criterion"]
        crit = crit.decode() if isinstance(crit, bytes) else str(crit)
    return s, np.array(t), np.array(lost), prof, rows, life, crit


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("results", nargs="+")
    ap.add_argument("--measured", action="append", default=[])
    ap.add_argument("--curve", action="append", default=[])
    ap.add_argument("--hours-unit", default="h", choices=["h", "min"])
    ap.add_argument("--profiles")
    ap.add_argument("--time-scale", type=float, default=1.0,
                    help="multiply the service hours (a calibrating run's trial hours times "
                         "W_trial / W give the law's hours)")
    a = ap.parse_args()
    unit = 60.0 if a.hours_unit == "min" else 1.0
    scale = unit * a.time_scale
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.8))
    print("file,step,hours,service_hours,volume_lost_fraction,max_height_m,power_W,toe_deg,"
          "shoulder_deg,charge_angle_deg")
    for i, spec in enumerate(a.results):
        path, _, label = spec.partition("=")
        s, t, lost, prof, rows, life, crit = read(path)
        label = label or path
        for r in rows:
            r = (r[0], r[1] * a.time_scale, r[2] * a.time_scale) + r[3:]
            print(path + "," + ",".join(f"{x:.6g}" for x in r))
        ax.plot(t * scale, 100 * lost, "o-", label=label + (
            f" (life {life * scale:,.0f} {a.hours_unit})" if np.isfinite(life) else ""))
        if i == 0:
            cm = plt.cm.viridis(np.linspace(0, 1, len(prof)))
            for k, (y, c) in enumerate(zip(prof, cm)):
                bx.plot(100 * s, 100 * y, color=c, label=f"{t[k] * scale:,.0f} {a.hours_unit}")
            bx.set_title(f"{label}: profile per step")
    for m in a.measured:
        label, _, pts = m.partition(":")
        p = np.array([[float(v) for v in q.split(",")] for q in pts.split(";")])
        ax.plot(p[:, 0] * unit, 100 * p[:, 1], "ks", label=label)
    for c in a.curve:
        label, _, expr = c.partition(":")
        lo, hi = ax.get_xlim()
        tt = np.linspace(0, hi, 100)
        ax.plot(tt, eval(expr, {"t": tt, "np": np}), "k--", label=label)
    if a.profiles:
        d = np.genfromtxt(a.profiles, delimiter=",", names=True)
        for name in d.dtype.names[1:]:
            bx.plot(d[d.dtype.names[0]], d[name], "k:", lw=0.8)
        bx.plot([], [], "k:", label="thesis' simulated profiles")
    ax.set_xlabel(f"operating time ({a.hours_unit})")
    ax.set_ylabel("lifter volume lost (%)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    bx.set_xlabel("s (cm)")
    bx.set_ylabel("height (cm)")
    bx.legend(fontsize=7, ncol=2)
    bx.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)


if __name__ == "__main__":
    main()
