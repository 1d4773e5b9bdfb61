#!/bin/bash
# What `millwear check` estimates against what a run takes: for each case (short windows by
# --set, one wear step), `check` then `run` right after it (the machine is shared: the same
# load for both), on 1 rank (and RANKS2=1: also 2 ranks for the full Lethabo mill). Columns: the
# estimated run time and peak memory per rank (check's model), the run's wall time (the whole
# command, under /usr/bin/time -v) and its peak RSS (the largest process).
# usage: MW_BENCH_BUILD=build MW_BENCH_NOBUILD=1 bench/scripts/check_estimate.sh
# (SUMMARY_ONLY=1: only the tables from the CSV files)
# writes bench/results/check_estimate.csv and bench/results/check_estimate.txt
source "$(dirname "$0")/common.sh"
CSV="$RESULTS/check_estimate.csv"
CSV2="$RESULTS/check_tumbling.csv"
bench_build
csv_init "$CSV2" "case,ranks,balls,steps,check_rate_per_rank,run_rate_per_rank,run_over_check"
csv_init "$CSV" "case,ranks,balls,steps,estimated_s,wall_s,wall_over_estimate,estimated_peak_mib,peak_rss_mib,rss_over_estimate"
C="$REPO/cases"
one() { # name ranks case overrides...
    local name=$1 ranks=$2 case=$3; shift 3
    local mpi=()
    [ "$ranks" -gt 1 ] && mpi=("${MPIRUN[@]}" -np "$ranks")
    local l0; l0=$(load1)
    "${mpi[@]}" "$MILLWEAR" check "$case" "$@" >"$WORK/check.txt"
    local est mem balls
    est=$(sed -n 's/^estimated run time: .* (\([0-9.e+]*\) s).*/\1/p' "$WORK/check.txt")
    mem=$(sed -n 's/^memory estimate: \([0-9.]*\) MiB per rank.*/\1/p' "$WORK/check.txt")
    [ -n "$mem" ] || mem=$(sed -n 's/^memory estimate: \([0-9.]*\) GiB per rank.*/\1/p' "$WORK/check.txt" |
                           awk '{print $1 * 1024}')
    balls=$(sed -n 's/^particles: //p' "$WORK/check.txt")
    local t0 t1; t0=$(date +%s.%N)
    peak_rss_kb "${mpi[@]}" "$MILLWEAR" run "$case" -q -o "$WORK/estimate_$name.h5" "$@" >/dev/null
    t1=$(date +%s.%N)
    local rss; rss=$(cat "$WORK/last_rss_kb")
    local steps; steps=$(h5attr "$WORK/estimate_$name.h5" n_steps)
    "$PY" - "$(row_prefix "$l0")" "$name" "$ranks" "$balls" "$steps" "$est" "$t0" "$t1" "$mem" "$rss" >>"$CSV" <<'PYEOF'
import sys
pre, name, ranks, balls, steps, est, t0, t1, mem, rss = sys.argv[1:]
wall = float(t1) - float(t0)
rss_mib = float(rss) / 1024
print("%s,%s,%s,%s,%s,%.4g,%.4g,%.3f,%s,%.1f,%.3f" % (pre, name, ranks, balls, steps, float(est), wall,
      wall / float(est), mem, rss_mib, rss_mib / float(mem)))
PYEOF
    tail -1 "$CSV"
}
W1=(--set wear.steps=1)
if [ "${SUMMARY_ONLY:-0}" != 1 ]; then
one moys60 1 "$C/moys2001/mill60.toml" --set run.settle_revolutions=0.1 --set run.record_revolutions=0.05
one valderrama 1 "$C/valderrama1996/no_deflector.toml" "${W1[@]}" --set run.settle_revolutions=0.05 --set run.record_revolutions=0.05
one lethabo_slice 1 "$C/lethabo/slice.toml" "${W1[@]}" --set run.settle_revolutions=0.5 --set run.record_revolutions=0.5
one matimba_slice 1 "$C/matimba/slice.toml" "${W1[@]}" --set run.settle_revolutions=0.5 --set run.record_revolutions=0.5
one lethabo_full3d 1 "$C/lethabo/full3d.toml" "${W1[@]}" --set run.settle_revolutions=0.003 --set run.record_revolutions=0.003
if [ "${RANKS2:-0}" = 1 ]; then
    one lethabo_full3d 2 "$C/lethabo/full3d.toml" "${W1[@]}" --set run.settle_revolutions=0.003 --set run.record_revolutions=0.003
    one lethabo_slice 2 "$C/lethabo/slice.toml" "${W1[@]}" --set run.settle_revolutions=0.5 --set run.record_revolutions=0.5
