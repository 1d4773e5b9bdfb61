#!/bin/bash
# Cost of each optional output and of the engine's energy bookkeeping (issue item 4), each on
# alone against all off, on the Moys mill (4,164 balls), 1 rank, best of REPEAT runs.
#  a) `millwear run` with settle 0 and STEPS recorded steps (record_revolutions = STEPS / steps
#     per revolution); the process wall time (setup and file writes included) and the step-loop
#     time (/summary wall_seconds; RunRecorder sampling is outside it). Variants: off (no
#     timeseries, spectra, pdp, trajectory, checkpoint, xdmf), and each of timeseries_every=100,
#     spectra, pdp (every step), trajectory_every=1000, checkpoint_every=5000 on alone.
#  b) bench_mill --book: the engine records (facet, ball, lifter energies/forces, spectra) each on
#     alone against none and all, SETTLE untimed + STEPS timed steps.
# usage: bench/scripts/output_cost.sh [STEPS [REPEAT]]   (default 20000 3)
# writes bench/results/output_cost.csv and bench/results/output_cost.txt
source "$(dirname "$0")/common.sh"
STEPS=${1:-20000}
REPEAT=${2:-3}
SETTLE=${SETTLE:-20000}
CASE="$REPO/cases/moys2001/mill60.toml"
CSV="$RESULTS/output_cost.csv"
bench_build
csv_init "$CSV" "kind,variant,repeat,balls,steps,process_seconds,step_loop_seconds,particle_steps_per_s_loop"
spr=$("$MILLWEAR" check "$CASE" 2>/dev/null | grep -i -m1 'steps per revolution' | grep -o '[0-9][0-9]*' | head -1 || true)
if [ -z "$spr" ]; then
    spr=$("$PY" -c "import h5py; print(round(1/h5py.File('$WORK/liggghts_short/init.h5','r')['/summary'].attrs['dt_s'] * 60 / h5py.File('$WORK/liggghts_short/init.h5','r')['/summary'].attrs['rpm']))" 2>/dev/null || echo 157226)
fi
rec=$("$PY" -c "print(repr($STEPS / $spr))")
off=(--set output.timeseries_every=0 --set output.spectra.enabled=false --set output.pdp.enabled=false
    --set output.trajectory_every=0 --set output.checkpoint_every=0 --set output.xdmf=false)
declare -A extra=(
    [off]=""
    [timeseries]="--set output.timeseries_every=100"
    [spectra]="--set output.spectra.enabled=true"
    [pdp]="--set output.pdp.enabled=true"
    [trajectory]="--set output.trajectory_every=1000"
    [checkpoint]="--set output.checkpoint_every=5000"
)
for v in off timeseries spectra pdp trajectory checkpoint; do
    for k in $(seq "$REPEAT"); do
        out="$WORK/cost_$v.h5"
        rm -f "$out" "$out".* "$WORK"/cost_"$v"*.ckpt* 2>/dev/null || true
        l0=$(load1)
        t0=$(date +%s.%N)
        # shellcheck disable=SC2086
        "$MILLWEAR" run "$CASE" -o "$out" --set run.settle_revolutions=0 \
            --set run.record_revolutions="$rec" "${off[@]}" ${extra[$v]} 2>"$WORK/cost_$v.log"
        t1=$(date +%s.%N)
        read -r n st wall <<<"$(h5attr "$out" n_particles) $(h5attr "$out" n_steps) $(h5attr "$out" wall_seconds)"
        echo "$(row_prefix "$l0"),output,$v,$k,$n,$st,$("$PY" -c "print('%.3f' % ($t1 - $t0))"),$wall,$("$PY" -c "print('%.5g' % ($n * $st / $wall))")" >>"$CSV"
    done
    echo "output $v done"
done
for b in none facets balls lifters spectra facets,balls,lifters,spectra; do
    for k in $(seq "$REPEAT"); do
        l0=$(load1)
        line=$("$BENCH_MILL" "$CASE" --settle "$SETTLE" --steps "$STEPS" --book "$b")
        IFS=, read -r _r n _s st sec psps _rest <<<"$line"
        echo "$(row_prefix "$l0"),book,${b//,/+},$k,$n,$st,,$sec,$psps" >>"$CSV"
    done
    echo "book $b done"
done
"$PY" - "$CSV" >"$RESULTS/output_cost.txt" <<'PYEOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
# latest block per (kind, variant): best (smallest) time of its repeats in the latest commit/date run
best = {}
for r in rows:
    key = (r["kind"], r["variant"])
    best.setdefault(key, []).append(r)
def pick(rs, col):
    # rows of the latest series: those after the last repeat == 1
    i = max(k for k, r in enumerate(rs) if r["repeat"] == "1")
    rs = rs[i:]
    return min(float(r[col]) for r in rs), rs
print("Cost of optional outputs and bookkeeping, Moys mill 4,164 balls, 1 rank, best of repeats (output_cost.csv)")
print("a) millwear run, each output on alone vs all off")
print("%-12s %12s %12s %10s %10s  %s" % ("variant", "process [s]", "loop [s]", "d process", "d loop", "load range, commit"))
p0, _ = pick(best[("output", "off")], "process_seconds")
q0, _ = pick(best[("output", "off")], "step_loop_seconds")
for (kind, v), rs in best.items():
    if kind != "output":
        continue
    p, sel = pick(rs, "process_seconds")
    q, _ = pick(rs, "step_loop_seconds")
    loads = [float(r["loadavg_1m_before"]) for r in sel]
    print("%-12s %12.3f %12.3f %+9.1f%% %+9.1f%%  %.2f-%.2f, %s" % (v, p, q, 100 * (p / p0 - 1), 100 * (q / q0 - 1), min(loads), max(loads), sel[0]["commit"]))
print("b) engine bookkeeping (bench_mill --book), timed steps only")
print("%-30s %12s %10s  %s" % ("records on", "loop [s]", "vs none", "load range, commit (none of the same commit)"))
# each variant against the "none" rows of the same series (same commit column)
for (kind, v), rs in best.items():
    if kind != "book":
        continue
    q, sel = pick(rs, "step_loop_seconds")
    ref = [float(r["step_loop_seconds"]) for r in best[("book", "none")] if r["commit"] == sel[0]["commit"]]
    b0 = min(ref) if ref else float("nan")
    loads = [float(r["loadavg_1m_before"]) for r in sel]
    print("%-30s %12.3f %+9.1f%%  %.2f-%.2f, %s" % (v, q, 100 * (q / b0 - 1), min(loads), max(loads), sel[0]["commit"]))
PYEOF
cat "$RESULTS/output_cost.txt"
