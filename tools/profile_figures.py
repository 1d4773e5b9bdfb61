#!/usr/bin/python3
"""Draws the figures of the lifter profile operators (docs/geometry.md §4b) from the operator code
itself: it runs `millwear profile` on a case with [[lifters.operators]] set on the command line
and plots the stages it writes.

    /usr/bin/python3 tools/profile_figures.py BUILD/src/apps/millwear docs/figures

Needs python3-numpy and python3-matplotlib.
"""
import os
import subprocess
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
KENDAL = os.path.join(ROOT, "cases", "kendal", "unworn.toml")


def stages(millwear, case, operators):
    """Runs `millwear profile` on the case with the operators (a TOML array); returns
    [(label, s, h)] and the shell radius R."""
    out = tempfile.mkdtemp(prefix="mw_profile_")
    cmd = [millwear, "profile", case, "-o", out, "--set", f"lifters.operators={operators}"]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    result, radius, k = [], None, 0
    while os.path.exists(os.path.join(out, f"stage_{k}.csv")):
        path = os.path.join(out, f"stage_{k}.csv")
        label = ""
        with open(path) as f:
            for line in f:
                if line.startswith("# millwear profile:"):
                    label = line.split(",", 1)[1].strip()
                if "shell radius R =" in line:
                    radius = float(line.split("R =")[1].split()[0])
        rows = [l for l in open(path) if l.strip() and not l.startswith("#")]
        assert rows[0].strip() == "s_m,h_m", rows[0]
        data = np.array([[float(v) for v in l.split(",")] for l in rows[1:]])
        result.append((label, data[:, 0], data[:, 1]))
        k += 1
    return result, radius


def closed(s, h):
    """The profile with its radial flanks down to the shell (where it ends above it)."""
    s = np.concatenate(([s[0]] if h[0] > 0 else [], s, [s[-1]] if h[-1] > 0 else []))
    h = np.concatenate(([0.0] if h[0] > 0 else [], h, [0.0] if h[-1] > 0 else []))
    return s, h


def xy(s, h, radius):
    """The lifter in the mill's cross-section, its leading edge at the top: x along the shell
    backwards (against the rotation), y up towards the axis, in mm from the leading foot."""
    x = (radius - h) * np.sin(s / radius)
    y = radius - (radius - h) * np.cos(s / radius)
    return 1000 * x, 1000 * y


def profile_panel(ax, st, title, case):
    for (label, s, h), style in zip(st, ["-", "--", ":"]):
        cs, ch = closed(s, h)
        name = "as read" if label.startswith("lifters.profile") else label.split(": ", 1)[-1]
        name = name.replace("0.05 m", "50 mm").replace("0.02 m", "20 mm")
        ax.plot(1000 * cs, 1000 * ch, style, lw=1.6, label=name)
    ax.axhline(0, color="0.5", lw=0.8)
    ax.set_xlabel("s from the leading edge [mm] (against the rotation)")
    ax.set_ylabel("h above the shell [mm]")
    ax.set_title(f"{title}\n(the lifter of {os.path.relpath(case, ROOT)})", fontsize=10)
    ax.legend(fontsize=8, loc="upper right")
    ax.set_ylim(-5, None)


def shim_figure(millwear, outdir):
    st, radius = stages(millwear, KENDAL, '[{type = "shim", height = 0.05}]')
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.2))
    profile_panel(a, st, "shim 50 mm: the (s, h) profile the run uses", KENDAL)
    (_, s0, h0), (_, s1, h1) = st
    # the cross-section: the shell, the lifter as read, the tilted lifter on its bar
    th = np.linspace(-0.01, 0.21, 200)
    b.plot(1000 * radius * np.sin(th), 1000 * (radius - radius * np.cos(th)), color="0.5",
           lw=0.8, label="shell")
    x, y = xy(*closed(s0, h0), radius)
    b.plot(x, y, "--", lw=1.2, label="as read")
    x, y = xy(*closed(s1, h1), radius)
    b.plot(x, y, "-", lw=1.6, label="shimmed (the profile above)")
    bx, by = xy(np.array([s1[-1], s1[-1]]), np.array([0.0, h1[-1]]), radius)
    b.fill_betweenx([by[0], by[1]], bx[0] - 20, bx[0], color="0.75", label="50 mm bar")
    b.plot([0], [0], "ko", ms=4)
    b.annotate("pivot: the leading foot", (0, 0), (60, -12), fontsize=8,
               arrowprops=dict(arrowstyle="-", lw=0.6))
    b.set_aspect("equal")
    b.set_ylim(-20, None)
    b.set_xlabel("along the shell [mm]")
    b.set_ylabel("towards the axis [mm]")
    b.set_title("the cross-section: a rigid turn about the leading foot")
    b.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    path = os.path.join(outdir, "operator_shim.png")
    fig.savefig(path, dpi=110)
    return path


def simple_figure(millwear, outdir, case, operators, title, name):
    st, _ = stages(millwear, case, operators)
    fig, ax = plt.subplots(figsize=(6.5, 4))
    profile_panel(ax, st, title, case)
    fig.tight_layout()
    path = os.path.join(outdir, name)
    fig.savefig(path, dpi=110)
    return path


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    millwear, outdir = sys.argv[1], sys.argv[2]
    os.makedirs(outdir, exist_ok=True)
    for p in (shim_figure(millwear, outdir),
              simple_figure(millwear, outdir, KENDAL, '[{type = "raise", height = 0.02}]',
                            "raise 20 mm", "operator_raise.png"),
              simple_figure(millwear, outdir, KENDAL,
                            '[{type = "shim", height = 0.05}, {type = "reverse"}]',
                            "reverse (after a shim): the lifter turned round",
                            "operator_reverse.png")):
        print(p)


if __name__ == "__main__":
    main()
