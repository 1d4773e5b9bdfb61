#!/bin/bash
# Soak of the Moys mill (cases/moys2001/mill60.toml, 4,164 balls, dt of the case): REVS
# revolutions (default 20: 2 to settle, the rest recorded) in one `millwear run` process on
# RANKS ranks (default 1), checkpointing once per revolution. `millwear run` prints one line per
# revolution (src/sim/run.cpp): balls, the energy balance error since the start and over that
# revolution, the resident set size and the wall time; each becomes a row of
# bench/results/soak.csv as soon as it is printed, so a soak cut short keeps its rows.
# usage: bench/scripts/soak.sh            (env: REVS, RANKS, MW_BENCH_BUILD, MW_BENCH_NOBUILD)
# writes bench/results/soak.csv, bench/results/soak.txt and the run's log in $WORK/soak/
source "$(dirname "$0")/common.sh"
REVS=${REVS:-20}
RANKS=${RANKS:-1}
CASE="$REPO/cases/moys2001/mill60.toml"
CSV="$RESULTS/soak.csv"
bench_build
SOAK="$WORK/soak"
mkdir -p "$SOAK"
# a private copy of the binary: rebuilding the build folder during the soak does not touch it
cp "$MILLWEAR" "$SOAK/millwear"
RUN_ID="$(date -u +%Y%m%dT%H%M%SZ)"
csv_init "$CSV" "run_id,ranks,revolution,balls,energy_balance_error,energy_balance_error_revolution,rss_mib,wall_s"
settle=2
[ "$REVS" -lt 3 ] && settle=0
record=$((REVS - settle))
cmd=("$SOAK/millwear" run "$CASE" -o "$SOAK/soak.h5"
     --set run.settle_revolutions=$settle --set run.record_revolutions=$record
     --set output.checkpoint_every=157225 --set output.progress_interval=300)
[ "$RANKS" -gt 1 ] && cmd=("${MPIRUN[@]}" -np "$RANKS" "${cmd[@]}")
echo "soak: $REVS revolutions on $RANKS rank(s), run $RUN_ID, log $SOAK/soak.log" >&2
l0=$(load1)
set +e
"${cmd[@]}" 2>&1 | while IFS= read -r line; do
    echo "$line" >>"$SOAK/soak.log"
    # [millwear] revolution 3: 4164 balls, energy balance -1.2e-02 (this revolution -1.1e-02),
    # RSS 85.3 MiB, 312.4 s
    if [[ "$line" =~ \]\ revolution\ ([0-9]+):\ ([0-9]+)\ balls,\ energy\ balance\ ([-+.0-9e]+)\ \(this\ revolution\ ([-+.0-9e]+)\),\ RSS\ ([.0-9]+)\ MiB,\ ([.0-9]+)\ s ]]; then
        echo "$(row_prefix "$l0"),$RUN_ID,$RANKS,${BASH_REMATCH[1]},${BASH_REMATCH[2]},${BASH_REMATCH[3]},${BASH_REMATCH[4]},${BASH_REMATCH[5]},${BASH_REMATCH[6]}" >>"$CSV"
        l0=$(load1)
    fi
done
rc=${PIPESTATUS[0]}
set -e
echo "soak: millwear exited with $rc" >&2
"$PY" - "$CSV" "$RUN_ID" >"$RESULTS/soak.txt" <<'PYEOF'
import csv, sys
rows = [r for r in csv.DictReader(open(sys.argv[1])) if r["run_id"] == sys.argv[2]]
print("Soak of the Moys mill, run %s (bench/scripts/soak.sh); one row per revolution" % sys.argv[2])
if not rows:
    print("no revolution completed")
    sys.exit(0)
print("commit %s, %s, %s rank(s)" % (rows[0]["commit"], rows[0]["cpu"], rows[0]["ranks"]))
print("%4s %6s %14s %14s %9s %9s %9s %s" % ("rev", "balls", "balance", "balance(rev)", "RSS MiB", "wall s", "s/rev", "load"))
prev = 0.0
for r in rows:
    w = float(r["wall_s"])
    print("%4s %6s %14s %14s %9s %9s %9.1f %s/%s" % (r["revolution"], r["balls"], r["energy_balance_error"],
          r["energy_balance_error_revolution"], r["rss_mib"], r["wall_s"], w - prev,
          r["loadavg_1m_before"], r["loadavg_1m_after"]))
    prev = w
rss = [float(r["rss_mib"]) for r in rows]
balls = {r["balls"] for r in rows}
print("balls: %s; RSS %.1f to %.1f MiB (first to last %.1f to %.1f)" % (",".join(sorted(balls)), min(rss), max(rss), rss[0], rss[-1]))
PYEOF
cat "$RESULTS/soak.txt"
exit "$rc"
