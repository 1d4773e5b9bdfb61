"""The wear along the mill of a 3D millwear result (more than one axial wear cell), for
`millwear plot` (the axial_*.png figures of tools/millwear_plot.py) and `millwear export --what
axial` (tools/millwear_export.py). Reads /wear/step_NNN/height [n+1, m+1] (heights of the wear grid
before wear step NNN + 1, and after the last step), /wear/step_NNN/s (the nodes' s, else
/cells/s_nodes), /cells/z_nodes [m+1] and /wear/step_NNN/impact_energy, abrasion_energy [n, m]
(the energies that drove wear step NNN + 1).

Definitions (docs/output.md "Export", axial table):
  cross-section of axial node column j   A_j = trapezoid rule of h[:, j] over s[:, j]
  cross-section of axial cell j          (A_j + A_{j+1}) / 2 (the bilinear grid volume of the
                                         cell over its length)
  cross-section loss after step k        A(0) - A(k) in m^2, and 1 - A(k) / A(0)
  the middle of the mill                 the centre axial cell (m odd) or the two centre cells
                                         together (m even): the cells that hold z = L / 2
  the age of height state k              /summary start_service_hours, then the service_hours
                                         of /wear/step_{k-1} (real time only: a wear law)
Two results in real time are compared at equal age (a slice's adaptive steps and a 3D run's fixed
steps end at different hours): at_hours() interpolates a result's heights linearly in the age
between the two states that bracket it.
Needs numpy and h5py only.
"""
import math
import re

import h5py
import numpy as np


def height_steps(f):
    """The /wear/step_NNN groups that hold a height, in step order."""
    if "/wear" not in f or not isinstance(f["/wear"], h5py.Group):
        return []
    return sorted((k for k in f["/wear"] if re.fullmatch(r"step_\d+", k)
                   and isinstance(f["/wear"][k], h5py.Group) and "height" in f["/wear"][k]),
                  key=lambda k: int(k[5:]))


def axial_cells(f):
    """The number of axial wear cells of the result's wear grid (0 when it has no heights)."""
    steps = height_steps(f)
    if not steps:
        return 0
    h = np.asarray(f["/wear"][steps[0]]["height"])
    return h.shape[1] - 1 if h.ndim == 2 else 0


def column_areas(h, s):
    """A_j of heights h and node positions s [n+1, m+1] for every node column j, m^2."""
    return np.array([float(np.sum(0.5 * (h[1:, j] + h[:-1, j]) * np.diff(s[:, j])))
                     for j in range(h.shape[1])])


def cell_areas(h, s):
    """The cross-section of every axial cell of heights h over s, m^2."""
    a = column_areas(h, s)
    return 0.5 * (a[:-1] + a[1:])


def state_hours(f, steps):
    """The age in service hours of every stored height state (len(steps) values), or None when
    the result has no real time (a calibrated run writes NaN hours)."""
    start = 0.0
    if "/summary" in f and "start_service_hours" in f["/summary"].attrs:
        start = float(f["/summary"].attrs["start_service_hours"])
    ages = [start]
    for k in steps[:-1]:
        a = f["/wear"][k].attrs
        if "service_hours" not in a:
            return None
        ages.append(float(a["service_hours"]))
    ages = np.array(ages)
    if not np.all(np.isfinite(ages)) or np.any(np.diff(ages) <= 0):
        return None
    return ages


def is_3d(f):
    """A 3D wear result: more than one axial cell and at least one wear step (two heights)."""
    return axial_cells(f) > 1 and len(height_steps(f)) >= 2


