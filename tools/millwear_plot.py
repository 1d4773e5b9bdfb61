#!/usr/bin/env python3
"""millwear plot OUT.h5 DIR -- draw the thesis' pictures from a millwear result file.

Draws a PNG for each group of datasets that the file holds (docs/output.md names), and skips the
others. Missing data (NaN: a degree no lifter visited, a cell with no area) leaves a gap in a
curve; it never blanks a picture.

  pdp.png            /pdp/counts [nx, ny], /pdp/x_edges, /pdp/y_edges: position density of ball
                     centres, a fraction per cell, contours on a logarithmic grading
  lifter_forces.png  /lifters/angle_deg [360] with /lifters/force_normal_mean, _sd and
                     force_tangential_mean, _sd [360] (mean and standard deviation over the
                     lifters that visited each degree), and the magnitude of the pooled curve
                     (/lifters/force_*_pooled) against output.force_threshold; toe and shoulder
                     from /summary (the mean over lifters, or the pooled curve's for a short
                     record, as /summary toe_shoulder_from says) with the earliest..latest band
  cell_energy.png    /cells/s_nodes [n+1], /cells/impact_energy, abrasion_energy and area [n, m]:
                     energy per unit area along the lifter profile (summed over the axial cells),
                     and the leading and trailing faces' energy per unit area from /facets
  spectra.png        /spectra/edges [B+1], /spectra/ball_ball and /spectra/ball_wall [B] with their
                     underflow and overflow attributes: frequency f_i (with bars for the events
                     below the lowest and above the highest edge), density d_i = f_i I_i and
                     cumulative E_i = sum_{k<=i} f_k I_k (thesis Fig. 8.7; I_i = geometric mean of
                     the bin)
  profiles.png       /wear/step_NNN/height [n+1, m+1]: lifter profiles (mean over z) before each
                     wear step and after the last one, heights below 0 included
  timeseries.png     /timeseries/time with torque, power and kinetic_energy [K]: means over the
                     record windows (/timeseries/recording), settling shaded; the power panel
                     shows /summary power_W (DEM) and power_morrell_W (Morrell's model)
  axial_*.png        only for a 3D wear result (more than one axial cell, tools/axial_wear.py):
    axial_loss_map.png        height loss of every wear step, s against z (colour = loss), and
                              the total
    axial_section_loss.png    cross-section fraction lost per axial cell against z after each
                              step, the slice's (--slice SLICE.h5) as a line per step
    axial_energy.png          impact energy per cell along s normalised by its mean, per axial
                              cell and for the mill's sum, against the slice's (thesis Fig. 7.15),
                              for the first and the last wear step
    axial_middle_profile.png  the worn profile of the middle of the mill after each step against
                              the slice's
    axial_end_effects.png     cross-section loss of the first and last axial cells over the
                              middle's, against the step
  balls.png          /balls/diameter with the impact and abrasion energy per ball and per unit
                     ball volume [size classes]: ball wear per size (thesis App. L), log-log, with
                     the fitted power law of the energy per volume (/balls exponent attributes)

`millwear plot OUT.h5 DIR --slice SLICE.h5` adds a one-slice result's lines to the 3D figures:
at the 3D states' ages when both results are in real time (a wear law; the slice's profile and
loss interpolated linearly in age between its two states around it, its energies those of the
window that started nearest in age), else step for step.
Needs only numpy, h5py and matplotlib (Debian: python3-numpy python3-h5py python3-matplotlib).
Exit status: 0 done (the names of the pictures on stdout), 2 bad input (missing or unreadable
file), 1 a missing Python module.
"""
import argparse
import math
import os
import re
import sys
import warnings

try:
    import numpy as np
    import h5py
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm
    from matplotlib.ticker import LogFormatterSciNotation, LogLocator
except ImportError as e:  # pragma: no cover - environment problem
    print(f"millwear plot: {e} (Debian: apt-get install python3-numpy python3-h5py "
          f"python3-matplotlib)", file=sys.stderr)
    sys.exit(1)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import axial_wear  # noqa: E402  (the wear along the mill)

REF = "ref"  # gid of reference lines and bands: not data


def text(v):
    if isinstance(v, bytes):
        return v.decode("utf-8", "replace")
    if isinstance(v, np.ndarray) and v.size == 1:
        return text(v.item())
    return str(v)


def units(ds):
    """The dataset's "units" attribute as text ("" when absent)."""
    return text(ds.attrs.get("units", b""))


def label(name, ds):
    u = units(ds)
    return f"{name} [{u}]" if u else name


def has(f, *paths):
    return all(p in f and isinstance(f[p], h5py.Dataset) for p in paths)


def arr(f, path):
    """The dataset as floats, or None when absent."""
    return np.asarray(f[path], dtype=float) if has(f, path) else None


def attr(f, obj, name, default=math.nan):
    if obj in f and name in f[obj].attrs:
        v = f[obj].attrs[name]
        if isinstance(v, (bytes, str)):
            return text(v)
        try:
            return float(v)
        except (TypeError, ValueError):
            return default
    return default


def finite(x):
    return x is not None and bool(np.isfinite(x))


