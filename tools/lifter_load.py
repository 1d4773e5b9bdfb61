#!/usr/bin/python3
"""The load numbers of mill result files, one line each: toe and shoulder, the mean lifter forces
between them, power and energy balance.

Usage: /usr/bin/python3 tools/lifter_load.py RESULT.h5...

Per file: toe and shoulder (/summary: the mean over the lifters), the lifter force averaged over
the lifters per degree (/lifters/force_normal_mean, force_tangential_mean and the magnitude of
the two) and then over the degrees from the toe to the shoulder [N], the ball contacts a lifter
holds there per step (from /lifters/force_* and force_*_per_contact, thesis eq. 5.5), the power
from the drive torque and from the dissipation [W], and the energy balance error of the run
(docs/physics.md §4).
"""
import sys

import h5py
import numpy as np


def between(angle, values, lo, hi):
    """Mean of `values` over the degree bins whose centre lies in [lo, hi] (NaN bins left out)."""
    sel = (angle >= lo) & (angle <= hi) & np.isfinite(values)
    return float(np.mean(values[sel])) if sel.any() else float("nan")


def load(path):
    with h5py.File(path, "r") as f:
        s = f["summary"].attrs
        toe, shoulder = float(s["toe_deg"]), float(s["shoulder_deg"])
        a = f["lifters/angle_deg"][:]
        fn = f["lifters/force_normal_mean"][:]
        ft = f["lifters/force_tangential_mean"][:]
        # ball contacts per lifter and step, from each lifter's mean force per degree and its
        # mean force per contact (whichever component is the larger: the better conditioned)
        sn, st = f["lifters/force_normal"][:], f["lifters/force_tangential"][:]
        pn = f["lifters/force_normal_per_contact"][:]
        pt = f["lifters/force_tangential_per_contact"][:]
        steps = f["lifters/samples"][:].astype(float)
        with np.errstate(divide="ignore", invalid="ignore"):
            per_step = np.where(np.abs(pn) >= np.abs(pt), sn / pn, st / pt)
        per_step = np.where(np.isfinite(per_step), per_step, 0.0)
        sel = (a >= toe) & (a <= shoulder)
        contacts = float((per_step * steps)[:, sel].sum() / steps[:, sel].sum())
        return {
            "toe_deg": toe,
            "shoulder_deg": shoulder,
            "F_normal_N": between(a, fn, toe, shoulder),
            "F_tangential_N": between(a, ft, toe, shoulder),
            "F_magnitude_N": between(a, np.hypot(fn, ft), toe, shoulder),
            "contacts_per_lifter": contacts,
            "power_W": float(s["power_W"]),
            "power_from_dissipation_W": float(s["power_from_dissipation_W"]),
            "energy_balance_error": float(s["energy_balance_error"]),
            "ranks": int(s["ranks"]),
            "n_steps": int(s["n_steps"]),
        }


def main(argv):
    if len(argv) < 2:
        print(__doc__)
        return 2
    for path in argv[1:]:
        m = load(path)
        print(path + ": " + ", ".join(f"{k} {v:.6g}" for k, v in m.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