class Axial:
    """Heights, s and z of every stored step of a result, and the derived cross-sections."""

    def __init__(self, f):
        self.steps = height_steps(f)
        self.h = [np.asarray(f["/wear"][k]["height"], dtype=float) for k in self.steps]
        self.h = [h[:, None] if h.ndim == 1 else h for h in self.h]
        n1, m1 = self.h[0].shape
        s_nodes = np.asarray(f["/cells/s_nodes"], dtype=float) if "/cells/s_nodes" in f else None
        self.s = []
        for k, h in zip(self.steps, self.h):
            g = f["/wear"][k]
            if "s" in g and np.asarray(g["s"]).shape == h.shape:
                self.s.append(np.asarray(g["s"], dtype=float))
            elif s_nodes is not None and len(s_nodes) == n1:
                self.s.append(np.repeat(s_nodes[:, None], m1, axis=1))
            else:
                self.s.append(np.repeat(np.arange(n1, dtype=float)[:, None], m1, axis=1))
        if "/cells/z_nodes" in f and len(f["/cells/z_nodes"]) == m1:
            self.z = np.asarray(f["/cells/z_nodes"], dtype=float)
        else:
            self.z = np.arange(m1, dtype=float)
        self.m = m1 - 1
        self.hours = state_hours(f, self.steps)
        self.energy = {}
        for key in ("impact_energy", "abrasion_energy"):
            per = []
            for k in self.steps:
                g = f["/wear"][k]
                e = np.asarray(g[key], dtype=float) if key in g else None
                per.append(e.reshape(n1 - 1, -1) if e is not None and e.size == (n1 - 1) * self.m
                           else None)
            self.energy[key] = per

    def column_area(self, k):
        """A_j of step k for every node column j, m^2 (trapezoid rule over the column's s)."""
        return column_areas(self.h[k], self.s[k])

    def cell_area(self, k):
        """The cross-section of every axial cell of step k, m^2."""
        return cell_areas(self.h[k], self.s[k])

    def section_loss(self, k):
        """(area lost m^2, fraction lost) of every axial cell after step k, against step 0."""
        a0, ak = self.cell_area(0), self.cell_area(k)
        with np.errstate(invalid="ignore", divide="ignore"):
            frac = np.where(a0 != 0, 1.0 - ak / a0, math.nan)
        return a0 - ak, frac

    def cell_height_loss(self, k):
        """The mean height loss h(0) - h(k) of every axial cell: the mean over the nodes of its two
        node columns, m."""
        d = self.h[0] - self.h[k]
        col = d.mean(axis=0)
        return 0.5 * (col[:-1] + col[1:])

    def middle_cells(self):
        """The axial cells at the middle of the mill: the centre one, or the two centre ones."""
        m = self.m
        return [m // 2] if m % 2 else [m // 2 - 1, m // 2]

    def middle_profile(self, k):
        """(s, h) of the middle of the mill at step k: the mean profile of the middle cells (each
        cell the mean of its two node columns)."""
        w = np.zeros(self.m + 1)
        for j in self.middle_cells():
            w[j] += 0.5
            w[j + 1] += 0.5
        w /= w.sum()
        return self.s[k] @ w, self.h[k] @ w

    def mean_profile(self, k):
        """(s, h) averaged over all node columns (a slice: its one cell)."""
        return self.s[k].mean(axis=1), self.h[k].mean(axis=1)

    def middle_loss(self, k):
        """The middle cells' cross-section fraction lost after step k."""
        a0, ak = self.cell_area(0), self.cell_area(k)
        c = self.middle_cells()
        return 1.0 - ak[c].sum() / a0[c].sum()

    def section_loss_whole(self, k):
        """The whole grid's cross-section fraction lost after step k (the mean over the length)."""
        w = np.diff(self.z)
        a0, ak = self.cell_area(0), self.cell_area(k)
        return 1.0 - float((ak * w).sum() / (a0 * w).sum())

    def at_hours(self, t):
        """(s, h) of the grid at age t in service hours, interpolated linearly between the two
        stored states that bracket t; None without real time or outside the run's ages (0.1 %
        of the last age of tolerance at either end)."""
        if self.hours is None:
            return None
        tol = 1e-3 * max(abs(self.hours[-1]), 1.0)
        if t < self.hours[0] - tol or t > self.hours[-1] + tol:
            return None
        t = min(max(t, self.hours[0]), self.hours[-1])
        i = int(np.searchsorted(self.hours, t, side="right")) - 1
        i = min(max(i, 0), len(self.hours) - 2)
        w = (t - self.hours[i]) / (self.hours[i + 1] - self.hours[i])
        return ((1 - w) * self.s[i] + w * self.s[i + 1], (1 - w) * self.h[i] + w * self.h[i + 1])

    def section_loss_whole_at(self, t):
        """section_loss_whole() at age t (at_hours()), or None."""
        r = self.at_hours(t)
        if r is None:
            return None
        s, h = r
        w = np.diff(self.z)
        a0, at = self.cell_area(0), cell_areas(h, s)
        return 1.0 - float((at * w).sum() / (a0 * w).sum())

    def mean_profile_at(self, t):
        """mean_profile() at age t (at_hours()), or None."""
        r = self.at_hours(t)
        return None if r is None else (r[0].mean(axis=1), r[1].mean(axis=1))

    def window_near(self, t):
        """The index of the wear step whose window started nearest to age t, among the steps
        with energies; None without real time."""
        if self.hours is None:
            return None
        have = [k for k in range(len(self.steps) - 1) if self.energy["impact_energy"][k] is not None]
        return min(have, key=lambda k: abs(self.hours[k] - t)) if have else None
