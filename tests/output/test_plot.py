#!/usr/bin/python3
"""Test of tools/millwear_plot.py: writes synthetic result files with h5py, runs the tool and
fails if a PNG that the datasets call for is missing, empty, not a PNG or blank, if one is drawn
that the file does not call for, or if a panel of a picture holds no data (NaN everywhere, as the
NaN-unaware means gave for a short record). The 3D figures (axial_*.png) on a synthetic 3D wear
result with and without a slice, and never for a slice or a file without wear steps. Then the same on each RESULT.h5 given (short runs of
real cases, written by the ctest fixture), which must call for every picture listed after it.

usage: test_plot.py TOOL WORK_DIR [RESULT.h5=PICTURE,PICTURE...] ...
"""
import importlib.util
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np
from matplotlib import image

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import synthetic_3d  # noqa: E402

ALL = ["pdp.png", "lifter_forces.png", "cell_energy.png", "spectra.png", "profiles.png",
       "timeseries.png", "balls.png"]
# the 3D figures of a wear result with more than one axial cell; axial_energy.png needs the
# steps' energies
AXIAL = ["axial_loss_map.png", "axial_section_loss.png", "axial_energy.png",
         "axial_middle_profile.png", "axial_end_effects.png"]
# full_file: 2 axial cells and 3 profiles but no energies per step
FULL = ALL + [a for a in AXIAL if a != "axial_energy.png"]


def dset(f, path, data, units):
    d = f.create_dataset(path, data=data)
    d.attrs["units"] = np.bytes_(units)  # fixed-length, as millwear writes it
    return d


def full_file(path):
    rng = np.random.default_rng(3)
    with h5py.File(path, "w") as f:
        # position density: a kidney-shaped charge in the lower right of a 0.55 m mill
        xe = np.linspace(-0.275, 0.275, 56)
        ye = np.linspace(-0.275, 0.275, 56)
        xc, yc = np.meshgrid(0.5 * (xe[1:] + xe[:-1]), 0.5 * (ye[1:] + ye[:-1]), indexing="ij")
        r = np.hypot(xc, yc)
        blob = np.exp(-((xc - 0.08) ** 2 + (yc + 0.12) ** 2) / 0.006) * 1e4
        counts = np.where(r < 0.27, rng.poisson(blob + 0.5 * (r > 0.2) * (yc > 0) * 20), 0)
        dset(f, "/pdp/counts", counts.astype(np.int64), "")
        dset(f, "/pdp/x_edges", xe, "m")
        dset(f, "/pdp/y_edges", ye, "m")
        # lifter forces: contact between toe ~130 and shoulder ~305 deg, 12 lifters
        ang = np.arange(360) + 0.5
        base = np.where((ang > 130) & (ang < 305), 40 * np.sin(np.radians(ang - 130) * 180 / 175), 0)
        fn = base[None, :] * (1 + 0.1 * rng.standard_normal((12, 360)))
        dset(f, "/lifters/angle_deg", ang, "deg")
        dset(f, "/lifters/force_normal", fn, "N")
        dset(f, "/lifters/force_tangential", 0.3 * fn, "N")
        dset(f, "/lifters/toe_deg", 130 + rng.uniform(-3, 3, 12), "deg")
        dset(f, "/lifters/shoulder_deg", 305 + rng.uniform(-4, 4, 12), "deg")
        # cells: 19 around a square 22 mm lifter, 2 along z
        s = np.concatenate([np.linspace(0, 0.022, 7), np.linspace(0.022, 0.044, 8)[1:],
                            np.linspace(0.044, 0.066, 7)[1:]])
        n = len(s) - 1
        dset(f, "/cells/s_nodes", s, "m")
        dset(f, "/cells/z_nodes", np.array([0, 0.0115, 0.023]), "m")
        e = np.exp(-((0.5 * (s[1:] + s[:-1]) - 0.01) / 0.01) ** 2)[:, None] * np.array([[1.0, 0.8]])
        dset(f, "/cells/impact_energy", e, "J")
        dset(f, "/cells/abrasion_energy", 0.2 * e[::-1], "J")
        # spectra: log-normal collision energies
        edges = np.logspace(-9, 0, 28)
        dset(f, "/spectra/edges", edges, "J")
        dset(f, "/spectra/ball_ball", np.histogram(rng.lognormal(-12, 2.5, 20000), edges)[0], "")
        dset(f, "/spectra/ball_wall", np.histogram(rng.lognormal(-10, 2.0, 5000), edges)[0], "")
        # wear: three profiles, the leading edge rounding off
        for k in range(3):
            h = np.where(s <= 0.044, 0.022, 0.0) - 0.004 * k * np.exp(-s / 0.01)
            dset(f, f"/wear/step_{k:03d}/height", np.repeat(np.clip(h, 0, None)[:, None], 3, 1), "m")
        # timeseries
        t = np.linspace(0, 2, 400)
        dset(f, "/timeseries/time", t, "s")
        dset(f, "/timeseries/torque", 50 + 5 * np.sin(40 * t), "N m")
        dset(f, "/timeseries/power", 180 + 18 * np.sin(40 * t), "W")
        dset(f, "/timeseries/kinetic_energy", 3 + 0.2 * np.cos(40 * t), "J")
        # ball wear per size class: energy per ball ~ d^3.5
        d = np.array([0.04, 0.03, 0.02, 0.01])
        dset(f, "/balls/diameter", d, "m")
        dset(f, "/balls/count", np.array([10.0, 10, 10, 10]), "balls")
        for kind, e in (("impact", 2e3 * d ** 3.5), ("abrasion", 5e2 * d ** 3.2)):
            dset(f, f"/balls/{kind}_energy_per_ball", e, "J")
            dset(f, f"/balls/{kind}_energy_per_volume", e / (np.pi * d ** 3 / 6), "J/m^3")
        f["/balls"].attrs["impact_per_volume_exponent"] = 0.5
        f["/balls"].attrs["abrasion_per_volume_exponent"] = 0.2
        f.create_group("/summary").attrs["power_W"] = 180.0


