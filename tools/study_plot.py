#!/usr/bin/env python3
"""The figures of a study (docs/studies.md), from the tables `millwear study` wrote in DIR and the
stages' results DIR/NAME.h5:

  study_plot.py DIR

  DIR/study_load.png      per stage: power (error bar: power_W_sd, the sd over the recording
                          blocks), toe and shoulder (the range over the lifters, earliest to
                          latest)
  DIR/study_steps.png     per wear step of every stage with [wear], against the service hours:
                          power, toe and shoulder, maximum lifter height (only with wear steps)
  DIR/study_profiles.png  the lifter profile each stage started from (mean over z), and the
                          profile after the last wear step of a stage with [wear] (dashed)

Exit 0 done, 2 bad input (no study.csv in DIR)."""
import csv
import math
import os
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def num(row, key):
    v = row.get(key, "")
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def read_csv(path):
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def first_spread(row, stem):
    """The sd of a number, where the run wrote one (power_W -> power_sd_W, power_W_sd ...)."""
    for k in row:
        if k.startswith(stem + "_") and "_sd" in k and "morrell" not in k:
            v = num(row, k)
            if not math.isnan(v):
                return v
    return math.nan


def load_figure(rows, out):
    names = [r["stage"] for r in rows]
    x = np.arange(len(rows))
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(max(8, 1.6 * len(rows) + 4), 4.2))
    p = np.array([num(r, "power_W") for r in rows])
    sd = np.array([first_spread(r, "power") for r in rows])
    ax1.bar(x, p / 1e3, yerr=np.where(np.isnan(sd), 0, sd) / 1e3, capsize=4, color="tab:blue")
    for xi, pi in zip(x, p):
        if not math.isnan(pi):
            ax1.text(xi, pi / 1e3, f"{pi / 1e3:.2f}", ha="center", va="bottom", fontsize=8)
    ax1.set_xticks(x, names, rotation=30, ha="right")
    ax1.set_ylabel("power (kW)")
    ax1.set_title("power (DEM, drive torque x omega; bar: sd over the blocks)"
                  if not np.all(np.isnan(sd)) else "power (DEM, drive torque x omega)")
    for key, colour in (("toe", "tab:green"), ("shoulder", "tab:red")):
        a = np.array([num(r, f"{key}_deg") for r in rows])
        lo = np.array([num(r, f"{key}_earliest_deg") for r in rows])
        hi = np.array([num(r, f"{key}_latest_deg") for r in rows])
        lo_err = np.where(np.isnan(lo), 0, np.mod(a - lo, 360))
        hi_err = np.where(np.isnan(hi), 0, np.mod(hi - a, 360))
        ax2.errorbar(x, a, yerr=[lo_err, hi_err], fmt="o", capsize=4, color=colour,
                     label=f"{key} (range over the lifters)")
    ax2.set_xticks(x, names, rotation=30, ha="right")
    ax2.set_ylabel("mill angle (deg, 0 = 12 o'clock)")
    ax2.set_title("toe and shoulder")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def steps_figure(steps, out):
    stages = []
    for r in steps:
        if r["stage"] not in stages:
            stages.append(r["stage"])
    panels = [("power_W", "power (kW)", 1e-3), ("toe_deg", "toe (deg)", 1.0),
              ("shoulder_deg", "shoulder (deg)", 1.0), ("max_height_m", "max height (mm)", 1e3)]
    panels = [p for p in panels if any(p[0] in r and r[p[0]] != "" for r in steps)]
    if not panels:
        return False
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 4))
    axes = np.atleast_1d(axes)
    for stage in stages:
        rs = [r for r in steps if r["stage"] == stage]
        # the load of step k is its window's, on the profile at the start of the step; the
        # maximum height is after the step's update
        end = np.array([num(r, "service_hours") for r in rs])
        start = end - np.array([num(r, "hours") for r in rs])
        hours = not np.all(np.isnan(end))
        if not hours:
            start = end = np.array([num(r, "step") for r in rs])
        for ax, (key, label, scale) in zip(axes, panels):
            t = end if key == "max_height_m" else start
            ax.plot(t, np.array([num(r, key) for r in rs]) * scale, "o-", ms=3, label=stage)
            ax.set_ylabel(label)
    for ax, (key, _, _) in zip(axes, panels):
        when = "end" if key == "max_height_m" else "start"
        ax.set_xlabel(f"service hours at the {when} of the step (h)" if hours else "wear step")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return True


def profiles_figure(d, rows, out):
    fig, ax = plt.subplots(figsize=(8, 4))
    drawn = 0
    for r in rows:
        path = os.path.join(d, r["stage"] + ".h5")
        if not os.path.exists(path):
            continue
        with h5py.File(path, "r") as f:
            if "/wear/step_000/height" in f:
                s = f["/wear/step_000/s"][()].mean(axis=1)
                h = f["/wear/step_000/height"][()].mean(axis=1)
                line, = ax.plot(s * 1e3, h * 1e3, label=r["stage"])
                n = int(f["/wear"].attrs["steps"])
                g = f"/wear/step_{n:03d}"
                if g + "/height" in f:
                    ax.plot(f[g + "/s"][()].mean(axis=1) * 1e3,
                            f[g + "/height"][()].mean(axis=1) * 1e3, "--",
                            color=line.get_color(), label=f"{r['stage']} after step {n}")
                drawn += 1
            elif "/cells/height" in f:
                s = f["/cells/s_nodes"][()]
                h = f["/cells/height"][()].mean(axis=1)
                ax.plot(s * 1e3, h * 1e3, label=r["stage"])
                drawn += 1
    if drawn == 0:
        plt.close(fig)
        return False
    ax.set_xlabel("s from the leading edge (mm)")
    ax.set_ylabel("height above the shell (mm)")
    ax.set_title("lifter profiles of the stages (mean over z)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return True


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    d = sys.argv[1]
    rows = read_csv(os.path.join(d, "study.csv"))
    if not rows:
        print(f"study_plot.py: {d}/study.csv: missing or empty (run millwear study first)",
              file=sys.stderr)
        return 2
    rows = [r for r in rows if r.get("result", "") != "missing"]
    wrote = []
    load_figure(rows, os.path.join(d, "study_load.png"))
    wrote.append("study_load.png")
    if steps_figure(read_csv(os.path.join(d, "steps.csv")), os.path.join(d, "study_steps.png")):
        wrote.append("study_steps.png")
    if profiles_figure(d, rows, os.path.join(d, "study_profiles.png")):
        wrote.append("study_profiles.png")
    print("[millwear] study: wrote " + ", ".join(os.path.join(d, w) for w in wrote))
    return 0


if __name__ == "__main__":
    sys.exit(main())
