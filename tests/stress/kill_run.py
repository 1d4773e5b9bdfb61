#!/usr/bin/python3
"""kill -9 of a whole `millwear run` (issue 7, docs/robustness.md).

usage: kill_run.py MILLWEAR CASE WORKDIR

A tiny Moys mill (300 balls, 0.05 revolution, a checkpoint every 100 steps, a trajectory frame
every 200) runs once to the end: the reference. The same run is then started again onto the same
result file, and killed with SIGKILL at chosen moments: while a checkpoint is being written
(its .tmp exists), while the final result is being written (right after the last step's progress
line), and at random times. After every kill:
  * the result file is the previous complete result: it opens and its datasets equal the
    reference bit for bit (or, when the kill came after the rename, the new identical one);
  * the surviving checkpoint opens with its datasets intact;
  * `--resume` from it finishes, and its result (final state and the whole trajectory) equals
    the reference bit for bit.
Exit status 0 when every check passed.
"""
import glob
import os
import random
import signal
import subprocess
import sys
import time

import h5py
import numpy as np

MW, CASE, WORK = sys.argv[1], sys.argv[2], sys.argv[3]
os.makedirs(WORK, exist_ok=True)
TINY = ["--set", "charge.count=300", "--set", "run.settle_revolutions=0.02",
        "--set", "run.record_revolutions=0.03", "--set", "output.checkpoint_every=100",
        "--set", "output.trajectory_every=200"]
COMPARED = ["/particles/final/position", "/particles/final/velocity",
            "/particles/trajectory/position", "/particles/trajectory/time",
            "/cells/impact_energy", "/lifters/force_normal"]
failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what, flush=True)
    if not ok:
        failures.append(what)


def run(out, extra=(), stderr=None):
    return subprocess.Popen([MW, "run", CASE, *TINY, "-o", out, *extra],
                            stdout=subprocess.DEVNULL, stderr=stderr, text=True)


def read(path):
    with h5py.File(path, "r") as f:
        return {k: np.array(f[k]) for k in COMPARED}


def same(a, b):
    return all(np.array_equal(a[k], b[k], equal_nan=True) for k in COMPARED)


ref_path = os.path.join(WORK, "reference.h5")
out = os.path.join(WORK, "killed.h5")
ckpt = os.path.join(WORK, "killed.ckpt.h5")
t0 = time.time()
check(run(ref_path).wait() == 0, "reference run")
ref = read(ref_path)
t_run = time.time() - t0
check(ref["/particles/trajectory/position"].shape[0] > 2, "reference has trajectory frames")
for p in [out, ckpt]:
    if os.path.exists(p):
        os.remove(p)
check(run(out).wait() == 0, "first complete result")


def kill_when(proc, ready, timeout):
    """SIGKILL proc as soon as ready() is true (polled without sleeping); True if it was."""
    end = time.time() + timeout
    while time.time() < end and proc.poll() is None:
        if ready():
            proc.send_signal(signal.SIGKILL)
            proc.wait()
            return True
    proc.wait()
    return False


def after_kill(label):
    check(same(read(out), ref), f"{label}: the result file opens and equals the reference")
    if not os.path.exists(ckpt):
        check(False, f"{label}: a checkpoint survived")
        return
    with h5py.File(ckpt, "r") as f:
        step = int(f["/meta"].attrs["step"])
        ok = f["/particles/position"].shape == (300, 3) and np.isfinite(
            np.array(f["/particles/position"])).all() and "/history/ids" in f
    check(ok, f"{label}: the checkpoint (step {step}) opens, its datasets intact")
    resumed = os.path.join(WORK, "resumed.h5")
    rc = subprocess.run([MW, "run", CASE, *TINY, "-q", "--resume", ckpt, "-o", resumed]).returncode
    check(rc == 0, f"{label}: --resume from it finishes")
    if rc == 0:
        check(same(read(resumed), ref),
              f"{label}: the resumed result (final state, whole trajectory) equals the reference")


# 1. during a checkpoint write: its tmp (or the frames copy's tmp) exists
caught = False
for attempt in range(8):
    p = run(out, ["-q"])

    def tmps():  # the checkpoint's tmp, or the tmp of its frames copy (killed.ckpt.frames-*)
        return [ckpt + ".tmp"] + glob.glob(os.path.join(WORK, "killed.ckpt.frames-*.h5.tmp"))

    if kill_when(p, lambda: os.path.exists(ckpt) and any(os.path.exists(t) for t in tmps()),
                 4 * t_run + 10):
        caught = any(os.path.exists(t) for t in tmps())  # left behind: the kill hit the write
        if caught:
            after_kill(f"kill during a checkpoint write (attempt {attempt + 1})")
            break
check(caught, "a kill landed during a checkpoint write")

# 2. during the final result write: right after the progress line of the last step
p = run(out, ["--set", "output.progress_interval=0.001"], stderr=subprocess.PIPE)
killed = False
for line in p.stderr:
    if "ETA 00:00" in line and "rev 0.050/0.050" in line:
        p.send_signal(signal.SIGKILL)
        killed = True
        break
p.wait()
check(killed, "killed after the last step")
# a tmp left behind: the kill came before the rename (during the final write); none: after it
print("     the kill came " + ("before" if os.path.exists(out + ".tmp") else "after") +
      " the result's rename", flush=True)
after_kill("kill during the final result write")

# 3. at random moments (a checkpoint of an earlier try is there to resume from)
rng = random.Random(7)
for k in range(3):
    p = run(out, ["-q"])
    delay = rng.uniform(0.1, 0.9) * t_run
    time.sleep(delay)
    p.send_signal(signal.SIGKILL)
    p.wait()
    after_kill(f"kill at random, {delay:.2f} s into the run")

print(f"{len(failures)} failure(s)")
sys.exit(1 if failures else 0)