def features_file(path):
    """What the pictures must show, beyond having data: events below the spectra's lowest edge,
    energy per unit area with the faces, heights below 0, a power mean over the record only."""
    rng = np.random.default_rng(7)
    with h5py.File(path, "w") as f:
        edges = np.logspace(-6, 0, 13)
        dset(f, "/spectra/edges", edges, "J")
        d = dset(f, "/spectra/ball_ball", np.histogram(rng.lognormal(-5, 1.5, 2000), edges)[0], "")
        d.attrs["underflow"] = 700
        d.attrs["overflow"] = 0
        s = np.linspace(0, 0.1, 11)
        dset(f, "/cells/s_nodes", s, "m")
        dset(f, "/cells/impact_energy", np.full((10, 1), 2.0), "J")
        dset(f, "/cells/abrasion_energy", np.full((10, 1), 1.0), "J")
        dset(f, "/cells/area", np.full((10, 1), 0.01), "m^2")  # 200 and 100 J/m^2
        # facets: 10 top cells and the two faces of one lifter
        cell = np.array([[i, 0] for i in range(10)] + [[-1, 0], [10, 0]])
        dset(f, "/facets/cell", cell, "")
        dset(f, "/facets/lifter", np.zeros(12, dtype=np.int64), "")
        dset(f, "/facets/area", np.r_[np.full(10, 0.01), 0.002, 0.002], "m^2")
        dset(f, "/facets/impact_energy", np.r_[np.full(10, 2.0), 3.0, 0.0], "J")  # 1500 J/m^2
        dset(f, "/facets/abrasion_energy", np.r_[np.full(10, 1.0), 0.0, 0.2], "J")
        for k, drop in enumerate((0.0, 0.03)):
            h = np.full((11, 2), 0.02) - drop * np.exp(-s / 0.03)[:, None]
            dset(f, f"/wear/step_{k:03d}/height", h, "m")  # the second reaches -0.01 m
        t = np.linspace(0, 1, 101)
        rec = (t > 0.5).astype(np.int64)
        dset(f, "/timeseries/time", t, "s")
        dset(f, "/timeseries/power", np.where(rec > 0, 100.0, 10.0), "W")
        dset(f, "/timeseries/recording", rec, "")
        g = f.create_group("/summary")
        g.attrs["power_W"] = 100.0
        g.attrs["power_morrell_W"] = 90.0


