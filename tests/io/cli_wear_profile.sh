#!/usr/bin/env bash
# cli_wear_profile.sh MILLWEAR WORKDIR CASE: the heights `millwear wear` writes are a case's
# lifters.profile (`check` builds the worn lifter), and a case's profile file is its input.
set -u
mw=$1; work=$2; case=$3
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
fail() { echo "cli_wear_profile.sh: $*"; exit 1; }
# the Moys square lifter as a case gives it (mm), five nodes; energies of its four cells
printf 's_mm,h_mm\n0,22\n5.5,22\n11,22\n16.5,22\n22,22\n' >profile.csv
printf 'impact,abrasion\n4,1\n3,1\n2,1\n1,1\n' >energy.csv
out=$("$mw" wear profile.csv --energy-csv energy.csv --length 0.023 --rate 2e-8 -o worn.csv 2>&1)
rc=$?; echo "$out"
[ $rc -eq 0 ] || fail "wear: exit $rc"
head -1 worn.csv | grep -q '^s,y_old,y_new$' || fail "worn.csv header: $(head -1 worn.csv)"
out=$("$mw" check "$case" --set lifters.profile="$work/worn.csv" 2>&1); rc=$?
echo "$out"
[ $rc -eq 0 ] || fail "check with the worn profile: exit $rc"
echo "$out" | grep -q "lifters: 12 x profile .*worn.csv" || fail "check did not build the worn profile"
# and the worn profile is the next wear step's input
"$mw" wear worn.csv --energy-csv energy.csv --length 0.023 --rate 2e-8 -o worn2.csv >/dev/null ||
  fail "wear from worn.csv failed"
echo "cli_wear_profile.sh: the wear output is a profile, and a profile the wear input"
