#!/usr/bin/env python3
"""millwear export OUT.h5 --what lifters|cells|profiles|summary|wear|axial -o FILE.csv

Writes one table of a millwear result file as CSV (comma-separated, one header row, units in the
column names, NaN for a value not recorded), for spreadsheets and pandas
(pandas.read_csv("lifters.csv")). The tables (docs/output.md "Export"):

  lifters   one row per degree of lifter angle: the mean and sd over lifters of the normal and
            tangential force, the pooled curve, the lifters recorded in that degree, and each
            lifter's normal and tangential force
  cells     one row per wear cell of the lifter surface (mean over lifters, last record window):
            s and z range, area, impact and abrasion energy and their values per m^2; then one
            row for each face (leading, trailing) from /facets
  profiles  one row per profile node (i, j): s, and the height before each wear step and after
            the last (/wear/step_NNN); without wear steps the heights of /cells/height
  summary   one row per attribute of /summary, /energy (and its groups) and /provenance:
            group, name, value, units
  wear      one row per wear step: every attribute of /wear/step_NNN (the table against lifter
            age, in the columns of the run's OUT.wear.csv), and the sums of the predicted and
            removed volumes
  axial     one row per wear step and axial cell j of a 3D result (more than one axial cell):
            z range, the cell's cross-section after the step, the cross-section lost since the
            unworn profile (m^2 and fraction), the mean height loss, and the mean impact and
            abrasion energy per wear cell that drove the step (tools/axial_wear.py)

Exit status: 0 done, 2 bad input (missing or not HDF5, or the table is not in the file).
"""
import argparse
import csv
import math
import os
import re
import sys
import warnings

try:
    import numpy as np
    import h5py
except ImportError as e:  # pragma: no cover - environment problem
    print(f"millwear export: {e} (Debian: apt-get install python3-numpy python3-h5py)",
          file=sys.stderr)
    sys.exit(1)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import axial_wear  # noqa: E402  (the wear along the mill)


class BadInput(Exception):
    pass


def text(v):
    if isinstance(v, bytes):
        return v.decode("utf-8", "replace")
    if isinstance(v, np.ndarray) and v.size == 1:
        return text(v.item())
    if isinstance(v, (np.floating, float)):
        return repr(float(v))
    if isinstance(v, np.integer):
        return str(int(v))
    return str(v)


def need(f, *paths):
    for p in paths:
        if p not in f:
            raise BadInput(f"{f.filename}: {p} is not in the file")


def lifters(f):
    need(f, "/lifters/angle_deg", "/lifters/force_normal", "/lifters/force_tangential")
    ang = np.asarray(f["/lifters/angle_deg"], dtype=float)
    fn = np.atleast_2d(np.asarray(f["/lifters/force_normal"], dtype=float))
    ft = np.atleast_2d(np.asarray(f["/lifters/force_tangential"], dtype=float))
    nl = fn.shape[0]

    def col(name, fallback):
        return np.asarray(f[name], dtype=float) if name in f else fallback

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", category=RuntimeWarning)  # all-NaN degrees
        cols = [
            ("angle_deg", ang),
            ("force_normal_mean_N", col("/lifters/force_normal_mean", np.nanmean(fn, 0))),
            ("force_normal_sd_N", col("/lifters/force_normal_sd", np.nanstd(fn, 0, ddof=1))),
            ("force_tangential_mean_N", col("/lifters/force_tangential_mean", np.nanmean(ft, 0))),
            ("force_tangential_sd_N", col("/lifters/force_tangential_sd",
                                          np.nanstd(ft, 0, ddof=1))),
            ("force_normal_pooled_N", col("/lifters/force_normal_pooled", np.full(len(ang), math.nan))),
            ("force_tangential_pooled_N", col("/lifters/force_tangential_pooled",
                                              np.full(len(ang), math.nan))),
            ]
    if "/lifters/samples" in f:
        cols.append(("lifters_recorded", (np.asarray(f["/lifters/samples"]) > 0).sum(axis=0)))
    for k in range(nl):
        cols.append((f"lifter_{k:02d}_normal_N", fn[k]))
        cols.append((f"lifter_{k:02d}_tangential_N", ft[k]))
    return [c[0] for c in cols], list(zip(*[c[1] for c in cols]))