def check_features(mod, work):
    errors = []
    h5 = os.path.join(work, "features.h5")
    features_file(h5)
    plt = mod.plt
    plt.close("all")
    close = plt.close
    plt.close = lambda *a, **k: None
    try:
        import contextlib
        import io
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            mod.main([h5, os.path.join(work, "features")])
        names = [os.path.basename(m) for m in buf.getvalue().split()]
    finally:
        plt.close = close
    figs = dict(zip(names, (plt.figure(n) for n in plt.get_fignums())))
    sp = figs.get("spectra.png")
    if sp is None or not any(p.get_x() < 1e-6 and p.get_height() > 0.2
                             for p in sp.axes[0].patches if hasattr(p, "get_x")):
        errors.append("spectra.png: no underflow bar for the 700 of 2700 events below 1e-6 J")
    ce = figs.get("cell_energy.png")
    if ce is None or "m²" not in ce.axes[0].get_ylabel() and "m^2" not in ce.axes[0].get_ylabel():
        errors.append("cell_energy.png: not per unit area")
    elif not any(abs(p.get_height() - 1500) < 1e-6 for p in ce.axes[0].patches
                 if hasattr(p, "get_x") and not hasattr(p, "get_data")):
        errors.append("cell_energy.png: no leading face bar of 1500 J/m^2")
    else:
        top = [p for p in ce.axes[0].patches if hasattr(p, "get_data")]
        if not top or not np.allclose(np.asarray(top[0].get_data().values), 200.0):
            errors.append("cell_energy.png: the top surface is not 200 J/m^2")
    pr = figs.get("profiles.png")
    if pr is None or pr.axes[0].get_ylim()[0] > -0.0099:
        errors.append("profiles.png: heights below 0 are cut off")
    ts = figs.get("timeseries.png")
    labels = [t.get_text() for ax in (ts.axes if ts else []) for t in
              (ax.get_legend().get_texts() if ax.get_legend() else [])]
    if not any("100 W" in x and "record" in x for x in labels):
        errors.append(f"timeseries.png: no mean of 100 W over the record ({labels})")
    if not any("Morrell" in x and "90" in x for x in labels):
        errors.append(f"timeseries.png: no Morrell power ({labels})")
    plt.close("all")
    return errors


def check_png(path):
    if not os.path.isfile(path):
        return f"{path} missing"
    if os.path.getsize(path) == 0:
        return f"{path} empty"
    with open(path, "rb") as fh:
        if fh.read(8) != b"\x89PNG\r\n\x1a\n":
            return f"{path} is not a PNG"
    img = image.imread(path)
    if img.size == 0 or float(np.std(img)) < 1e-3:
        return f"{path} is blank"
    return None


def run(tool, h5, out):
    return subprocess.run([sys.executable, tool, h5, out], capture_output=True, text=True)


def load_tool(tool):
    spec = importlib.util.spec_from_file_location("millwear_plot", tool)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def data_points(ax):
    """Finite data values drawn in a panel: points of lines, vertices of collections (filled
    bands, contours), values of step patches and bars, pixels of images. Reference lines and
    bands (gid "ref": toe, shoulder, means, thresholds) are not data."""
    n = 0
    for ln in ax.get_lines():
        if ln.get_gid() != "ref":
            xy = np.asarray(ln.get_xydata(), dtype=float)
            n += int(np.isfinite(xy).all(axis=1).sum()) if xy.size else 0
    for c in ax.collections:
        if c.get_gid() == "ref":
            continue
        for p in c.get_paths():
            v = np.asarray(p.vertices, dtype=float)
            n += int(np.isfinite(v).all(axis=1).sum()) if v.size else 0
    for p in ax.patches:
        if p.get_gid() == "ref":
            continue
        if hasattr(p, "get_data"):
            n += int(np.isfinite(np.asarray(p.get_data().values, dtype=float)).sum())
        elif hasattr(p, "get_height") and p.get_height() != 0:
            n += int(np.isfinite(p.get_height()))
    for im in ax.images:
        n += int(np.isfinite(np.asarray(im.get_array(), dtype=float)).sum())
    return n


