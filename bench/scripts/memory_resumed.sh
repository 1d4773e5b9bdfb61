#!/bin/bash
# Memory per ball of a resumed, settled run (issue 6 item 5): the whole `millwear run` process,
# resumed from a settled checkpoint of the full-length Lethabo mill (cases/lethabo/full3d.toml,
# 183,684 balls of 50 mm), STEPS steps and the checkpoint written at the stop. Per rank: peak RSS
# (/usr/bin/time -v around each rank's process), user CPU seconds and the rank's own balls (the
# /meta/rank_counts of the checkpoint written at the stop); the row keeps the rank with the most
# bytes per own ball. Target: peak RSS / own balls <= 600 B on every rank.
#
# The settled checkpoint: $MW_RESUMED_CKPT (default /tmp/perf-settle/full3d_settled_step10185.ckpt.h5,
# the charge of docs/performance.md §6: 10,185 steps, 0.6 revolution, landed and tumbling). When
# it is missing the script makes its own: SETTLE_STEPS (default 10185) steps of the case from its
# insertion on 1 rank with --stop-after, whose stop checkpoint is then resumed. That takes long
# (about 15 minutes; not timed); it is made once and kept in $WORK/settled/.
# FROM_INSERTION=1: the same case from its insertion instead (no checkpoint read; STEPS default
# 2200: the charge lands on the shell between steps 300 and 1,800 and its contacts grow from about
# 1.5 to 2.7 per ball, the peak of a run's first revolution), rows with checkpoint "insertion".
# LENGTH=<m> (FROM_INSERTION=1 only): the mill that long instead of 5.79 m (--set mill.length; the
# charge fills the same fraction, so LENGTH=11.58 holds about twice the balls), case column
# lethabo_full3d_L<m>: the same landing with more balls per rank.
# usage: bench/scripts/memory_resumed.sh [RANKS...]   (default 1 2; STEPS=100)
# writes bench/results/memory_resumed.csv and bench/results/memory_resumed.txt
source "$(dirname "$0")/common.sh"
FROM_INSERTION=${FROM_INSERTION:-0}
LENGTH=${LENGTH:-}
label=lethabo_full3d
sets=()
if [ -n "$LENGTH" ]; then
    [ "$FROM_INSERTION" = 1 ] || { echo "memory_resumed: LENGTH needs FROM_INSERTION=1 (the settled checkpoint is of the 5.79 m mill)" >&2; exit 2; }
    label="lethabo_full3d_L$LENGTH"
    sets=(--set mill.length="$LENGTH")
