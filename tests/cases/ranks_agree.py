#!/usr/bin/python3
"""One whole revolution of the same mill on 1, 2 and 4 ranks agrees as docs/parallel.md §7 says.

Usage: ranks_agree.py REFERENCE.h5 OTHER.h5...

The runs are not bitwise the same (the force sums change order with the rank count, and a
granular flow amplifies the rounding), so what is compared is what a revolution measures: the
power from the drive torque and from the dissipation, the charge's mean kinetic energy and the
centre of its position density (angle and radius). Each must agree with the reference's within
the tolerance of docs/parallel.md §7; the counts (balls, steps) exactly.
"""
import math
import sys

import h5py
import numpy as np

# docs/parallel.md §7: the agreement stated there, and checked here
POWER_REL = 0.05  # power from torque, power from dissipation
KINETIC_REL = 0.05  # mean kinetic energy over the run
CENTRE_DEG = 3.0  # angle of the position density's centre
CENTRE_REL = 0.05  # its distance from the axis


def measures(path):
    with h5py.File(path, "r") as f:
        s = f["summary"].attrs
        d = f["pdp/density"][:]
        xe, ye = f["pdp/x_edges"][:], f["pdp/y_edges"][:]
        x = 0.5 * (xe[1:] + xe[:-1])
        y = 0.5 * (ye[1:] + ye[:-1])
        X, Y = np.meshgrid(x, y, indexing="ij")
        w = d / d.sum()
        cx, cy = float((w * X).sum()), float((w * Y).sum())
        return {
            "ranks": int(s["ranks"]),
            "n_particles": int(s["n_particles"]),
            "n_steps": int(s["n_steps"]),
            "power_W": float(s["power_W"]),
            "power_from_dissipation_W": float(s["power_from_dissipation_W"]),
            "kinetic_J": float(np.mean(f["timeseries/kinetic_energy"][:])),
            "centre_deg": math.degrees(math.atan2(-cx, cy)) % 360.0,
            "centre_m": math.hypot(cx, cy),
        }


def main(argv):
    if len(argv) < 3:
        print(__doc__)
        return 2
    ref = measures(argv[1])
    failed = 0
    print(f"reference {argv[1]}: {ref}")
    for path in argv[2:]:
        m = measures(path)
        print(f"{path}: {m}")

        def check(ok, what):
            nonlocal failed
            if not ok:
                failed += 1
                print(f"  FAILED {what}")

        check(m["ranks"] != ref["ranks"], "another rank count than the reference's")
        for k in ("n_particles", "n_steps"):
            check(m[k] == ref[k], f"{k} {m[k]} != {ref[k]}")
        for k, tol in (("power_W", POWER_REL), ("power_from_dissipation_W", POWER_REL),
                       ("kinetic_J", KINETIC_REL), ("centre_m", CENTRE_REL)):
            rel = abs(m[k] - ref[k]) / abs(ref[k])
            print(f"  {k}: {m[k]:.6g} against {ref[k]:.6g} ({100 * rel:.2f} %, limit "
                  f"{100 * tol:.0f} %)")
            check(rel <= tol, k)
        dang = abs((m["centre_deg"] - ref["centre_deg"] + 180.0) % 360.0 - 180.0)
        print(f"  centre_deg: {m['centre_deg']:.2f} against {ref['centre_deg']:.2f} "
              f"({dang:.2f} deg, limit {CENTRE_DEG} deg)")
        check(dang <= CENTRE_DEG, "centre_deg")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