def check_data(mod, h5, out, expected):
    """Draws every picture of h5 in this process (the figures kept open) and checks each visible
    panel has data and no legend entry reads 'nan'."""
    errors = []
    plt = mod.plt
    plt.close("all")
    close = plt.close
    plt.close = lambda *a, **k: None
    try:
        import contextlib
        import io
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            mod.main([h5, out])
        made = buf.getvalue().split()
    finally:
        plt.close = close
    names = [os.path.basename(m) for m in made]
    missing = set(expected) - set(names)
    if missing:
        errors.append(f"{h5}: pictures not drawn: {sorted(missing)}")
    for name, num in zip(names, plt.get_fignums()):
        fig = plt.figure(num)
        e = check_png(os.path.join(out, name))
        if e:
            errors.append(e)
        for ax in fig.axes:
            if not ax.get_visible() or ax.get_label() == "<colorbar>":
                continue
            if data_points(ax) == 0:
                errors.append(f"{h5}: {name}: panel '{ax.get_ylabel()}' has no data")
            leg = ax.get_legend()
            for t in leg.get_texts() if leg else []:
                if "nan" in t.get_text().lower():
                    errors.append(f"{h5}: {name}: legend reads {t.get_text()!r}")
    plt.close("all")
    return errors


def legend_texts(fig):
    return [t.get_text() for ax in fig.axes if ax.get_legend()
            for t in ax.get_legend().get_texts()]


def drawn_legends(mod, args):
    """Run the plot tool in this process and return {figure name: legend texts}."""
    plt = mod.plt
    plt.close("all")
    close = plt.close
    plt.close = lambda *a, **k: None
    try:
        import contextlib
        import io
        with contextlib.redirect_stdout(io.StringIO()) as buf:
            mod.main(args)
        names = [os.path.basename(m) for m in buf.getvalue().split()]
        figs = dict(zip(names, [plt.figure(n) for n in plt.get_fignums()]))
        return {k: legend_texts(v) for k, v in figs.items()}
    finally:
        plt.close = close
        plt.close("all")


def check_axial_hours(mod, work):
    """Two results in real time are compared at equal age: the slice's loss at the 3D state's age
    is the linear interpolation between the slice's two states around it (recomputed here), and
    its energies are those of the window that started nearest in age."""
    errors = []
    r3 = synthetic_3d.write(os.path.join(work, "axial3d_h.h5"), m=5, length=1.0, seed=11,
                            hours=[1000.0, 1000.0, 1000.0])
    sl = synthetic_3d.write(os.path.join(work, "axial_slice_h.h5"), m=1, length=0.05, seed=12,
                            hours=[500.0, 700.0, 1800.0])
    legends = drawn_legends(mod, [r3, os.path.join(work, "axial3d_hours"), "--slice", sl])
    with h5py.File(sl, "r") as f:
        hs = [f[f"/wear/step_{k:03d}/height"][()] for k in range(3)]
        ss = [f[f"/wear/step_{k:03d}/s"][()] for k in range(3)]

    def area(h, x):
        return np.mean([np.sum(0.5 * (h[1:, j] + h[:-1, j]) * np.diff(x[:, j])) for j in range(2)])

    # 3D state 1 is 1000 h old: between the slice's states 1 (500 h) and 2 (1200 h)
    w = (1000.0 - 500.0) / 700.0
    a1 = area((1 - w) * hs[1] + w * hs[2], (1 - w) * ss[1] + w * ss[2])
    want = f"slice at 1,000 h: {100 * (1 - a1 / area(hs[0], ss[0])):.2f} %"
    got = legends.get("axial_section_loss.png", [])
    if want not in got:
        errors.append(f"hours: axial_section_loss.png: no '{want}' in {got}")
    # the 3D state 3 (3000 h) is the slice's last state (3000 h); the 3D last window started at
    # 2000 h, nearest to the slice's window from 1,200 h
    if not any(t.startswith("slice at 3,000 h: ") for t in got):
        errors.append(f"hours: axial_section_loss.png: no 'slice at 3,000 h' in {got}")
    got = legends.get("axial_energy.png", [])
    for want in ("slice (window from 0 h)", "slice (window from 1,200 h)"):
        if want not in got:
            errors.append(f"hours: axial_energy.png: no '{want}' in {got}")
    got = legends.get("axial_middle_profile.png", [])
    if "slice at 2,000 h" not in got:
        errors.append(f"hours: axial_middle_profile.png: no 'slice at 2,000 h' in {got}")
    return errors