def nanmean(a, axis=None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", category=RuntimeWarning)
        return np.nanmean(a, axis=axis)


def nanstd(a, axis=None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", category=RuntimeWarning)
        return np.nanstd(a, axis=axis, ddof=1) if a.shape[0] > 1 else np.zeros(a.shape[1:])


def circular(values):
    """(mean, earliest, latest, count) of angles in degrees, NaN skipped."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return math.nan, math.nan, math.nan, 0
    r = np.radians(v)
    m = math.degrees(math.atan2(np.sin(r).sum(), np.cos(r).sum())) % 360.0
    d = (v - m + 180.0) % 360.0 - 180.0
    return m, (m + d.min()) % 360.0, (m + d.max()) % 360.0, int(v.size)


def data_points(ax):
    """Finite data values drawn in an axes (reference lines and bands, gid REF, left out)."""
    n = 0
    for ln in ax.get_lines():
        if ln.get_gid() != REF:
            y = np.asarray(ln.get_ydata(), dtype=float)
            n += int(np.isfinite(y).sum())
    for c in ax.collections:
        if c.get_gid() == REF:
            continue
        for p in c.get_paths():
            v = np.asarray(p.vertices, dtype=float)
            n += int(np.isfinite(v).all(axis=1).sum()) if v.size else 0
        offs = c.get_offsets()
        if offs is not None and len(offs) and not c.get_paths():
            n += int(np.isfinite(np.asarray(offs, dtype=float)).all(axis=1).sum())
    for p in ax.patches:
        if p.get_gid() == REF:
            continue
        if hasattr(p, "get_data"):  # StepPatch (stairs)
            vals = np.asarray(p.get_data().values, dtype=float)
            n += int(np.isfinite(vals).sum())
        elif hasattr(p, "get_height"):  # Rectangle (bar)
            n += int(np.isfinite(p.get_height()))
    for im in ax.images:
        n += int(np.isfinite(np.asarray(im.get_array(), dtype=float)).sum())
    return n


def save(fig, out_dir, name, made):
    for ax in fig.axes:
        if ax.get_visible() and ax.get_label() != "<colorbar>" and data_points(ax) == 0:
            print(f"millwear plot: {name}: the panel '{ax.get_ylabel() or ax.get_title()}' "
                  f"has no data", file=sys.stderr)
    path = os.path.join(out_dir, name)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    made.append(path)


def span(ax, lo, hi, colour):
    """A band from lo to hi degrees, through 0 when lo > hi."""
    if not (finite(lo) and finite(hi)):
        return
    if lo <= hi:
        ax.axvspan(lo, hi, color=colour, alpha=0.12, gid=REF)
    else:
        ax.axvspan(lo, 360.0, color=colour, alpha=0.12, gid=REF)
        ax.axvspan(0.0, hi, color=colour, alpha=0.12, gid=REF)


# ---- position density -----------------------------------------------------------------------

def plot_pdp(f, out_dir, made):
    counts = np.nan_to_num(np.asarray(f["/pdp/counts"], dtype=float))
    xe = np.asarray(f["/pdp/x_edges"], dtype=float)
    ye = np.asarray(f["/pdp/y_edges"], dtype=float)
    if counts.shape != (len(xe) - 1, len(ye) - 1) or counts.sum() <= 0:
        print("millwear plot: /pdp: shapes do not match or no counts; skipped", file=sys.stderr)
        return
    density = counts / counts.sum()
    xc = 0.5 * (xe[:-1] + xe[1:])
    yc = 0.5 * (ye[:-1] + ye[1:])
    positive = density[density > 0]
    lo = max(positive.min(), positive.max() * 1e-6)
    fig, ax = plt.subplots(figsize=(6, 5.5))
    if positive.max() > lo:
        levels = np.logspace(np.log10(lo), np.log10(positive.max()), 13)
        masked = np.ma.masked_less_equal(density, 0)
        cs = ax.contourf(xc, yc, masked.T, levels=levels, norm=LogNorm(), cmap="viridis",
                         extend="min")
        ax.contour(xc, yc, masked.T, levels=levels, norm=LogNorm(), colors="k", linewidths=0.3)
        fig.colorbar(cs, ax=ax, ticks=LogLocator(), format=LogFormatterSciNotation(),
                     label="fraction of ball centres per cell (log grading)")
    else:  # a single occupied level: cells shown as they are
        ax.pcolormesh(xe, ye, np.ma.masked_less_equal(density, 0).T, cmap="viridis")
    if "/charge" in f and "centre_of_mass_x_m" in f["/charge"].attrs:
        ax.plot([attr(f, "/charge", "centre_of_mass_x_m")], [attr(f, "/charge", "centre_of_mass_y_m")],
                "r+", ms=12, gid=REF, label="charge centre of mass")
        ax.legend(fontsize=8, loc="upper right")
    ax.set_xlabel(label("x", f["/pdp/x_edges"]))
    ax.set_ylabel(label("y", f["/pdp/y_edges"]))
    ax.set_aspect("equal")
    ax.set_title("Position density of the ball centres (record windows)")
    save(fig, out_dir, "pdp.png", made)


# ---- lifter forces --------------------------------------------------------------------------

def lifter_curves(f, key, n_angles):
    """Mean and sd over lifters of /lifters/force_<key> per degree, NaN-aware."""
    mean, sd = arr(f, f"/lifters/force_{key}_mean"), arr(f, f"/lifters/force_{key}_sd")
    if mean is not None and sd is not None and mean.shape == (n_angles,) and sd.shape == mean.shape:
        return mean, sd
    F = np.atleast_2d(np.asarray(f["/lifters/force_" + key], dtype=float))
    return nanmean(F, axis=0), nanstd(F, axis=0)


def toe_shoulder_labels(f):
    """[(name, value, earliest, latest, legend text)] for toe and shoulder."""
    n_lifters = attr(f, "/summary", "n_lifters")
    source = attr(f, "/summary", "toe_shoulder_from", "")
    count = attr(f, "/summary", "toe_shoulder_lifters")
    out = []
    for name in ("toe", "shoulder"):
        v = attr(f, "/summary", f"{name}_deg")
        lo = attr(f, "/summary", f"{name}_earliest_deg")
        hi = attr(f, "/summary", f"{name}_latest_deg")
        per = arr(f, f"/lifters/{name}_deg")
        if not isinstance(v, float) or (not finite(v) and per is not None and source == ""):
            # an older file: the circular mean of the per-lifter values
            v, lo, hi, count = circular(per if per is not None else [])
            n_lifters = len(per) if per is not None else math.nan
            source = "lifters"
        nl = f"{int(n_lifters)}" if finite(n_lifters) else "?"
        k = f"{int(count)}" if finite(count) else "?"
        if not finite(v):
            txt = f"{name}: not found ({k} of {nl} lifters passed it)"
        elif source == "pooled":
            txt = (f"{name} {v:.1f}° (pooled curve of {nl} lifters: record shorter than a "
                   f"revolution per lifter)")
        else:
            band = f", {lo:.0f}–{hi:.0f}°" if finite(lo) and finite(hi) else ""
            txt = f"{name} {v:.1f}° (mean of {k} of {nl} lifters{band})"
        out.append((name, v, lo, hi, txt))
    return out


def plot_lifter_forces(f, out_dir, made):
    angle = np.asarray(f["/lifters/angle_deg"], dtype=float)
    for key in ("force_normal", "force_tangential"):
        shape = np.atleast_2d(np.asarray(f["/lifters/" + key])).shape
        if shape[-1] != len(angle):
            print(f"millwear plot: /lifters/{key}: {shape} for {len(angle)} angles; skipped",
                  file=sys.stderr)
            return
    marks = toe_shoulder_labels(f)
    pooled = [arr(f, f"/lifters/force_{k}_pooled") for k in ("normal", "tangential")]
    with_mag = all(p is not None and p.shape == angle.shape for p in pooled)
    n_lifters = np.atleast_2d(np.asarray(f["/lifters/force_normal"])).shape[0]
    fig, axes = plt.subplots(3 if with_mag else 2, 1, figsize=(8, 9 if with_mag else 6.5),
                             sharex=True)
    for ax, key, title in zip(axes, ("normal", "tangential"),
                              ("normal (radial, on the shell)", "tangential (circumferential)")):
        ds = f["/lifters/force_" + key]
        mean, sd = lifter_curves(f, key, len(angle))
        ok = np.isfinite(mean) & np.isfinite(sd)
        ax.fill_between(angle, mean - sd, mean + sd, where=ok, color="C0", alpha=0.3,
                        label="± sd over lifters")
        ax.plot(angle, mean, color="C0", label=f"mean over the lifters in each degree "
                                                f"({n_lifters} lifters)")
        ax.set_ylabel(label(f"{title} force", ds))
        ax.grid(alpha=0.3)
    if with_mag:
        ax = axes[2]
        mag = np.hypot(pooled[0], pooled[1])
        ax.plot(angle, mag, color="C1", label="|pooled force| (all lifters' visits)")
        thr = attr(f, "/lifters", "force_threshold_N")
        if finite(thr):
            ax.axhline(thr, color="k", ls=":", lw=0.8, gid=REF,
                       label=f"threshold {thr:g} N (output.force_threshold)")
        ax.set_ylabel("force magnitude [N]")
        ax.grid(alpha=0.3)
    for ax in axes:
        for (name, v, lo, hi, txt), colour in zip(marks, ("C3", "C2")):
            span(ax, lo, hi, colour)
            if finite(v):
                ax.axvline(v, color=colour, ls="--", gid=REF, label=txt)
            else:
                ax.plot([], [], color=colour, ls="--", gid=REF, label=txt)
        ax.legend(fontsize=7, loc="best", framealpha=0.7)
    axes[-1].set_xlabel("lifter mill angle [deg] (0 = 12 o'clock, growing with the rotation)")
    axes[-1].set_xlim(0, 360)
    axes[0].set_title("Forces of the balls on a lifter (record windows)")
    save(fig, out_dir, "lifter_forces.png", made)


# ---- energy per unit area of the lifter surface ---------------------------------------------

def face_energies(f, n):
    """{face: (impact J/m^2, abrasion J/m^2, area m^2 per lifter)} of the leading (cell i = -1)
    and trailing (i = n) faces, mean over lifters, from /facets; {} when absent."""
    if not has(f, "/facets/cell", "/facets/area", "/facets/lifter"):
        return {}
    cell = np.atleast_2d(np.asarray(f["/facets/cell"]))
    lifter = np.asarray(f["/facets/lifter"])
    area = np.asarray(f["/facets/area"], dtype=float)
    imp, abr = arr(f, "/facets/impact_energy"), arr(f, "/facets/abrasion_energy")
    nl = max(1, len(set(lifter[lifter >= 0].tolist())))
    out = {}
    for face, i in (("leading face", -1), ("trailing face", n)):
        sel = (lifter >= 0) & (cell[:, 0] == i)
        a = area[sel].sum()
        if a <= 0:
            continue
        out[face] = (imp[sel].sum() / a if imp is not None else math.nan,
                     abr[sel].sum() / a if abr is not None else math.nan, a / nl)
    return out


def plot_cell_energy(f, out_dir, made):
    s = np.asarray(f["/cells/s_nodes"], dtype=float)
    n = len(s) - 1
    A = arr(f, "/cells/area")
    faces = face_energies(f, n)
    width = 0.06 * (s[-1] - s[0]) if len(s) > 1 else 1.0
    fig, axes = plt.subplots(2, 1, figsize=(7.5, 6.5), sharex=True)
    for k, (ax, key, title) in enumerate(zip(axes, ("impact_energy", "abrasion_energy"),
                                             ("impact", "abrasion"))):
        if not has(f, "/cells/" + key):
            ax.set_visible(False)
            continue
        E = np.asarray(f["/cells/" + key], dtype=float)
        if E.ndim == 1:
            E = E[:, None]
        if E.shape[0] != n:
            print(f"millwear plot: /cells/{key}: {E.shape[0]} cells for {len(s)} nodes; skipped",
                  file=sys.stderr)
            ax.set_visible(False)
            continue
        if A is not None and A.shape == E.shape:
            with np.errstate(invalid="ignore", divide="ignore"):
                per = np.nansum(E, axis=1) / np.nansum(A, axis=1)
            per[~(np.nansum(A, axis=1) > 0)] = np.nan
            unit = "J/m²"
            ax.stairs(per, s, fill=True, alpha=0.5, label="top surface (sum over z cells / area)")
            if E.shape[1] > 1 and E.shape[1] <= 8:
                with np.errstate(invalid="ignore", divide="ignore"):
                    for j in range(E.shape[1]):
                        ax.stairs(np.where(A[:, j] > 0, E[:, j] / A[:, j], np.nan), s, lw=0.6,
                                  label=f"z cell {j}")
        else:  # no areas in the file: energy per cell
            unit = units(f["/cells/" + key]) + " per cell"
            ax.stairs(np.nansum(E, axis=1), s, fill=True, alpha=0.5, label="sum over z cells")
        for face, vals in faces.items():
            x = s[0] - width if face.startswith("leading") else s[-1]
            ax.bar([x], [vals[k]], width=width, align="edge", color="C3" if x < s[0] else "C2",
                   alpha=0.6, hatch="//",
                   label=f"{face} ({vals[2] * 1e4:.3g} cm² per lifter)")
        if not faces and "/cells" in f and f"flank_{title}_energy_J" in f["/cells"].attrs:
            ax.plot([], [], " ", gid=REF, label=f"faces: {attr(f, '/cells', f'flank_{title}_energy_J'):.3g} J "
                                                f"per lifter (no facet areas in the file)")
        ax.set_ylabel(f"{title} energy [{unit}]")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel(label("s along the profile (from the leading edge)", f["/cells/s_nodes"]))
    nl = attr(f, "/summary", "n_lifters")
    axes[0].set_title("Energy per unit area of the lifter surface (last record window, mean over "
                      + (f"{int(nl)} lifters)" if finite(nl) else "lifters)"))
    save(fig, out_dir, "cell_energy.png", made)


# ---- collision spectra ----------------------------------------------------------------------

def centres(edges):
    return np.sqrt(edges[:-1] * edges[1:]) if np.all(edges > 0) else 0.5 * (edges[:-1] + edges[1:])


def spectrum(counts, edges, under=0, over=0):
    """Frequency f_i (over all events, those outside the bins included), density d_i = f_i I_i
    and cumulative E_i (thesis Fig. 8.7)."""
    total = counts.sum() + under + over
    freq = counts / total if total > 0 else np.zeros_like(counts)
    dens = freq * centres(edges)
    return freq, dens, np.cumsum(dens)


def plot_spectra(f, out_dir, made):
    edges = np.asarray(f["/spectra/edges"], dtype=float)
    log = bool(np.all(edges > 0))
    ratio = edges[1] / edges[0] if log and len(edges) > 1 else None
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 8.5), sharex=True)
    drawn = False
    lo_x, hi_x = edges[0], edges[-1]
    for key, colour in (("ball_ball", "C0"), ("ball_wall", "C1")):
        if not has(f, "/spectra/" + key):
            continue
        ds = f["/spectra/" + key]
        c = np.nan_to_num(np.asarray(ds, dtype=float))
        if len(c) != len(edges) - 1:
            print(f"millwear plot: /spectra/{key}: {len(c)} bins for {len(edges)} edges; skipped",
                  file=sys.stderr)
            continue
        under = float(ds.attrs.get("underflow", 0))
        over = float(ds.attrs.get("overflow", 0))
        total = c.sum() + under + over
        freq, dens, cum = spectrum(c, edges, under, over)
        name = key.replace("_", "–")
        axes[0].stairs(freq, edges, color=colour, label=f"{name}: {int(total)} collisions")
        for n_out, side in ((under, "below"), (over, "above")):
            if n_out <= 0 and side == "above":
                continue
            if ratio is not None:
                x0, x1 = (edges[0] / ratio, edges[0]) if side == "below" else (edges[-1], edges[-1] * ratio)
            else:
                w = edges[1] - edges[0]
                x0, x1 = (edges[0] - w, edges[0]) if side == "below" else (edges[-1], edges[-1] + w)
            lo_x, hi_x = min(lo_x, x0), max(hi_x, x1)
            share = n_out / total if total > 0 else 0.0
            edge = edges[0] if side == "below" else edges[-1]
            axes[0].bar([x0], [share], width=x1 - x0, align="edge", color=colour, alpha=0.35,
                        hatch="xx" if side == "below" else "..", edgecolor=colour,
                        label=f"{name}: {int(n_out)} {side} {edge:.3g} J ({100 * share:.1f} %)")
        axes[1].stairs(dens, edges, color=colour, label=name)
        axes[2].plot(centres(edges), cum, color=colour, marker=".", label=name)
        drawn = True
    if not drawn:
        plt.close(fig)
        return
    eu = units(f["/spectra/edges"]) or "J"
    axes[0].set_ylabel("frequency f_i")
    axes[1].set_ylabel(f"density f_i I_i [{eu}]")
    axes[2].set_ylabel(f"cumulative Σ f_i I_i [{eu}]")
    axes[2].set_xlabel(f"impact energy of a collision [{eu}] (hatched: outside the bins)")
    if log:
        axes[2].set_xscale("log")
    axes[2].set_xlim(lo_x, hi_x)
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    axes[0].set_title("Impact energy spectra (record windows)")
    save(fig, out_dir, "spectra.png", made)


# ---- profiles -------------------------------------------------------------------------------

def plot_profiles(f, out_dir, made):
    steps = sorted(k for k in f["/wear"].keys() if re.fullmatch(r"step_\d+", k)
                   and isinstance(f["/wear"][k], h5py.Group) and "height" in f["/wear"][k])
    if not steps:
        return
    s_nodes = arr(f, "/cells/s_nodes")
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    cmap = plt.get_cmap("plasma")
    s_ds = None
    for i, k in enumerate(steps):
        g = f["/wear"][k]
        h = np.asarray(g["height"], dtype=float)
        prof = nanmean(h, axis=1) if h.ndim == 2 else h
        if "s" in g and np.asarray(g["s"]).shape == h.shape:
            s = np.asarray(g["s"], dtype=float)
            x = nanmean(s, axis=1) if s.ndim == 2 else s
            s_ds = g["s"]
        elif s_nodes is not None and len(s_nodes) == len(prof):
            x = s_nodes
            s_ds = f["/cells/s_nodes"]
        else:
            x = np.arange(len(prof))
        colour = cmap(i / max(1, len(steps) - 1) * 0.9)
        last = i == len(steps) - 1
        name = "after the last step" if last and len(steps) > 1 else f"before step {int(k[5:]) + 1}"
        ax.plot(x, prof, color=colour, marker=".", label=name)
    ax.axhline(0.0, color="k", lw=0.6, gid=REF)
    hu = units(f["/wear"][steps[0]]["height"])
    ax.set_xlabel(label("s along the profile", s_ds) if s_ds is not None else "node")
    ax.set_ylabel(f"height [{hu}]" if hu else "height")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    ax.set_title("Lifter profile through the wear steps (mean over z)")
    save(fig, out_dir, "profiles.png", made)



# ---- the wear along the mill (3D results) ---------------------------------------------------

def slice_axial(path):
    """The slice result's Axial (one axial cell), or None with a message."""
    if path is None:
        return None
    g = open_result(path)
    if g is None:
        return None
    with g:
        if len(axial_wear.height_steps(g)) < 2:
            print(f"millwear plot: --slice {path}: no wear steps; the slice is left out",
                  file=sys.stderr)
            return None
        if axial_wear.axial_cells(g) != 1:
            print(f"millwear plot: --slice {path}: {axial_wear.axial_cells(g)} axial cells, "
                  f"not a slice; drawn as its mean over z", file=sys.stderr)
        return axial_wear.Axial(g)


def slice_at(ax3, sl, k):
    """The slice's state matched to the 3D result's height state k, as (label, cross-section
    fraction lost, (s, h) mean profile): at the 3D state's age when both results are in real time
    (a wear law: their steps end at different hours), else the slice's own state k; None when the
    slice has no such state."""
    if sl is None:
        return None
    if ax3.hours is not None and sl.hours is not None:
        t = float(ax3.hours[k])
        v = sl.section_loss_whole_at(t)
        return None if v is None else (f"slice at {t:,.0f} h", v, sl.mean_profile_at(t))
    if k < len(sl.steps):
        return f"slice after step {k}", sl.section_loss_whole(k), sl.mean_profile(k)
    return None


def slice_window(ax3, sl, k):
    """(index, label) of the slice's wear step whose energies compare with the 3D result's step
    k + 1: the window that started nearest in age (real time), else step k + 1; None if none."""
    if sl is None:
        return None
    if ax3.hours is not None and sl.hours is not None:
        j = sl.window_near(float(ax3.hours[k]))
        return None if j is None else (j, f"slice (window from {sl.hours[j]:,.0f} h)")
    if k < len(sl.steps) and sl.energy["impact_energy"][k] is not None:
        return k, "slice"
    return None


def step_colour(k, n):
    return plt.get_cmap("plasma")(0.9 * (k - 1) / max(1, n - 1))


def plot_axial_loss_map(ax3, out_dir, made):
    n = len(ax3.steps) - 1
    losses = [ax3.h[k - 1] - ax3.h[k] for k in range(1, n + 1)] + [ax3.h[0] - ax3.h[n]]
    titles = [f"step {k}" for k in range(1, n + 1)] + [f"total after {n} step(s)"]
    cols = min(len(losses), 3)
    rows = math.ceil(len(losses) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.4 * rows), squeeze=False,
                             constrained_layout=True)
    vmax = max(float(np.nanmax(np.abs(d))) for d in losses[:-1]) or 1.0
    for idx, (d, title) in enumerate(zip(losses, titles)):
        a = axes[idx // cols, idx % cols]
        k = min(idx + 1, n)
        s = ax3.s[k - 1].mean(axis=1)
        top = vmax if idx < n else (float(np.nanmax(np.abs(d))) or 1.0)
        mesh = a.pcolormesh(ax3.z, s, 1000 * d, shading="nearest", cmap="magma_r",
                            vmin=min(0.0, 1000 * float(np.nanmin(d))), vmax=1000 * top)
        fig.colorbar(mesh, ax=a, label="height loss [mm]")
        a.set_title(title, fontsize=9)
        a.set_xlabel("z along the mill [m]")
        a.set_ylabel("s along the profile [m]")
    for idx in range(len(losses), rows * cols):
        axes[idx // cols, idx % cols].set_visible(False)
    fig.suptitle(f"Height loss of the lifter over its wear grid ({ax3.m} axial cells)")
    save(fig, out_dir, "axial_loss_map.png", made)


def plot_axial_section_loss(ax3, sl, out_dir, made):
    n = len(ax3.steps) - 1
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for k in range(1, n + 1):
        c = step_colour(k, n)
        _, frac = ax3.section_loss(k)
        ax.stairs(100 * frac, ax3.z, color=c, lw=1.5, baseline=None, label=f"3D after step {k}")
        match = slice_at(ax3, sl, k)
        if match is not None:
            v = 100 * match[1]
            ax.axhline(v, color=c, ls="--", lw=1.0, gid=REF, label=f"{match[0]}: {v:.2f} %")
    ax.set_xlabel("z along the mill [m]")
    ax.set_ylabel("cross-section lost since the unworn profile [%]")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("Cross-section loss per axial cell" + (" against the slice" if sl else ""))
    save(fig, out_dir, "axial_section_loss.png", made)


def normalised(e):
    m = np.nanmean(e)
    return e / m if m > 0 else np.full_like(e, math.nan)


def plot_axial_energy(ax3, sl, out_dir, made):
    have = [k for k in range(len(ax3.steps)) if ax3.energy["impact_energy"][k] is not None]
    if not have:
        return
    shown = [have[0]] if len(have) == 1 else [have[0], have[-1]]
    fig, axes = plt.subplots(len(shown), 1, figsize=(8, 3.8 * len(shown)), squeeze=False)
    for a, k in zip(axes[:, 0], shown):
        E = ax3.energy["impact_energy"][k]
        s = ax3.s[k].mean(axis=1)
        for j in range(ax3.m):
            a.stairs(normalised(E[:, j]), s, lw=0.7, color=plt.get_cmap("viridis")(j / max(1, ax3.m - 1)),
                     label=f"3D cell {j} (z {ax3.z[j]:.3g}–{ax3.z[j + 1]:.3g} m)" if ax3.m <= 8 or j in (0, ax3.m - 1) else None)
        a.stairs(normalised(np.nansum(E, axis=1)), s, lw=2.2, color="k", label="3D, whole mill")
        win = slice_window(ax3, sl, k)
        if win is not None:
            j, label = win
            Es = sl.energy["impact_energy"][j]
            a.stairs(normalised(np.nansum(Es, axis=1)), sl.s[j].mean(axis=1), lw=2.0, color="C3",
                     ls="--", label=label)
        a.axhline(1.0, color="0.5", lw=0.6, gid=REF)
        a.set_ylabel("impact energy / its mean")
        a.set_title(f"energies of wear step {k + 1}" + (" (unworn lifter)" if k == 0 else ""),
                    fontsize=9)
        a.grid(alpha=0.3)
        a.legend(fontsize=7, ncol=2)
    axes[-1, 0].set_xlabel("s along the profile [m]")
    fig.suptitle("Impact energy per cell normalised by its mean, 3D against the slice "
                 "(thesis Fig. 7.15)" if sl else "Impact energy per cell normalised by its mean")
    save(fig, out_dir, "axial_energy.png", made)


def plot_axial_middle_profile(ax3, sl, out_dir, made):
    n = len(ax3.steps) - 1
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    cells = ax3.middle_cells()
    where = (f"cell {cells[0]}" if len(cells) == 1 else f"cells {cells[0]}–{cells[1]}")
    s0, h0 = ax3.middle_profile(0)
    ax.plot(s0, 1000 * h0, color="0.4", lw=1.0, label="unworn")
    for k in range(1, n + 1):
        c = step_colour(k, n)
        s, h = ax3.middle_profile(k)
        ax.plot(s, 1000 * h, color=c, marker=".", ms=3, label=f"3D middle ({where}) after step {k}")
        match = slice_at(ax3, sl, k)
        if match is not None:
            ss, hs = match[2]
            ax.plot(ss, 1000 * hs, color=c, ls="--", lw=1.0, label=match[0])
    ax.axhline(0.0, color="k", lw=0.6, gid=REF)
    ax.set_xlabel("s along the profile [m]")
    ax.set_ylabel("height [mm]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("Worn profile at the middle of the mill" + (" against the slice" if sl else ""))
    save(fig, out_dir, "axial_middle_profile.png", made)


def plot_axial_end_effects(ax3, out_dir, made):
    n = len(ax3.steps) - 1
    k = np.arange(1, n + 1)
    mid = np.array([ax3.middle_loss(i) for i in k])
    first = np.array([ax3.section_loss(i)[1][0] for i in k])
    last = np.array([ax3.section_loss(i)[1][-1] for i in k])
    with np.errstate(invalid="ignore", divide="ignore"):
        rf, rl = first / mid, last / mid
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(k, rf, "o-", color="C0", label=f"first cell (z {ax3.z[0]:.3g}–{ax3.z[1]:.3g} m) / middle")
    ax.plot(k, rl, "s-", color="C1", label=f"last cell (z {ax3.z[-2]:.3g}–{ax3.z[-1]:.3g} m) / middle")
    ax.axhline(1.0, color="k", ls=":", lw=0.8, gid=REF, label="no end effect")
    ax.set_xlabel("after wear step")
    ax.set_xticks(k)
    ax.set_ylabel("cross-section lost, end cell / middle")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("End effects: wear at the end walls against the middle of the mill")
    save(fig, out_dir, "axial_end_effects.png", made)


def plot_axial(f, out_dir, made, slice_path=None):
    ax3 = axial_wear.Axial(f)
    sl = slice_axial(slice_path)
    plot_axial_loss_map(ax3, out_dir, made)
    plot_axial_section_loss(ax3, sl, out_dir, made)
    plot_axial_energy(ax3, sl, out_dir, made)
    plot_axial_middle_profile(ax3, sl, out_dir, made)
    plot_axial_end_effects(ax3, out_dir, made)


# ---- time series ----------------------------------------------------------------------------

def recording_mask(f, t):
    rec = arr(f, "/timeseries/recording")
    if rec is not None and rec.shape == t.shape:
        return rec > 0
    t1, tr = attr(f, "/summary", "time_s"), attr(f, "/summary", "recorded_time_s")
    if finite(t1) and finite(tr):  # one window at the end of the run
        return t > t1 - tr + 1e-12
    return np.ones_like(t, dtype=bool)


def plot_timeseries(f, out_dir, made):
    t_ds = f["/timeseries/time"]
    t = np.asarray(t_ds, dtype=float)
    keys = [k for k in ("torque", "power", "kinetic_energy") if has(f, "/timeseries/" + k)]
    if not keys or len(t) == 0:
        return
    rec = recording_mask(f, t)
    fig, axes = plt.subplots(len(keys), 1, figsize=(8, 2.6 * len(keys)), sharex=True, squeeze=False)
    for ax, k in zip(axes[:, 0], keys):
        ds = f["/timeseries/" + k]
        y = np.asarray(ds, dtype=float)
        n = min(len(t), len(y))
        ax.plot(t[:n], y[:n], lw=0.8, label=k.replace("_", " "))
        # settling: shaded
        settle = ~rec[:n]
        if settle.any():
            edges = np.flatnonzero(np.diff(np.r_[0, settle.astype(int), 0]))
            for a, b in zip(edges[::2], edges[1::2]):
                ax.axvspan(t[a], t[min(b, n - 1)], color="0.85", gid=REF,
                           label="settling" if a == edges[0] else None)
        yr = y[:n][rec[:n] & np.isfinite(y[:n])]
        if yr.size:
            ax.axhline(yr.mean(), color="k", ls=":", lw=0.8, gid=REF,
                       label=f"mean over the record: {yr.mean():.4g} {units(ds)}")
        if k == "power":
            dem = attr(f, "/summary", "power_W")
            mor = attr(f, "/summary", "power_morrell_W")
            if finite(dem):
                ax.axhline(dem, color="C3", lw=1.0, gid=REF,
                           label=f"DEM (torque over the record): {dem:.4g} W")
            if finite(mor):
                ax.axhline(mor, color="C2", ls="--", lw=1.0, gid=REF,
                           label=f"Morrell's model (from toe and shoulder): {mor:.4g} W")
        ax.set_ylabel(label(k.replace("_", " "), ds))
        ax.legend(fontsize=7, loc="upper right")
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel(label("time", t_ds))
    axes[0, 0].set_title("Time series")
    save(fig, out_dir, "timeseries.png", made)


def plot_balls(f, out_dir, made):
    d = np.asarray(f["/balls/diameter"], dtype=float)
    count = np.asarray(f["/balls/count"], dtype=float) if has(f, "/balls/count") else None
    keep = d > 0 if count is None else (d > 0) & (count > 0)
    if keep.sum() < 1:
        return
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, per, title in ((axes[0], "per_ball", "per ball"),
                           (axes[1], "per_volume", "per unit ball volume")):
        for kind, colour in (("impact", "C0"), ("abrasion", "C1")):
            path = f"/balls/{kind}_energy_{per}"
            if not has(f, path):
                continue
            ds = f[path]
            y = np.asarray(ds, dtype=float)
            ok = keep & (y > 0)
            if not ok.any():
                continue
            ax.loglog(1000 * d[ok], y[ok], "o", color=colour, label=f"{kind} [{units(ds)}]")
            k = f["/balls"].attrs.get(f"{kind}_per_volume_exponent")
            if per == "per_volume" and k is not None and np.isfinite(k) and ok.sum() >= 2:
                lx, ly = np.log(d[ok]), np.log(y[ok])
                c = np.mean(ly - k * lx)
                xs = np.linspace(lx.min(), lx.max(), 20)
                ax.loglog(1000 * np.exp(xs), np.exp(c + k * xs), "-", color=colour, lw=0.8,
                          label=f"fit: d^{k:.2f}")
        ax.set_xlabel("ball diameter [mm]")
        ax.set_title(f"Energy {title}")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    save(fig, out_dir, "balls.png", made)


def draw_all(f, out_dir, slice_path=None):
    """Draws every picture the open file calls for into out_dir (created if missing); returns
    their paths. slice_path: a one-slice result for the 3D figures' comparison lines."""
    os.makedirs(out_dir, exist_ok=True)
    made = []
    if has(f, "/pdp/counts", "/pdp/x_edges", "/pdp/y_edges"):
        plot_pdp(f, out_dir, made)
    if has(f, "/lifters/angle_deg") and (has(f, "/lifters/force_normal")
                                         and has(f, "/lifters/force_tangential")):
        plot_lifter_forces(f, out_dir, made)
    if has(f, "/cells/s_nodes") and (has(f, "/cells/impact_energy")
                                     or has(f, "/cells/abrasion_energy")):
        plot_cell_energy(f, out_dir, made)
    if has(f, "/spectra/edges"):
        plot_spectra(f, out_dir, made)
    if "/wear" in f and isinstance(f["/wear"], h5py.Group):
        plot_profiles(f, out_dir, made)
    if axial_wear.is_3d(f):
        plot_axial(f, out_dir, made, slice_path)
    elif slice_path is not None:
        print("millwear plot: --slice: the result is not 3D (one axial cell or no wear step); "
              "the slice is not used", file=sys.stderr)
    if has(f, "/timeseries/time"):
        plot_timeseries(f, out_dir, made)
    if has(f, "/balls/diameter"):
        plot_balls(f, out_dir, made)
    return made


def open_result(path):
    """The open file, or an exit status 2 with the reason on stderr."""
    if not os.path.isfile(path):
        print(f"{path}: file not found", file=sys.stderr)
        return None
    try:
        return h5py.File(path, "r")
    except OSError as e:
        print(f"{path}: not a readable HDF5 file ({e})", file=sys.stderr)
        return None


def main(argv=None):
    p = argparse.ArgumentParser(prog="millwear plot",
                                description="Draw PNG pictures from a millwear result file.")
    p.add_argument("result", help="result file OUT.h5")
    p.add_argument("out_dir", help="folder for the PNG files (created if missing)")
    p.add_argument("--slice", metavar="SLICE.h5", default=None,
                   help="a one-slice wear result that the 3D figures compare against")
    a = p.parse_args(argv)
    f = open_result(a.result)
    if f is None:
        return 2
    if a.slice is not None and not os.path.isfile(a.slice):
        f.close()
        print(f"{a.slice}: file not found (--slice)", file=sys.stderr)
        return 2
    os.makedirs(a.out_dir, exist_ok=True)
    with f:
        made = draw_all(f, a.out_dir, a.slice)
    for m in made:
        print(m)
    if not made:
        print(f"{a.result}: none of the plotted datasets is present", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
