#!/usr/bin/env bash
# The 3D profile update on a real full-length energy map with coplanarity enforce, penalty (a
# sweep of weights) and off (issue 27 item 4): Sum V'/Sum V, the largest coplanarity residual,
# the axial shape the update allows (the end columns' depth against the middle third's, beside
# the energy's), the non-separable part of the depth, the axial roughness, the odd-even mode of the
# depth along z and the solve time; then the axial smoothing delta with enforce, and the
# grid-relative axial smoothing kappa (the default 0.1 also with penalty and off).
#
#   bash bench/wear/coplanarity_3d.sh
# One wear step of the case's 8 (W calibrated so that 8 such steps remove 38.5 % of the lifter
# volume), wear.y_min = -0.03 m as the case. Needs a built millwear in $MW_BENCH_BUILD (default
# build); writes bench/results/coplanarity_3d.csv (a row per solve).
set -euo pipefail
export MW_BENCH_BUILD="${MW_BENCH_BUILD:-$(cd "$(dirname "$0")/../.." && pwd)/build}"
source "$(dirname "$0")/../scripts/common.sh"
[ -x "$MILLWEAR" ] || { echo "no millwear in $BUILD: build it first" >&2; exit 1; }
BENCH_PREBUILT="+prebuilt" # this script never rebuilds
MAP="$REPO/tests/optimise/data/lethabo_full3d_cells.csv"
HERE="$(dirname "$0")"
CSV="$RESULTS/coplanarity_3d.csv"
csv_init "$CSV" "coplanarity,weight,wall_s,tao_reason,sum_V_m3,sum_Vprime_m3,max_residual_m,max_depth_mm,mean_depth_mm,depth_first_over_mid,depth_last_over_mid,energy_first_over_mid,energy_last_over_mid,non_separable_max_mm,axial_second_difference_max_mm,odd_even_over_mean_depth,delta,axial_smoothing"
"$PY" "$HERE/coplanarity_3d.py" inputs "$MAP" "$WORK"
# COPLANARITY[:WEIGHT][/DELTA][%KAPPA]: delta (default 10, the thesis') and the grid-relative
# axial smoothing kappa (wear.objective.axial_smoothing; 0 unless given, the thesis' objective;
# the default is 0.1, docs/wear.md)
for mode in enforce penalty:1 penalty:100 penalty:10000 penalty:1000000 off \
    enforce/1000 enforce/10000 enforce/100000 enforce/1000000 enforce/10000000 \
    enforce%0.01 enforce%0.1 enforce%1 penalty:10000%0.1 off%0.1; do
    delta=10
    kappa=0
    if [[ $mode == *%* ]]; then
        kappa=${mode#*%}
        mode=${mode%\%*}
    fi
    if [[ $mode == */* ]]; then
        delta=${mode#*/}
        mode=${mode%/*}
    fi
    cop=${mode%%:*}
    weight=""
    extra=(--delta "$delta" --axial-smoothing "$kappa")
    if [ "$cop" = penalty ]; then
        weight=${mode#*:}
        extra+=(--coplanarity-weight "$weight")
    fi
    before=$(load1)
    start=$(date +%s.%N)
    "$MILLWEAR" wear "$WORK/heights3d.csv" --energy-csv "$WORK/energy.csv" -o "$WORK/new.csv" \
        --target-area-fraction 0.385 --steps 8 --y-min -0.03 --coplanarity "$cop" "${extra[@]}" \
        >"$WORK/wear.log" 2>&1
    wall=$(echo "$(date +%s.%N) - $start" | bc)
    reason=$(sed -n 's/^TAO: \([A-Z_]*\).*/\1/p' "$WORK/wear.log")
    sums=$(sed -n 's/^sum V = \([^ ]*\) m^3, sum V. = \([^ ]*\) m^3.*/\1,\2/p' "$WORK/wear.log")
    res=$(sed -n 's/^max coplanarity residual = \([^ ]*\) m/\1/p' "$WORK/wear.log")
    meas=$("$PY" "$HERE/coplanarity_3d.py" measure "$MAP" "$WORK/new.csv")
    echo "$(row_prefix "$before"),$cop,$weight,$wall,$reason,$sums,$res,$meas,$delta,$kappa" | tee -a "$CSV"
done