def check_axial(tool, mod, work):
    """The 3D figures: all five on a 3D result, each panel with data; with --slice the slice's
    lines in the section-loss, energy and middle-profile figures; none for a slice, and none
    from a 3D grid without a wear step; a missing --slice file is bad input (status 2)."""
    errors = []
    r3 = synthetic_3d.write(os.path.join(work, "axial3d.h5"), m=5, length=1.0, seed=11)
    sl = synthetic_3d.write(os.path.join(work, "axial_slice.h5"), m=1, length=0.05, seed=12)
    out = os.path.join(work, "axial3d")
    r = subprocess.run([sys.executable, tool, r3, out, "--slice", sl], capture_output=True,
                       text=True)
    if r.returncode != 0:
        errors.append(f"3D result with --slice: status {r.returncode}: {r.stderr}")
    listed = set(os.path.basename(x) for x in r.stdout.split())
    if not set(AXIAL) <= listed:
        errors.append(f"3D result: not drawn: {sorted(set(AXIAL) - listed)}")
    for name in AXIAL:
        e = check_png(os.path.join(out, name))
        if e:
            errors.append(e)
    errors += check_data(mod, r3, os.path.join(work, "axial3d_data"), AXIAL)
    # the slice's lines, drawn in this process to read the legends
    legends = drawn_legends(mod, [r3, os.path.join(work, "axial3d_slice"), "--slice", sl])
    for name in ("axial_section_loss.png", "axial_energy.png", "axial_middle_profile.png"):
        if name in legends and not any("slice" in t for t in legends[name]):
            errors.append(f"{name}: no slice line with --slice")
    # the section loss legend gives the slice's own loss after step 1, recomputed here
    with h5py.File(sl, "r") as f:
        h0, h1 = f["/wear/step_000/height"][()], f["/wear/step_001/height"][()]
        s0, s1 = f["/wear/step_000/s"][()], f["/wear/step_001/s"][()]
    a = [np.mean([np.sum(0.5 * (h[1:, j] + h[:-1, j]) * np.diff(x[:, j])) for j in range(2)])
         for h, x in ((h0, s0), (h1, s1))]
    want = f"slice after step 1: {100 * (1 - a[1] / a[0]):.2f} %"
    got = legends.get("axial_section_loss.png")
    if got is not None and want not in got:
        errors.append(f"axial_section_loss.png: no '{want}' in {got}")
    errors += check_axial_hours(mod, work)
    # a slice: no 3D figure
    r = subprocess.run([sys.executable, tool, sl, os.path.join(work, "axial_slice_out")],
                       capture_output=True, text=True)
    drawn = set(os.listdir(os.path.join(work, "axial_slice_out"))) & set(AXIAL)
    if r.returncode != 0 or drawn:
        errors.append(f"slice result: status {r.returncode}, 3D figures {sorted(drawn)}")
    # a 3D grid before any wear step (one profile): no 3D figure
    one = os.path.join(work, "axial_one.h5")
    with h5py.File(r3, "r") as f, h5py.File(one, "w") as g:
        for path in ("/cells/s_nodes", "/cells/z_nodes", "/wear/step_000/height"):
            g.create_dataset(path, data=f[path][()])
    r = subprocess.run([sys.executable, tool, one, os.path.join(work, "axial_one_out")],
                       capture_output=True, text=True)
    drawn = set(os.listdir(os.path.join(work, "axial_one_out"))) & set(AXIAL)
    if r.returncode != 0 or drawn:
        errors.append(f"3D grid without a wear step: status {r.returncode}, 3D figures {sorted(drawn)}")
    r = subprocess.run([sys.executable, tool, r3, os.path.join(work, "axial_missing"), "--slice",
                        os.path.join(work, "no_such_slice.h5")], capture_output=True, text=True)
    if r.returncode != 2 or "not found" not in r.stderr:
        errors.append(f"missing --slice file: status {r.returncode}, stderr {r.stderr!r}")
    return errors


