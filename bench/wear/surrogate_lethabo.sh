#!/usr/bin/env bash
# The semi-empirical wear model against the DEM on the Lethabo slice (issue 28 item 1;
# docs/models.md §1, cases/lethabo/README.md "Surrogate model"):
#   1. the DEM wear life, cases/lethabo/slice.toml on RANKS ranks, timed, in the thesis' bookkeeping
#      (8 steps of one fixed W per joule of the window: BOOKKEEPING below, not the case's law);
#   2. millwear surrogate fit on its 8 steps -> cases/lethabo/surrogate.toml (coefficients, R^2),
#      timed;
#   3. the same case with wear.energies = "surrogate" (no DEM; same rate, weights, update), timed;
#   4. the two 8-step worn profiles compared (bench/wear/surrogate_compare.py).
#
#   bash bench/wear/surrogate_lethabo.sh [RANKS]      (default 2 ranks for the DEM)
# Env: DEM_H5=file reuses a DEM result of the case (step 1 skipped; its time is then its own
# /summary wall_seconds + setup_seconds, and DEM_ELAPSED=seconds the elapsed time it took, if known); MW_BENCH_BUILD (default build/) holds a built millwear;
# SURROGATE_OUT (default cases/lethabo/surrogate.toml) is where the fit goes; PNG (default
# cases/lethabo/surrogate_vs_dem.png) the profiles. Writes bench/results/surrogate_lethabo.csv
# (one row) and surrogate_lethabo.txt (the report).
set -euo pipefail
# the DEM life and the surrogate life run the same 8 steps of W = 8.885e-7 m^3/J per window joule
BOOKKEEPING=(--set wear.rate=8.885e-7 --set wear.steps=8)
export MW_BENCH_BUILD="${MW_BENCH_BUILD:-$(cd "$(dirname "$0")/../.." && pwd)/build}"
source "$(dirname "$0")/../scripts/common.sh"
RANKS="${1:-2}"
[ -x "$MILLWEAR" ] || { echo "no millwear in $BUILD: build it first" >&2; exit 1; }
BENCH_PREBUILT="+prebuilt" # this script never rebuilds
CASE="$REPO/cases/lethabo/slice.toml"
SUR_TOML="${SURROGATE_OUT:-$REPO/cases/lethabo/surrogate.toml}"
PNG="${PNG:-$REPO/cases/lethabo/surrogate_vs_dem.png}"
SUR_H5="$WORK/lethabo_surrogate.h5"
CSV="$RESULTS/surrogate_lethabo.csv"
TXT="$RESULTS/surrogate_lethabo.txt"
now() { date +%s.%N; }
before=$(load1)

if [ -n "${DEM_H5:-}" ]; then
    DEM="$DEM_H5"
    dem_elapsed="${DEM_ELAPSED:-nan}"
else
    DEM="$WORK/lethabo_dem.h5"
    t0=$(now)
    "${MPIRUN[@]}" -np "$RANKS" "$MILLWEAR" run "$CASE" -o "$DEM" -q "${BOOKKEEPING[@]}"
    dem_elapsed=$(echo "$(now) - $t0" | bc)
fi

t0=$(now)
"$MILLWEAR" surrogate fit "$DEM" -o "$SUR_TOML" >"$WORK/surrogate_fit.txt"
fit_elapsed=$(echo "$(now) - $t0" | bc)

t0=$(now)
"$MILLWEAR" run "$CASE" -o "$SUR_H5" -q "${BOOKKEEPING[@]}" --set wear.energies=surrogate \
    --set "wear.surrogate=$SUR_TOML"
sur_elapsed=$(echo "$(now) - $t0" | bc)

csv_init "$CSV" "dem_ranks,dem_elapsed_s,dem_wall_s,fit_elapsed_s,surrogate_elapsed_s,surrogate_wall_s,a,b,c,r2,r2_linear,observations,zero_energy,below_reference,abr_a,abr_b,abr_c,abr_r2,abr_r2_linear,sine_a,sine_b,sine_c,sine_d,sine_r2,dem_area_lost,surrogate_area_lost,rms_height_diff_cm,max_height_diff_cm,dem_crests_cm,surrogate_crests_cm"
{
    echo "# $(commit_sha) $(date -u +%Y-%m-%dT%H:%M:%SZ) $(cpu_model), $(nproc) cores, load $before -> $(load1)"
    cat "$WORK/surrogate_fit.txt"
    "$PY" "$BENCH_DIR/wear/surrogate_compare.py" "$DEM" "$SUR_H5" "$SUR_TOML" \
        --prefix "$(row_prefix "$before"),$RANKS,$dem_elapsed" --fit-seconds "$fit_elapsed" \
        --surrogate-seconds "$sur_elapsed" --csv "$CSV" --png "$PNG"
} | tee "$TXT"