fi
# A tumbling charge: the rate of a run resumed after its first revolution (--stop-after writes
# the checkpoint) against check's dense-bed rate just before. Columns: the case, ranks, balls,
# the steps timed, check's rate per rank, the run's rate (balls x steps / wall seconds of the
# resumed command, per rank), their ratio.
tumble() { # name ranks steps_per_rev case overrides...
    local name=$1 ranks=$2 rev=$3 case=$4; shift 4
    local mpi=()
    [ "$ranks" -gt 1 ] && mpi=("${MPIRUN[@]}" -np "$ranks")
    local out="$WORK/tumble_$name.h5" ck="$WORK/tumble_$name.ckpt.h5"
    rm -f "$out" "$ck"
    "${mpi[@]}" "$MILLWEAR" run "$case" -q -o "$out" --stop-after "$rev" "$@" >/dev/null 2>&1 || true
    [ -s "$ck" ] || { echo "no checkpoint $ck" >&2; return 1; }
    local l0; l0=$(load1)
    "${mpi[@]}" "$MILLWEAR" check "$case" "$@" >"$WORK/check.txt"
    local rate balls
    rate=$(sed -n 's/^speed here: \([0-9.e+]*\) particle-steps.*/\1/p' "$WORK/check.txt")
    balls=$(sed -n 's/^particles: //p' "$WORK/check.txt")
    local t0 t1; t0=$(date +%s.%N)
    "${mpi[@]}" "$MILLWEAR" run "$case" -q -o "$out" --resume "$ck" "$@" >/dev/null
    t1=$(date +%s.%N)
    local steps; steps=$(h5attr "$out" n_steps)
    "$PY" - "$(row_prefix "$l0")" "$name" "$ranks" "$balls" "$steps" "$rev" "$rate" "$t0" "$t1" >>"$CSV2" <<'PYEOF'
import sys
pre, name, ranks, balls, steps, rev, rate, t0, t1 = sys.argv[1:]
timed = int(steps) - int(rev)
run = float(balls) / int(ranks) * timed / (float(t1) - float(t0))
print("%s,%s,%s,%s,%d,%.4g,%.4g,%.3f" % (pre, name, ranks, balls, timed, float(rate), run, run / float(rate)))
PYEOF
    tail -1 "$CSV2"
}
# settle 1 revolution (stopped and checkpointed there), then 0.3 (Moys) or 1 (Lethabo) timed
tumble moys60 1 157225 "$C/moys2001/mill60.toml" --set run.settle_revolutions=1 --set run.record_revolutions=0.3
tumble lethabo_slice 1 16914 "$C/lethabo/slice.toml" --set run.settle_revolutions=1 --set run.record_revolutions=1 --set wear.steps=1
if [ "${RANKS2:-0}" = 1 ]; then
    tumble moys60 2 157225 "$C/moys2001/mill60.toml" --set run.settle_revolutions=1 --set run.record_revolutions=0.3
fi
fi # SUMMARY_ONLY

"$PY" - "$CSV" >"$RESULTS/check_estimate.txt" <<'PYEOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print("millwear check's estimates against the runs (latest row of each case and rank count)")
print("%-16s %5s %8s %11s %9s %7s %11s %11s %7s  %s" % ("case", "ranks", "balls", "estimate s", "wall s",
      "ratio", "est. MiB", "peak MiB", "ratio", "load, commit, date"))
last = {}
for r in rows:
    last[(r["case"], r["ranks"])] = r
for k, r in sorted(last.items()):
    print("%-16s %5s %8s %11s %9s %7s %11s %11s %7s  %s/%s, %s, %s" % (r["case"], r["ranks"], r["balls"], r["estimated_s"],
          r["wall_s"], r["wall_over_estimate"], r["estimated_peak_mib"], r["peak_rss_mib"], r["rss_over_estimate"],
          r["loadavg_1m_before"], r["loadavg_1m_after"], r["commit"], r["date_utc"]))
PYEOF
"$PY" - "$CSV2" >>"$RESULTS/check_estimate.txt" <<'PYEOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print()
print("tumbling charges: a run's rate per rank against check's dense-bed rate (latest rows)")
print("%-16s %5s %8s %8s %12s %12s %7s  %s" % ("case", "ranks", "balls", "steps", "check p-s/s", "run p-s/s",
      "ratio", "load, commit, date"))
last = {}
for r in rows:
    last[(r["case"], r["ranks"])] = r
for k, r in sorted(last.items()):
    print("%-16s %5s %8s %8s %12s %12s %7s  %s/%s, %s, %s" % (r["case"], r["ranks"], r["balls"], r["steps"],
          r["check_rate_per_rank"], r["run_rate_per_rank"], r["run_over_check"], r["loadavg_1m_before"],
          r["loadavg_1m_after"], r["commit"], r["date_utc"]))
PYEOF
cat "$RESULTS/check_estimate.txt"
