#!/usr/bin/env bash
# cli_study.sh LAUNCH... -- MILLWEAR WORKDIR STUDY: `millwear study` on a two-stage study (the
# second stage's lifters from the first's last wear step), run under LAUNCH (mpirun -np 2):
# the chained stage starts from the first stage's last profile bit for bit, the tables hold every
# stage and every numeric attribute of /wear/step_NNN, a rerun skips both stages, a changed
# override reruns its stage (and a change of the first stage the second, which chains from it).
set -u
launch=()
while [ "$1" != "--" ]; do launch+=("$1"); shift; done
shift
mw=$1; work=$2; study=$3
py=/usr/bin/python3
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
fail() { echo "cli_study.sh: $*"; exit 1; }
run() { "${launch[@]}" "$mw" study "$study" -o out -q "$@" 2>&1; }

out=$(run); rc=$?; echo "$out"
[ $rc -eq 0 ] || fail "first study run: exit $rc"
for f in first.h5 second.h5 study.csv steps.csv study.md study_load.png study_steps.png \
         study_profiles.png; do
  [ -s "out/$f" ] || fail "out/$f missing"
done
echo "$out" | grep -q 'stage 1/2 "first" (mill60.toml): running' || fail "stage 1 did not run"
echo "$out" | grep -q 'stage 2/2 "second" (mill60.toml, lifters from first:last): running' ||
  fail "stage 2 did not run"
"$py" - out <<'PY' || fail "the chained stage or the tables are wrong"
import csv, sys
import h5py, numpy as np
d = sys.argv[1]
with h5py.File(f"{d}/first.h5", "r") as a, h5py.File(f"{d}/second.h5", "r") as b:
    n = int(a["/wear"].attrs["steps"])
    ha = a[f"/wear/step_{n:03d}/height"][()]
    hb = b["/wear/step_000/height"][()]
    assert n == 1, n
    assert ha.shape == hb.shape and np.array_equal(ha, hb), "step_000 of second != last of first"
    assert not np.array_equal(a["/wear/step_000/height"][()], hb), "the first stage did not wear"
    names = {k for k, v in a["/wear/step_000"].attrs.items() if np.ndim(v) == 0 and
             np.issubdtype(np.asarray(v).dtype, np.number)}
    power = float(b["/summary"].attrs["power_W"])
rows = list(csv.DictReader(open(f"{d}/steps.csv")))
keys = [(r["stage"], r["step"]) for r in rows]
assert ("first", "0") in keys and ("second", "0") in keys, keys
assert {r["stage"] for r in rows} == {"first", "second"}, keys
missing = names - set(rows[0].keys())
assert not missing, f"steps.csv lacks {missing}"
st = list(csv.DictReader(open(f"{d}/study.csv")))
assert [r["stage"] for r in st] == ["first", "second"], st
assert st[1]["lifters_from"] == "first:last", st[1]
assert abs(float(st[1]["power_W"]) - power) <= 1e-9 * abs(power), (st[1]["power_W"], power)
md = open(f"{d}/study.md").read()
assert "| first |" in md and "| second |" in md, md
print("chained bit for bit; tables hold", len(names), "step attributes")
PY

# a rerun: both stages complete and unchanged, nothing runs
t0=$(stat -c %y out/first.h5 out/second.h5 | md5sum)
sleep 1
out=$(run); rc=$?; echo "$out"
[ $rc -eq 0 ] || fail "rerun: exit $rc"
[ "$(echo "$out" | grep -c ': skipped, .* is complete')" -eq 2 ] || fail "rerun did not skip both"
[ "$(stat -c %y out/first.h5 out/second.h5 | md5sum)" = "$t0" ] || fail "rerun rewrote a result"

# a changed override of the second stage reruns it alone
out=$(run --set second:run.record_revolutions=0.04); rc=$?; echo "$out"
[ $rc -eq 0 ] || fail "changed second stage: exit $rc"
echo "$out" | grep -q 'stage 1/2 "first" .*: skipped' || fail "first stage not skipped"
echo "$out" | grep -q 'stage 2/2 "second" .*: running' || fail "changed second stage not rerun"
"$py" -c "
import h5py; v = h5py.File('out/second.h5', 'r')['/provenance'].attrs['overrides']
assert 'run.record_revolutions=0.04' in (v.decode() if isinstance(v, bytes) else v)" ||
  fail "the rerun stage's provenance lacks the override"

# a changed first stage reruns the second too: its lifters come from the first
out=$(run --set first:run.record_revolutions=0.04 --set second:run.record_revolutions=0.04)
rc=$?; echo "$out"
[ $rc -eq 0 ] || fail "changed first stage: exit $rc"
echo "$out" | grep -q 'stage 1/2 "first" .*: running' || fail "changed first stage not rerun"
echo "$out" | grep -q 'stage 2/2 "second" .*: running' || fail "second stage not rerun after first"
"$py" - out <<'PY' || fail "the rerun chain is not bit for bit"
import sys, h5py, numpy as np
d = sys.argv[1]
with h5py.File(f"{d}/first.h5", "r") as a, h5py.File(f"{d}/second.h5", "r") as b:
    assert np.array_equal(a["/wear/step_001/height"][()], b["/wear/step_000/height"][()])
PY
echo "cli_study.sh: chained bit for bit, reruns skip, changed stages rerun"
