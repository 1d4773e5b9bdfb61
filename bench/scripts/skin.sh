#!/bin/bash
# Verlet skin sweep (the case key is scene.skin, a multiple of r_min; bench_mill --skin sets it in
# metres): the Moys mill, SETTLE untimed steps then STEPS timed steps with all records on, 1 rank,
# for skins given as multiples of the ball radius (default 0.2 0.4 0.8 1.2 1.6; the default
# scene.skin is 0.8). The skin changes no physics (lists are rebuilt before any pair can be missed), so
# the power over the timed steps differs only by the order of the force sums (chaotic growth).
# usage: bench/scripts/skin.sh [SETTLE [STEPS [MULTIPLE...]]]   (default 20000 20000)
# writes bench/results/skin.csv and bench/results/skin.txt
source "$(dirname "$0")/common.sh"
SETTLE=${1:-20000}
STEPS=${2:-20000}
shift $(($# > 2 ? 2 : $#))
MS=("$@")
[ ${#MS[@]} -eq 0 ] && MS=(0.2 0.4 0.8 1.2 1.6)
CASE="$REPO/cases/moys2001/mill60.toml"
CSV="$RESULTS/skin.csv"
bench_build
csv_init "$CSV" "skin_over_radius,skin_m,balls,settle_steps,steps,seconds,particle_steps_per_s,rebuilds,pairs,power_W"
for m in "${MS[@]}"; do
    skin=$("$PY" -c "print($m * 0.0067 / 2)")
    l0=$(load1)
    line=$("$BENCH_MILL" "$CASE" --settle "$SETTLE" --steps "$STEPS" --skin "$skin")
    IFS=, read -r _r n s st sec psps rb sk _h _hm _mem _rss pairs pw <<<"$line"
    echo "$(row_prefix "$l0"),$m,$sk,$n,$s,$st,$sec,$psps,$rb,$pairs,$pw" >>"$CSV"
    echo "skin $m r: $psps p-steps/s, $rb rebuilds, $pairs pairs, P = $pw W"
done
"$PY" - "$CSV" >"$RESULTS/skin.txt" <<'PYEOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
last = {}
for r in rows:
    last[float(r["skin_over_radius"])] = r
print("Verlet skin sweep, Moys mill, 1 rank (latest rows of skin.csv)")
print("%8s %10s %14s %9s %8s %10s  %s" % ("skin/r", "skin [m]", "p-steps/s", "rebuilds", "pairs", "P [W]", "load, commit, date"))
for m, r in sorted(last.items()):
    print("%8.3g %10s %14s %9s %8s %10s  %s/%s, %s, %s" % (m, r["skin_m"], r["particle_steps_per_s"], r["rebuilds"], r["pairs"],
          r["power_W"], r["loadavg_1m_before"], r["loadavg_1m_after"], r["commit"], r["date_utc"]))
PYEOF
cat "$RESULTS/skin.txt"