fi
if [ "$FROM_INSERTION" = 1 ]; then STEPS=${STEPS:-2200}; else STEPS=${STEPS:-100}; fi
SETTLE_STEPS=${SETTLE_STEPS:-10185}
CASE="$REPO/cases/lethabo/full3d.toml"
CKPT="${MW_RESUMED_CKPT:-/tmp/perf-settle/full3d_settled_step10185.ckpt.h5}"
CSV="$RESULTS/memory_resumed.csv"
ranks_list=("$@")
[ ${#ranks_list[@]} -eq 0 ] && ranks_list=(1 2)
bench_build

if [ "$FROM_INSERTION" != 1 ] && [ ! -s "$CKPT" ]; then
    mkdir -p "$WORK/settled"
    CKPT="$WORK/settled/full3d_settled.ckpt.h5"
    if [ ! -s "$CKPT" ]; then
        echo "memory_resumed: no settled checkpoint; settling $SETTLE_STEPS steps on 1 rank (long)" >&2
        "$MILLWEAR" run "$CASE" --set output.checkpoint_every=0 --stop-after "$SETTLE_STEPS" \
            -o "$WORK/settled/full3d_settled.h5" >"$WORK/settled/settle.log" 2>&1 || true
        [ -s "$CKPT" ] || { echo "memory_resumed: settling wrote no $CKPT (see $WORK/settled/settle.log)" >&2; exit 1; }
    fi
fi
if [ "$FROM_INSERTION" = 1 ]; then
    settled_step=0
    resume=()
    ckpt_name=insertion
else
    settled_step=$("$PY" -c "import h5py,sys; print(h5py.File(sys.argv[1],'r')['/meta'].attrs['step'])" "$CKPT")
    resume=(--resume "$CKPT")
    ckpt_name=$(basename "$CKPT")
fi

csv_init "$CSV" "case,checkpoint,checkpoint_step,ranks,balls,steps,wall_s,user_s_sum,peak_rss_kb_max_rank,own_balls_max_rank,peak_rss_bytes_per_own_ball_max,target_600_met"
for r in "${ranks_list[@]}"; do
    out="$WORK/resumed_np$r.h5"
    rm -f "$WORK"/time_np"$r".*.txt "$out" "${out%.h5}.ckpt.h5"
    l0=$(load1)
    t0=$(date +%s.%N)
    # each rank's own /usr/bin/time: the peak RSS of every process
    "${MPIRUN[@]}" -np "$r" sh -c 'exec /usr/bin/time -v -o "$0.${OMPI_COMM_WORLD_RANK:-0}.txt" "$@"' \
        "$WORK/time_np$r" "$MILLWEAR" run "$CASE" "${resume[@]}" "${sets[@]}" --stop-after "$STEPS" \
        --set output.checkpoint_every=0 -o "$out" >"$WORK/resumed_np$r.log" 2>&1
    t1=$(date +%s.%N)
    row=$("$PY" - "$WORK/time_np$r" "$r" "${out%.h5}.ckpt.h5" <<'PYEOF'
import sys, h5py
stem, ranks, ckpt = sys.argv[1], int(sys.argv[2]), sys.argv[3]
counts = list(h5py.File(ckpt, "r")["/meta/rank_counts"][()])
worst = None
user = 0.0
for k in range(ranks):
    rss = utime = None
    for line in open("%s.%d.txt" % (stem, k)):
        if "Maximum resident set size" in line: rss = int(line.split()[-1])
        if "User time (seconds)" in line: utime = float(line.split()[-1])
    user += utime
    b = rss * 1024.0 / counts[k]
    if worst is None or b > worst[2]: worst = (rss, counts[k], b)
print("%d,%.2f,%d,%d,%.1f,%s" % (sum(counts), user, worst[0], worst[1], worst[2], "yes" if worst[2] <= 600 else "no"))
PYEOF
)
    IFS=, read -r balls user rss own bpb met <<<"$row"
    wall=$("$PY" -c "print('%.2f' % ($t1 - $t0))")
    echo "$(row_prefix "$l0"),$label,$ckpt_name,$settled_step,$r,$balls,$STEPS,$wall,$user,$rss,$own,$bpb,$met" >>"$CSV"
    echo "ranks $r: largest rank peak RSS $rss kB for $own own balls = $bpb B/ball (user $user s)"
done
"$PY" - "$CSV" >"$RESULTS/memory_resumed.txt" <<'PYEOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print("Memory per ball of the Lethabo full-length run, resumed settled or from its insertion (latest rows of memory_resumed.csv); target: peak RSS / own balls <= 600 B on every rank")
print("%-17s %5s %8s %6s %14s %10s %12s %8s %7s  %s" % ("start", "ranks", "balls", "steps", "max RSS kB", "own balls", "B/own ball", "user s", "target", "load, commit, date"))
last = {}
for r in rows:
    start = "insertion" if r["checkpoint"] == "insertion" else "resumed"
    if r["case"] != "lethabo_full3d": start += r["case"][len("lethabo_full3d"):].replace("_L", " L=")
    last[(start, int(r["ranks"]))] = r
for (start, n), r in sorted(last.items(), key=lambda kv: (kv[0][0] != "resumed", kv[0][0], kv[0][1])):
    print("%-17s %5d %8s %6s %14s %10s %12s %8s %7s  %s/%s, %s, %s" % (start, n, r["balls"], r["steps"], r["peak_rss_kb_max_rank"], r["own_balls_max_rank"],
          r["peak_rss_bytes_per_own_ball_max"], r["user_s_sum"], "met" if r["target_600_met"] == "yes" else "NOT met",
          r["loadavg_1m_before"], r["loadavg_1m_after"], r["commit"], r["date_utc"]))
PYEOF
cat "$RESULTS/memory_resumed.txt"
