#!/bin/bash
# Issue 6 item 6: one recorded revolution of the full-length Lethabo mill
# (cases/lethabo/full3d.toml: 183,684 balls of 50 mm, 16,914 steps per revolution, all records on)
# resumed from a settled checkpoint, on RANKS ranks: process wall time, the fixed cost (the same
# command with --stop-after 1: checkpoint read, set-up, final checkpoint write), particle-steps/s
# and the largest rank's peak RSS.
#
# usage: bench/scripts/lethabo_rev.sh [RANKS]   (default 2)
#   env SETTLED=<checkpoint>: the settled charge (default $WORK/lethabo_settled.ckpt.h5). When it
#   is missing it is made first: the case from its insertion for SETTLE_STEPS steps (default
#   10,185 = 0.60 revolution, when the charge has landed and tumbles) on RANKS ranks; that takes
#   about 15-30 minutes on this machine and is not timed.
# writes bench/results/lethabo_full3d.csv
source "$(dirname "$0")/common.sh"
RANKS=${1:-2}
CASE="$REPO/cases/lethabo/full3d.toml"
CSV="$RESULTS/lethabo_full3d.csv"
SETTLE_STEPS=${SETTLE_STEPS:-10185}
SETTLED=${SETTLED:-$WORK/lethabo_settled.ckpt.h5}
STEPS=${STEPS:-16914} # one revolution at 15.7 rpm, dt = 2.259e-4 s (fewer: a trial of the script)
bench_build
csv_init "$CSV" "ranks,balls,steps,process_wall_s,fixed_cost_s,particle_steps_per_s,max_rank_rss_kb,notes"

if [ ! -s "$SETTLED" ]; then
    echo "settling the Lethabo charge for $SETTLE_STEPS steps (not timed) ..." >&2
    "${MPIRUN[@]}" -np "$RANKS" "$MILLWEAR" run "$CASE" -o "$WORK/lethabo_settle.h5" -q \
        --stop-after "$SETTLE_STEPS"
    mv "$WORK/lethabo_settle.ckpt.h5" "$SETTLED"
fi
# the settled checkpoint's time in revolutions: settle up to it, then record one revolution
settle_rev=$("$PY" - "$SETTLED" <<'PYEOF'
import h5py, sys
f = h5py.File(sys.argv[1], "r")
print("%.6f" % (int(f["/meta"].attrs["step"]) / 16914.0 + 1e-6))
PYEOF
)
run_rev() { # $1 = steps; copies the checkpoint (a stop overwrites the one it resumes from)
    cp "$SETTLED" "$WORK/lethabo_rev.ckpt.h5"
    /usr/bin/time -f "%e %M" -o "$WORK/lethabo_time.txt" "${MPIRUN[@]}" -np "$RANKS" "$MILLWEAR" run "$CASE" \
        --resume "$WORK/lethabo_rev.ckpt.h5" -o "$WORK/lethabo_rev.h5" -q \
        --set run.settle_revolutions="$settle_rev" --set run.record_revolutions=1.01 \
        --set output.checkpoint_every=0 --stop-after "$1" >/dev/null
}
run_rev 1
fixed=$(awk '{print $1}' "$WORK/lethabo_time.txt")
l0=$(load1)
run_rev "$STEPS"
wall=$(awk '{print $1}' "$WORK/lethabo_time.txt")
rss=$(awk '{print $2}' "$WORK/lethabo_time.txt") # /usr/bin/time of mpirun: its largest child
balls=$("$PY" -c "import h5py,sys; print(len(h5py.File(sys.argv[1],'r')['/particles/final/radius']))" "$WORK/lethabo_rev.h5" 2>/dev/null || echo 183684)
rate=$("$PY" -c "print('%.3g' % ($STEPS * $balls / ($wall - $fixed)))")
echo "$(row_prefix "$l0"),$RANKS,$balls,$STEPS,$wall,$fixed,$rate,$rss,\"one recorded revolution resumed from $(basename "$SETTLED") (settle to $settle_rev rev); fixed_cost = the same command with --stop-after 1; rate = steps x balls / (wall - fixed)\"" >>"$CSV"
if [ "$STEPS" = 16914 ]; then
    echo "Lethabo full3d, $RANKS ranks: one revolution in $wall s (fixed $fixed s), $rate particle-steps/s; target <= 300 s: $("$PY" -c "print('met' if $wall <= 300 else 'NOT met')")"
else
    echo "Lethabo full3d, $RANKS ranks: a trial of $STEPS steps in $wall s (fixed $fixed s), $rate particle-steps/s (not a revolution: no target)"
fi
