#!/bin/bash
# Memory per ball: peak RSS (/usr/bin/time -v, the whole process including scene building) and
# Engine::memory_bytes() over the ball count, for the Moys mill lengthened to hold N balls
# (charge.count = N, mill.length = 0.023 m x N / 4,164 x 1.05), 1 rank, STEPS steps.
# usage: bench/scripts/memory.sh [N...]   (default 100000 200000)
# writes bench/results/memory.csv and bench/results/memory.txt
source "$(dirname "$0")/common.sh"
STEPS=${STEPS:-200}
CASE="$REPO/cases/moys2001/mill60.toml"
CSV="$RESULTS/memory.csv"
counts=("$@")
[ ${#counts[@]} -eq 0 ] && counts=(100000 200000)
bench_build
csv_init "$CSV" "balls,length_m,steps,seconds,particle_steps_per_s,peak_rss_kb,peak_rss_bytes_per_ball,engine_bytes,engine_bytes_per_ball"
for n in "${counts[@]}"; do
    L=$("$PY" -c "print('%.4f' % (0.023 * $n / 4164 * 1.05))")
    l0=$(load1)
    line=$(peak_rss_kb "$BENCH_MILL" "$CASE" --set mill.length="$L" --set charge.count="$n" --settle 0 --steps "$STEPS")
    IFS=, read -r _r balls _s st sec psps _rb _sk _h _hm mem _rss _p _pw <<<"$line"
    rss=$(cat "$WORK/last_rss_kb")
    echo "$(row_prefix "$l0"),$balls,$L,$st,$sec,$psps,$rss,$("$PY" -c "print('%.1f' % ($rss*1024/$balls))"),$mem,$("$PY" -c "print('%.1f' % ($mem/$balls))")" >>"$CSV"
    echo "balls $balls: peak RSS $rss kB, engine $mem B"
done
"$PY" - "$CSV" >"$RESULTS/memory.txt" <<'PYEOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print("Memory per ball (latest rows of memory.csv); target: peak RSS / balls <= 600 B at >= 1e5 balls")
print("%9s %12s %14s %16s %8s  %s" % ("balls", "peak RSS kB", "RSS B/ball", "engine B/ball", "target", "load, commit, date"))
last = {}
for r in rows:
    last[int(r["balls"])] = r
for n, r in sorted(last.items()):
    b = float(r["peak_rss_bytes_per_ball"])
    print("%9d %12s %14s %16s %8s  %s/%s, %s, %s" % (n, r["peak_rss_kb"], r["peak_rss_bytes_per_ball"], r["engine_bytes_per_ball"],
          "met" if b <= 600 else "NOT met", r["loadavg_1m_before"], r["loadavg_1m_after"], r["commit"], r["date_utc"]))
ns = sorted(last)
for lo, hi in zip(ns, ns[1:]):
    slope = (float(last[hi]["peak_rss_kb"]) - float(last[lo]["peak_rss_kb"])) * 1024 / (hi - lo)
    print("slope %d -> %d balls: %.1f B of peak RSS per added ball" % (lo, hi, slope))
PYEOF
cat "$RESULTS/memory.txt"