def cells(f):
    need(f, "/cells/s_nodes", "/cells/impact_energy", "/cells/abrasion_energy")
    s = np.asarray(f["/cells/s_nodes"], dtype=float)
    z = np.asarray(f["/cells/z_nodes"], dtype=float) if "/cells/z_nodes" in f else np.array([0, 1.0])
    E_i = np.atleast_2d(np.asarray(f["/cells/impact_energy"], dtype=float))
    E_a = np.atleast_2d(np.asarray(f["/cells/abrasion_energy"], dtype=float))
    if E_i.shape[0] != len(s) - 1:
        E_i, E_a = E_i.T, E_a.T
    n, m = E_i.shape
    A = np.asarray(f["/cells/area"], dtype=float) if "/cells/area" in f else np.full((n, m), math.nan)
    header = ["surface", "i", "j", "s_from_m", "s_to_m", "z_from_m", "z_to_m", "area_m2",
              "impact_energy_J", "abrasion_energy_J", "impact_energy_J_m2", "abrasion_energy_J_m2"]
    rows = []
    for i in range(n):
        for j in range(m):
            a = A[i, j]
            per = (lambda e: e / a if a > 0 else math.nan)
            rows.append(["top", i, j, s[i], s[i + 1], z[j], z[j + 1] if j + 1 < len(z) else math.nan,
                         a, E_i[i, j], E_a[i, j], per(E_i[i, j]), per(E_a[i, j])])
    if all(p in f for p in ("/facets/cell", "/facets/lifter", "/facets/area")):
        cell = np.atleast_2d(np.asarray(f["/facets/cell"]))
        lifter = np.asarray(f["/facets/lifter"])
        area = np.asarray(f["/facets/area"], dtype=float)
        fi = np.asarray(f["/facets/impact_energy"], dtype=float)
        fa = np.asarray(f["/facets/abrasion_energy"], dtype=float)
        nl = max(1, len(set(lifter[lifter >= 0].tolist())))
        for face, i in (("leading face", -1), ("trailing face", n)):
            sel = (lifter >= 0) & (cell[:, 0] == i)
            a = area[sel].sum()
            if a <= 0:
                continue
            rows.append([face, i, "", s[0] if i < 0 else s[-1], s[0] if i < 0 else s[-1],
                         z[0], z[-1], a / nl, fi[sel].sum() / nl, fa[sel].sum() / nl,
                         fi[sel].sum() / a, fa[sel].sum() / a])
    return header, rows


def wear_steps(f):
    if "/wear" not in f:
        return []
    return sorted((k for k in f["/wear"] if re.fullmatch(r"step_\d+", k)
                   and isinstance(f["/wear"][k], h5py.Group)), key=lambda k: int(k[5:]))


def profiles(f):
    steps = [k for k in wear_steps(f) if "height" in f["/wear"][k]]
    if steps:
        hs = [np.atleast_2d(np.asarray(f["/wear"][k]["height"], dtype=float)) for k in steps]
        ss = [np.asarray(f["/wear"][k]["s"], dtype=float) if "s" in f["/wear"][k] else None
              for k in steps]
        names = [k for k in steps]
    elif "/cells/height" in f:
        hs = [np.atleast_2d(np.asarray(f["/cells/height"], dtype=float))]
        ss = [None]
        names = ["now"]
    else:
        raise BadInput(f"{f.filename}: neither /wear/step_NNN/height nor /cells/height is in the file")
    s_nodes = np.asarray(f["/cells/s_nodes"], dtype=float) if "/cells/s_nodes" in f else None
    z_nodes = np.asarray(f["/cells/z_nodes"], dtype=float) if "/cells/z_nodes" in f else None
    n1, m1 = hs[0].shape
    moving = any(s is not None and s.shape == hs[0].shape and not np.allclose(s, ss[0])
                 for s in ss if s is not None)
    header = ["i", "j", "s_m", "z_m"]
    for k, name in enumerate(names):
        if moving:
            header.append(f"s_{name}_m")
        header.append(f"height_{name}_m")
    rows = []
    for i in range(n1):
        for j in range(m1):
            s0 = ss[0][i, j] if ss[0] is not None and ss[0].shape == hs[0].shape else (
                s_nodes[i] if s_nodes is not None and len(s_nodes) == n1 else math.nan)
            z0 = z_nodes[j] if z_nodes is not None and len(z_nodes) == m1 else math.nan
            row = [i, j, s0, z0]
            for h, s in zip(hs, ss):
                if moving:
                    row.append(s[i, j] if s is not None else math.nan)
                row.append(h[i, j] if h.shape == hs[0].shape else math.nan)
            rows.append(row)
    return header, rows


def summary(f):
    rows = []

    def attrs_of(name):
        g = f[name]
        for k in sorted(g.attrs):
            if k.endswith("_units"):
                continue
            u = g.attrs.get(k + "_units", b"")
            rows.append([name, k, text(g.attrs[k]), text(u)])

    for grp in ("/summary", "/energy", "/charge", "/kinematics", "/provenance"):
        if grp in f:
            attrs_of(grp)
            for sub in sorted(f[grp]) if isinstance(f[grp], h5py.Group) else []:
                if isinstance(f[grp][sub], h5py.Group):
                    attrs_of(f"{grp}/{sub}")
    if not rows:
        raise BadInput(f"{f.filename}: no /summary in the file")
    return ["group", "name", "value", "units"], rows


