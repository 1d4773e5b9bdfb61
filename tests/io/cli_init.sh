#!/usr/bin/env bash
# cli_init.sh MILLWEAR WORKDIR: every `millwear init` template writes a case that loads, passes
# `check` without a warning and runs (tiny: 300 balls, a few hundred steps, one wear step);
# init refuses to replace a file and names the templates for an unknown one.
set -u
mw=$1; work=$2
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
fail() { echo "cli_init.sh: $*"; exit 1; }
tiny=(--set charge.count=300 --set run.settle_revolutions=0.001 --set run.record_revolutions=0.002)
for t in lab slice mill; do
  out=$("$mw" init --template "$t" -o "my_$t.toml" 2>&1) || fail "init $t: $out"
  echo "$out"
  [ -s "my_$t.toml" ] || fail "init $t wrote no my_$t.toml"
  out=$("$mw" check "my_$t.toml" 2>&1); rc=$?
  echo "$out"
  [ $rc -eq 0 ] || fail "check my_$t.toml: exit $rc"
  echo "$out" | grep -q "^particles: [1-9]" || fail "check my_$t.toml printed no ball count"
  if echo "$out" | grep -qi "warning"; then fail "check my_$t.toml warns"; fi
  case $t in
    lab) run=("${tiny[@]}") ;;
    # the Lethabo windows: 0.03 revolution lets the balls reach the lifters (tests/cases)
    *) run=(--set charge.count=300 --set run.settle_revolutions=0.01
            --set run.record_revolutions=0.02 --set wear.steps=1) ;;
  esac
  # 300 balls of the whole 3D mill leave most cells without energy, and the enforced coplanarity's
  # multiplier rounds stop at their cap: a smoke run takes that update (a real run keeps
  # wear.require_convergence = true)
  case $t in
    mill) run+=(--set wear.require_convergence=false) ;;
  esac
  out=$("$mw" run "my_$t.toml" -q "${run[@]}" 2>&1); rc=$?
  echo "$out"
  [ $rc -eq 0 ] || fail "run my_$t.toml: exit $rc"
  [ -s "my_$t.h5" ] || fail "run my_$t.toml wrote no my_$t.h5"
done
[ -s my_slice_lifter.csv ] || fail "the slice template wrote no lifter profile"
# an existing file is not replaced (exit 2, naming it), unless --force
cp my_lab.toml keep.toml
out=$("$mw" init --template lab -o my_lab.toml 2>&1); rc=$?
echo "$out"
[ $rc -eq 2 ] || fail "init over an existing file: exit $rc, wanted 2"
echo "$out" | grep -q "my_lab.toml.*exists" || fail "the refusal does not name the file"
"$mw" init --template lab -o my_lab.toml --force >/dev/null || fail "init --force failed"
# an unknown template: exit 2, with the names
out=$("$mw" init --template big 2>&1); rc=$?
echo "$out"
[ $rc -eq 2 ] || fail "unknown template: exit $rc, wanted 2"
echo "$out" | grep -q "lab, slice, mill" || fail "the refusal does not list the templates"
echo "cli_init.sh: all templates load, check and run"