def short_record_file(path):
    """A mill of 12 lifters recorded for a quarter revolution, as the quick start's demo once was:
    every lifter has NaN in three quarters of its degrees, /summary has the pooled toe/shoulder."""
    rng = np.random.default_rng(5)
    ang = np.arange(360) + 0.5
    base = np.where((ang > 140) & (ang < 324), 1.0 + 0.1 * rng.standard_normal(360), 0.0)
    fn = np.full((12, 360), np.nan)
    samples = np.zeros((12, 360), dtype=np.int64)
    for k in range(12):
        d = (30 * k + np.arange(90)) % 360
        fn[k, d] = base[d]
        samples[k, d] = 4
    with h5py.File(path, "w") as f:
        dset(f, "/lifters/angle_deg", ang, "deg")
        dset(f, "/lifters/force_normal", fn, "N")
        dset(f, "/lifters/force_tangential", 0.5 * fn, "N")
        dset(f, "/lifters/samples", samples, "steps")
        dset(f, "/lifters/toe_deg", np.full(12, np.nan), "deg")
        dset(f, "/lifters/shoulder_deg", np.full(12, np.nan), "deg")
        s = f.create_group("/summary")
        s.attrs["toe_deg"] = 140.5
        s.attrs["shoulder_deg"] = 323.5
        s.attrs["toe_shoulder_from"] = np.bytes_("pooled")
        s.attrs["toe_shoulder_lifters"] = 0
        s.attrs["n_lifters"] = 12
        s.attrs["toe_earliest_deg"] = np.nan
        s.attrs["toe_latest_deg"] = np.nan
        s.attrs["shoulder_earliest_deg"] = np.nan
        s.attrs["shoulder_latest_deg"] = np.nan


def main():
    tool, work = sys.argv[1], sys.argv[2]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    errors = []

    full = os.path.join(work, "full.h5")
    full_file(full)
    out = os.path.join(work, "full")
    r = run(tool, full, out)
    if r.returncode != 0:
        errors.append(f"tool failed on the full file: {r.returncode} {r.stderr}")
    for name in FULL:
        e = check_png(os.path.join(out, name))
        if e:
            errors.append(e)
    listed = set(os.path.basename(x) for x in r.stdout.split())
    if listed != set(FULL):
        errors.append(f"tool listed {sorted(listed)}")

    # only a time series: exactly one picture
    part = os.path.join(work, "part.h5")
    with h5py.File(part, "w") as f:
        dset(f, "/timeseries/time", np.linspace(0, 1, 50), "s")
        dset(f, "/timeseries/power", np.linspace(0, 1, 50) ** 2, "W")
        # lifter forces of the wrong length: skipped with a message, not a crash
        dset(f, "/lifters/angle_deg", np.arange(360) + 0.5, "deg")
        dset(f, "/lifters/force_normal", np.ones((2, 100)), "N")
        dset(f, "/lifters/force_tangential", np.ones((2, 100)), "N")
    out2 = os.path.join(work, "part")
    r = run(tool, part, out2)
    if r.returncode != 0:
        errors.append(f"tool failed on the partial file: {r.stderr}")
    if "/lifters/force_normal" not in r.stderr:
        errors.append("no message about the mismatched lifter forces")
    e = check_png(os.path.join(out2, "timeseries.png"))
    if e:
        errors.append(e)
    extra = sorted(set(os.listdir(out2)) - {"timeseries.png"})
    if extra:
        errors.append(f"pictures drawn without their datasets: {extra}")

    # bad input: exit status 2
    r = run(tool, os.path.join(work, "missing.h5"), out2)
    if r.returncode != 2 or "not found" not in r.stderr:
        errors.append(f"missing file: status {r.returncode}, stderr {r.stderr!r}")
    bad = os.path.join(work, "bad.h5")
    with open(bad, "w") as fh:
        fh.write("not hdf5\n")
    r = run(tool, bad, out2)
    if r.returncode != 2:
        errors.append(f"non-HDF5 file: status {r.returncode}")

    # a short record (NaN in most degrees of every lifter): the forces still show
    mod = load_tool(tool)
    short = os.path.join(work, "short.h5")
    short_record_file(short)
    errors += check_data(mod, short, os.path.join(work, "short"), ["lifter_forces.png"])
    errors += check_data(mod, full, os.path.join(work, "full_data"), FULL)
    errors += check_features(mod, work)
    errors += check_axial(tool, mod, work)

    # short runs of real cases
    for arg in sys.argv[3:]:
        h5, _, pics = arg.partition("=")
        out = os.path.join(work, os.path.splitext(os.path.basename(h5))[0])
        errors += check_data(mod, h5, out, [p for p in pics.split(",") if p])

    for e in errors:
        print("test_plot: FAIL:", e)
    if not errors:
        print(f"test_plot: OK (synthetic files and {len(sys.argv) - 3} result files)")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
