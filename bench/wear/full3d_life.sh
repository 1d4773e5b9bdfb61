#!/usr/bin/env bash
# The full-length 3D Lethabo wear life (issue 27): cases/lethabo/full3d.toml as it is, 183 684
# balls over the 5.79 m mill, worn by the slice-calibrated Eskom law in steps of 7 215.75 h until
# its life (38.5 % of the lifter volume), on RANKS ranks; then the Lethabo slice's own life
# (cases/lethabo/slice.toml, 1 rank) to compare with, the 3D figures against it at equal age
# (`millwear plot --slice`) into cases/lethabo/full3d_*.png and the axial table.
#
#   bash bench/wear/full3d_life.sh [ranks]      (default 2; about 70 minutes here on 2 ranks)
#   MW_FULL3D_DONE=DIR bash bench/wear/full3d_life.sh [ranks]
#       skips the 3D run and reports the one in DIR (full3d.h5, stamped.log, time.txt, written
#       by a run of this script or by the same command run by hand as this script runs it)
#
# Writes bench/results/lethabo_full3d_life.csv (one row per wear step: the window's DEM wall time
# and the profile update's, power, toe, shoulder, sum V, sum V', the volume lost), bench/results/
# full3d_cell_noise.csv (the cell-energy noise against the window, full3d_report.py says how),
# bench/results/full3d_axial.csv (`millwear export --what axial`: per step and axial cell).
set -euo pipefail
export MW_BENCH_BUILD="${MW_BENCH_BUILD:-$(cd "$(dirname "$0")/../.." && pwd)/build}"
source "$(dirname "$0")/../scripts/common.sh"
RANKS="${1:-2}"
[ -x "$MILLWEAR" ] || { echo "no millwear in $BUILD: build it first" >&2; exit 1; }
BENCH_PREBUILT="+prebuilt" # this script never rebuilds
DIR="${MW_FULL3D_DONE:-$WORK/full3d}"
mkdir -p "$DIR"
before=$(load1)
if [ -z "${MW_FULL3D_DONE:-}" ]; then
    # every stderr line led by its UTC time in seconds: the report splits DEM and update time
    /usr/bin/time -v -o "$DIR/time.txt" "${MPIRUN[@]}" -np "$RANKS" "$MILLWEAR" run \
        "$REPO/cases/lethabo/full3d.toml" -o "$DIR/full3d.h5" 2>&1 |
        while IFS= read -r l; do echo "$(date -u +%s.%N) $l"; done >"$DIR/stamped.log"
fi
for f in full3d.h5 stamped.log time.txt; do
    [ -s "$DIR/$f" ] || { echo "no $DIR/$f" >&2; exit 1; }
done
"$PY" "$BENCH_DIR/wear/full3d_report.py" "$DIR/full3d.h5" "$DIR/stamped.log" "$DIR/time.txt" \
    "$(row_prefix "$before")" "$RANKS" "$RESULTS/lethabo_full3d_life.csv" \
    "$RESULTS/full3d_cell_noise.csv" "$DIR/tables.md"
SLICE="$DIR/slice.h5"
if [ ! -s "$SLICE" ]; then
    start=$(date +%s.%N)
    "$MILLWEAR" run "$REPO/cases/lethabo/slice.toml" -o "$SLICE" -q
    echo "slice: wall $(echo "$(date +%s.%N) - $start" | bc) s"
fi
FIG="$DIR/figures"
"$MILLWEAR" plot "$DIR/full3d.h5" "$FIG" --slice "$SLICE" >/dev/null
for n in loss_map section_loss energy middle_profile end_effects; do
    cp "$FIG/axial_$n.png" "$REPO/cases/lethabo/full3d_$n.png"
done
"$MILLWEAR" export "$DIR/full3d.h5" --what axial -o "$RESULTS/full3d_axial.csv"
