#!/bin/bash
# Strong scaling of millwear on the long Moys mill (mill.length = 0.23 m, 41,640 balls): 1 and
# 2 ranks (more with RANKS="1 2 4"), SETTLE untimed + STEPS timed steps through bench_mill, with
# the halo volume per step (Engine::halo_bytes_per_step(), summed over ranks) and the box bench
# (bench_step, 20,000 balls) for reference.
# usage: bench/scripts/scaling.sh [SETTLE [STEPS]]   (default 6000 3000)
# writes bench/results/scaling.csv and bench/results/scaling.txt
source "$(dirname "$0")/common.sh"
SETTLE=${1:-6000}
STEPS=${2:-3000}
RANKS=${RANKS:-"1 2"}
CASE="$REPO/cases/moys2001/mill60.toml"
CSV="$RESULTS/scaling.csv"
bench_build
csv_init "$CSV" "scene,ranks,balls,settle_steps,steps,seconds,particle_steps_per_s,rebuilds,skin_m,halo_bytes_per_step_sum,halo_bytes_per_step_max,engine_bytes_sum,peak_rss_kb_sum,pairs"
for np in $RANKS; do
    l0=$(load1)
    line=$("${MPIRUN[@]}" -np "$np" "$BENCH_MILL" "$CASE" --set mill.length=0.23 --settle "$SETTLE" --steps "$STEPS")
    echo "$(row_prefix "$l0"),long_mill,$(cut -d, -f1-13 <<<"$line")" >>"$CSV"
    echo "long mill np$np: $line"
done
for np in $RANKS; do
    l0=$(load1)
    line=$("${MPIRUN[@]}" -np "$np" "$BENCH_STEP" 20 50 1000)
    IFS=, read -r r n st sec psps rb halo <<<"$line"
    echo "$(row_prefix "$l0"),box_20000,$r,$n,100,$st,$sec,$psps,$rb,,$halo,,,," >>"$CSV"
    echo "box np$np: $line"
done
"$PY" - "$CSV" >"$RESULTS/scaling.txt" <<'PYEOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print("Strong scaling (latest rows of scaling.csv); efficiency = rate(P) / (P rate(1))")
print("%-10s %5s %8s %14s %10s %16s %s" % ("scene", "ranks", "balls", "p-steps/s", "efficiency", "halo B/step", "load before/after, commit, date"))
last = {}
for r in rows:
    last[(r["scene"], int(r["ranks"]))] = r
for (scene, p), r in sorted(last.items()):
    one = last.get((scene, 1))
    eff = float(r["particle_steps_per_s"]) / (p * float(one["particle_steps_per_s"])) if one else float("nan")
    print("%-10s %5d %8s %14s %10.2f %16s %s/%s, %s, %s" % (scene, p, r["balls"], r["particle_steps_per_s"], eff,
          r["halo_bytes_per_step_sum"], r["loadavg_1m_before"], r["loadavg_1m_after"], r["commit"], r["date_utc"]))
PYEOF
cat "$RESULTS/scaling.txt"
