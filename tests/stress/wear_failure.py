#!/usr/bin/python3
"""A failed wear step from the command line loses nothing (issue 27, docs/robustness.md).

usage: wear_failure.py MILLWEAR CASE WORKDIR

A tiny Moys mill (300 balls, 2 wear steps of 0.01 + 0.02 revolution) runs with the TAO solver
allowed no iteration (wear.objective.tao.tao_max_it = 0), so its first profile update does not
converge. The run must exit 1 with a message naming the wear step and leave:
  * OUT.h5: the result so far, /wear failed_step = 1, the first window's energies;
  * OUT.ckpt.h5: the checkpoint at the start of that step (step 0);
  * OUT.failed.h5: the attempted update, converged = 0 and TAO's reason.
`--resume OUT.ckpt.h5` with the solver's iterations back (a changed [wear] setting) must then
finish both steps and end where the uninterrupted run ends, bit for bit.
Exit status 0 when every check passed.
"""
import os
import subprocess
import sys

import h5py
import numpy as np

MW, CASE, WORK = sys.argv[1], sys.argv[2], sys.argv[3]
os.makedirs(WORK, exist_ok=True)
TINY = ["--set", "charge.count=300", "--set", "run.settle_revolutions=0.01",
        "--set", "run.record_revolutions=0.02", "--set", "wear.steps=2",
        "--set", "wear.target_area_fraction=0.1", "-q"]
failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what, flush=True)
    if not ok:
        failures.append(what)


def run(out, *extra):
    p = subprocess.run([MW, "run", CASE, *TINY, "-o", out, *extra], stdout=subprocess.DEVNULL,
                       stderr=subprocess.PIPE, text=True)
    print(p.stderr, end="", flush=True)
    return p.returncode, p.stderr


def remove(out):
    stem = out[:-3]
    for p in (out, stem + ".ckpt.h5", stem + ".failed.h5"):
        if os.path.exists(p):
            os.remove(p)


ref = os.path.join(WORK, "reference.h5")
remove(ref)
rc, _ = run(ref)
check(rc == 0, "the uninterrupted run finishes")

out = os.path.join(WORK, "failed.h5")
stem = out[:-3]
remove(out)
rc, err = run(out, "--set", "wear.objective.tao.tao_max_it=0")
check(rc == 1, f"a non-converged update exits 1 (got {rc})")
check("wear step 1 of 2 failed at its profile update: the profile update did not converge" in err,
      "the message names the wear step and the reason")
check(f"--resume {stem}.ckpt.h5" in err, "the message names the checkpoint to resume")
with h5py.File(out, "r") as f:
    check(f["/wear"].attrs["failed_step"] == 1 and f["/wear"].attrs["steps"] == 0,
          "the result marks wear step 1 as failed, none completed")
    check(np.sum(f["/wear/step_000/impact_energy"][()]) > 0,
          "the result holds the failed step's energies")
with h5py.File(stem + ".ckpt.h5", "r") as f:
    check(f["/meta"].attrs["loop_step"] == 0, "the checkpoint is the start of wear step 1")
with h5py.File(stem + ".failed.h5", "r") as f:
    u = f["/update"]
    check(u.attrs["converged"] == 0 and "DIVERGED" in str(u.attrs["converged_reason"]),
          "the failed update records TAO's reason")
    check(u["height_attempted"].shape == u["height_before"].shape,
          "the failed update holds the attempted profile")

rc, _ = run(out, "--resume", stem + ".ckpt.h5")
check(rc == 0, f"--resume with the solver's default iterations finishes (got {rc})")
with h5py.File(out, "r") as a, h5py.File(ref, "r") as b:
    check(a["/wear"].attrs["steps"] == 2 and "failed_step" not in a["/wear"].attrs,
          "the resumed result has both wear steps")
    for d in ["/wear/step_002/height", "/wear/step_001/impact_energy", "/cells/impact_energy",
              "/particles/final/position"]:
        check(np.array_equal(a[d][()], b[d][()]), f"{d} is the uninterrupted run's, bit for bit")

print("FAILED: " + "; ".join(failures) if failures else "all checks passed")
sys.exit(1 if failures else 0)