def in_order_sum(values):
    """The sum of the values that are not NaN, added one by one in file order (as the run adds
    them for OUT.wear.csv, so the two tables agree to the last digit)."""
    total = 0.0
    for x in np.asarray(values, dtype=float).ravel():
        if not math.isnan(x):
            total += float(x)
    return total


def wear(f):
    steps = [k for k in wear_steps(f) if len(f["/wear"][k].attrs)]
    if not steps:
        raise BadInput(f"{f.filename}: no wear steps (/wear/step_NNN) in the file: the run had "
                       f"no [wear] cycle")
    names = []
    # the run's own column order (the columns of OUT.wear.csv), else the attributes as listed
    order = f["/wear"].attrs.get("table_columns")
    if order is not None:
        order = order.decode() if isinstance(order, bytes) else str(order)
        names = [c for c in order.split(",")
                 if c not in ("step", "predicted_volume_m3", "removed_volume_m3")]
    for k in steps:
        for a in f["/wear"][k].attrs:
            if not a.endswith("_units") and a not in names:
                names.append(a)
    header = ["step"] + names + ["predicted_volume_m3", "removed_volume_m3"]
    rows = []
    for k in steps:
        g = f["/wear"][k]
        row = [int(k[5:]) + 1]
        for a in names:
            row.append(g.attrs[a] if a in g.attrs else "")
        for d in ("predicted_volume", "removed_volume"):
            row.append(in_order_sum(g[d]) if d in g else math.nan)
        rows.append(row)
    return header, rows


def axial(f):
    if axial_wear.axial_cells(f) < 2:
        raise BadInput(f"{f.filename}: not a 3D wear result: the axial table needs more than one "
                       f"axial cell (/wear/step_NNN/height with 3 or more node columns)")
    if not axial_wear.is_3d(f):
        raise BadInput(f"{f.filename}: no completed wear step (one /wear/step_NNN/height only)")
    ax = axial_wear.Axial(f)
    header = ["step", "j", "z_from_m", "z_to_m", "z_m", "section_area_m2", "section_loss_m2",
              "section_loss_fraction", "mean_height_loss_m", "impact_energy_mean_J",
              "abrasion_energy_mean_J"]
    rows = []
    for k in range(1, len(ax.steps)):
        area = ax.cell_area(k)
        lost, frac = ax.section_loss(k)
        dh = ax.cell_height_loss(k)
        e = {key: ax.energy[key][k - 1] for key in ("impact_energy", "abrasion_energy")}
        for j in range(ax.m):
            row = [int(ax.steps[k][5:]), j, ax.z[j], ax.z[j + 1], 0.5 * (ax.z[j] + ax.z[j + 1]),
                   area[j], lost[j], frac[j], dh[j]]
            for key in ("impact_energy", "abrasion_energy"):
                row.append(float(np.mean(e[key][:, j])) if e[key] is not None else math.nan)
            rows.append(row)
    return header, rows


TABLES = {"lifters": lifters, "cells": cells, "profiles": profiles, "summary": summary,
          "wear": wear, "axial": axial}


def cell_text(v):
    if isinstance(v, np.ndarray) and v.size == 1:
        v = v.item()
    if isinstance(v, (float, np.floating)):
        return "NaN" if math.isnan(v) else repr(float(v))
    return text(v)


def main(argv=None):
    p = argparse.ArgumentParser(prog="millwear export",
                                description="Write a table of a millwear result file as CSV.")
    p.add_argument("result")
    p.add_argument("--what", required=True, choices=sorted(TABLES))
    p.add_argument("-o", "--output", required=True)
    a = p.parse_args(argv)
    if not os.path.isfile(a.result):
        print(f"{a.result}: file not found", file=sys.stderr)
        return 2
    try:
        f = h5py.File(a.result, "r")
    except OSError as e:
        print(f"{a.result}: not a readable HDF5 file ({e})", file=sys.stderr)
        return 2
    try:
        with f:
            header, rows = TABLES[a.what](f)
    except BadInput as e:
        print(f"millwear export: {e}", file=sys.stderr)
        return 2
    tmp = a.output + ".tmp"
    with open(tmp, "w", newline="") as out:
        w = csv.writer(out)
        w.writerow(header)
        for r in rows:
            w.writerow([cell_text(v) for v in r])
    os.replace(tmp, a.output)
    print(f"{a.output}: {len(rows)} rows of {a.what}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
