#!/usr/bin/env bash
# The 3D figures of the shortened 3D Lethabo wear run (lethabo3d_wear.sh, run it first) against
# the Lethabo slice with the same short windows: cases/lethabo/slice.toml with settle 0.25 and
# record 0.25 revolution and 3 wear steps calibrated like the 3D run's (target 3/8 of 38.5 %,
# a_impact 1, a_abrasion 0.1: the case's wear.law and [wear.life] need real time, which a
# calibrated run has not, so the derived case drops them). Writes $WORK/lethabo_slice_short.toml
# and .h5, then `millwear plot` of the 3D result with --slice into cases/lethabo/axial3d_*.png and
# `millwear export --what axial` into $WORK/wear_lethabo3d_axial.csv.
#
#   bash bench/wear/lethabo3d_figures.sh
set -euo pipefail
export MW_BENCH_BUILD="${MW_BENCH_BUILD:-$(cd "$(dirname "$0")/../.." && pwd)/build-wear}"
source "$(dirname "$0")/../scripts/common.sh"
[ -x "$MILLWEAR" ] || { echo "no millwear in $BUILD: build it first" >&2; exit 1; }
R3D="$WORK/wear_lethabo3d.h5"
[ -f "$R3D" ] || { echo "no $R3D: run bench/wear/lethabo3d_wear.sh first" >&2; exit 1; }
CASE="$WORK/lethabo_slice_short.toml"
SLICE="$WORK/lethabo_slice_short.h5"
sed -e "s#\"../../mesh/lethabo/unworn.csv\"#\"$REPO/mesh/lethabo/unworn.csv\"#" \
    -e 's#^law = .*#a_impact = 1.0\na_abrasion = 0.1\ntarget_area_fraction = 0.144375#' \
    -e '/^\[wear.life\]/d' -e '/^area_fraction = /d' \
    -e 's#^steps = 40 .*#steps = 3#' \
    -e 's#^settle_revolutions = 2 .*#settle_revolutions = 0.25#' \
    -e 's#^record_revolutions = 1 .*#record_revolutions = 0.25#' \
    "$REPO/cases/lethabo/slice.toml" >"$CASE"
start=$(date +%s.%N)
"$MILLWEAR" run "$CASE" -o "$SLICE" -q
echo "slice: wall $(echo "$(date +%s.%N) - $start" | bc) s"
FIG="$WORK/lethabo3d_figures"
"$MILLWEAR" plot "$R3D" "$FIG" --slice "$SLICE" >/dev/null
for n in loss_map section_loss energy middle_profile end_effects; do
    cp "$FIG/axial_$n.png" "$REPO/cases/lethabo/axial3d_$n.png"
done
"$MILLWEAR" export "$R3D" --what axial -o "$WORK/wear_lethabo3d_axial.csv"
