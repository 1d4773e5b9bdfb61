#!/bin/bash
# millwear vs LIGGGHTS 3.8 on the Moys mill (cases/moys2001/mill60.toml: 0.55 m x 0.023 m,
# 12 lifters 22 x 22 mm, 4,164 balls of 6.7 mm, linear k_n 4e5, k_t 3e5, Table 5.2 mu and e,
# dt = 0.1 x 2 sqrt(m/k_n), 60 % of critical) and the same mill 10x longer (mill.length = 0.23,
# 41,640 balls). Same initial charge (millwear's insertion, zero steps), same dt, skin, speed;
# both run SETTLE steps and then MEASURE timed steps on this machine.
#
# usage: bench/scripts/liggghts_compare.sh [SCENE[:RANKS[:SETTLE:MEASURE[:MESH[:BALANCE]]]]]...
#   default: short:1 short:2 long:1 long:2 short:1:::fine
#   (short 40000+20000 steps, long 10000+5000 steps). MESH is the LIGGGHTS liner mesh:
#   coarse (default: 180-gon shell, 4 facets per lifter top, ~5 cm facets; the cheapest faithful
#   mesh, i.e. the fairest to LIGGGHTS) or fine (720-gon shell, 22 facets per lifter top as
#   millwear's wear cells, ~8 mm facets); a fine row re-runs LIGGGHTS only. BALANCE is
#   millwear's scene.balance on several ranks: count (default, the case's) or time (slabs
#   balanced on measured compute time; its rows are listed apart, with their own LIGGGHTS row).
#   --summary: only rewrite liggghts_compare.txt from the CSV. REPEAT=N runs the list N times;
#   the summary gives the median and range of the back-to-back pairs of the latest commit.
# writes bench/results/liggghts_compare.csv (one row per code, scene and rank count) and
# bench/results/liggghts_compare.txt (the ratios). Installs the Debian package liggghts when
# `liggghts` is missing (apt-get, needs root).
source "$(dirname "$0")/common.sh"
CASE="$REPO/cases/moys2001/mill60.toml"
CSV="$RESULTS/liggghts_compare.csv"
TXT="$RESULTS/liggghts_compare.txt"
runs=("$@")
if [ "${1:-}" = --summary ]; then runs=(); fi
if [ "${1:-}" != --summary ]; then
if ! command -v liggghts >/dev/null; then
    echo "liggghts missing: apt-get install -y liggghts" >&2
    apt-get install -y liggghts >/dev/null
fi
bench_build
csv_init "$CSV" "code,scene,ranks,balls,settle_steps,steps,dt_s,skin_m,seconds,particle_steps_per_s,notes"

[ ${#runs[@]} -eq 0 ] && runs=(short:1 short:2 long:1 long:2 short:1:::fine)
fi

# REPEAT=N runs the whole list N times (pairs for the median of the summary)
repeated=()
for ((rep = 0; rep < ${REPEAT:-1}; ++rep)); do repeated+=("${runs[@]}"); done
for spec in "${repeated[@]}"; do
    IFS=: read -r scene ranks settle measure mesh balance <<<"$spec"
    ranks=${ranks:-1}
    mesh=${mesh:-coarse}
    balance=${balance:-count}
    case "$balance" in
    count | time) ;;
    *) echo "unknown balance $balance (count | time)" >&2; exit 2 ;;
    esac
    case "$mesh" in
    coarse) mesh_opts=(--segments 4 --shell-segments 180 --edge 0.05) ;;
    fine) mesh_opts=(--segments 22 --shell-segments 720 --edge 0.008) ;;
    *) echo "unknown mesh $mesh (coarse | fine)" >&2; exit 2 ;;
    esac
    case "$scene" in
    short) L=0.023; settle=${settle:-40000}; measure=${measure:-20000} ;;
    long) L=0.23; settle=${settle:-10000}; measure=${measure:-5000} ;;
    *) echo "unknown scene $scene (short | long)" >&2; exit 2 ;;
    esac
    d="$WORK/liggghts_$scene"
    mkdir -p "$d"
    sets=(--set mill.length=$L)
    # 1. the initial charge (zero steps: record_revolutions rounds to 0 steps)
    if [ ! -s "$d/init.h5" ]; then
        "$MILLWEAR" run "$CASE" -o "$d/init.h5" "${sets[@]}" --set run.settle_revolutions=0 \
            --set run.record_revolutions=1e-9 --set output.timeseries_every=0 2>"$d/init.log"
    fi
    "$PY" "$BENCH_DIR/liggghts/make_mesh.py" --radius 0.275 --length $L --lifters 12 \
        --width 0.022 --height 0.022 "${mesh_opts[@]}" -o "$d/$mesh.stl" >"$d/mesh.log"
    dk="$d/np${ranks}_$mesh"
    "$PY" "$BENCH_DIR/liggghts/make_deck.py" "$d/init.h5" --dir "$dk" --stl "$d/$mesh.stl" \
        --length $L --radius-mill 0.275 --steps $settle --ranks $ranks >"$d/deck.log"
    # LIGGGHTS: settle run, then the timed run (its own "Loop time" line)
    echo "run $measure" >>"$dk/in.mill"
    balls=$("$PY" -c "import h5py,sys; print(len(h5py.File(sys.argv[1],'r')['/particles/final/radius']))" "$d/init.h5")
    dt=$(h5attr "$d/init.h5" dt_s)

    # millwear: same schedule through bench_mill (all bookkeeping of the case on while timed)
    skin=$(grep '^neighbor' "$dk/in.mill" | awk '{print $2}')
    l0=$(load1)
    if [ "$mesh" = coarse ]; then
    line=$("${MPIRUN[@]}" -np $ranks "$BENCH_MILL" "$CASE" "${sets[@]}" --set scene.balance=$balance --settle $settle --steps $measure)
    IFS=, read -r _r n _s st sec psps rb skin halo halomax mem rss pairs power <<<"$line"
    echo "$(row_prefix $l0),millwear,$scene,$ranks,$n,$settle,$st,$dt,$skin,$sec,$psps,rebuilds=$rb halo_bytes=$halo power_W=$power balance=$balance" >>"$CSV"
    echo "millwear $scene np$ranks ($balance balance): $psps particle-steps/s"
    fi

    l0=$(load1)
    (cd "$dk" && "${MPIRUN[@]}" -np $ranks liggghts -in in.mill -log log.lammps -echo none >stdout.txt 2>&1)
    loop=$(grep '^Loop time' "$dk/log.lammps" | tail -1)
    sec=$(awk '{print $4}' <<<"$loop")
    natoms=$(sed -n 's/.* with \([0-9]*\) atoms.*/\1/p' <<<"$loop")
    lpsps=$("$PY" -c "print('%.5g' % ($natoms*$measure/$sec))")
    echo "$(row_prefix $l0),liggghts,$scene,$ranks,$natoms,$settle,$measure,$dt,$skin,$sec,$lpsps,mesh=${mesh}_$(awk '{print $2}' "$d/mesh.log")_triangles balance=$balance" >>"$CSV"
    echo "liggghts $scene np$ranks: $lpsps particle-steps/s ($natoms atoms left)"
done

# Summary: latest pair of rows per scene and ranks
"$PY" - "$CSV" >"$TXT" <<'PYEOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
last = {}
for r in rows:
    code = r["code"] + ("_fine" if "mesh=fine" in r["notes"] else "")
    scene = r["scene"] + (" (time bal.)" if "balance=time" in r["notes"] else "")
    last[(scene, r["ranks"], code)] = r
print("millwear vs LIGGGHTS 3.8, particle-steps/s over the timed steps (latest rows of liggghts_compare.csv)")
print("%-17s %5s %8s %14s %14s %7s %8s  %s" % ("scene", "ranks", "balls", "millwear", "liggghts", "ratio", "target", "load before/after, commit, date"))
for (scene, ranks, code), r in sorted(last.items()):
    if code != "millwear":
        continue
    for lc in ("liggghts", "liggghts_fine"):
      if (scene, ranks, lc) not in last:
        continue
      l = last[(scene, ranks, lc)]
      ratio = float(r["particle_steps_per_s"]) / float(l["particle_steps_per_s"])
      print("%-17s %5s %8s %14s %14s %7.2f %8s  mw %s/%s lg %s/%s, %s, %s" % (
        scene + ("" if lc == "liggghts" else "(fine mesh)"), ranks, r["balls"], r["particle_steps_per_s"], l["particle_steps_per_s"], ratio,
        "met" if ratio >= 3 else "NOT met", r["loadavg_1m_before"], r["loadavg_1m_after"],
        l["loadavg_1m_before"], l["loadavg_1m_after"], r["commit"], r["date_utc"]))
# Every back-to-back pair (a millwear row and the coarse-mesh LIGGGHTS row after it) of the
# latest millwear commit per scene: the host varies by up to 30 % between runs, so one pair is
# not the measure; the median of several is.
pending, pairs = {}, {}
for r in rows:
    scene = r["scene"] + (" (time bal.)" if "balance=time" in r["notes"] else "")
    key = (scene, r["ranks"])
    if r["code"] == "millwear":
        pending[key] = r
    elif r["code"] == "liggghts" and "mesh=fine" not in r["notes"] and key in pending:
        m = pending.pop(key)
        pairs.setdefault(key, []).append((m["commit"], float(m["particle_steps_per_s"]) / float(r["particle_steps_per_s"]), m["date_utc"]))
print()
print("back-to-back pairs of the latest millwear commit (coarse LIGGGHTS mesh)")
print("%-17s %5s %5s %7s %13s  %s" % ("scene", "ranks", "pairs", "median", "range", "commit, first .. last date"))
for (scene, ranks), ps in sorted(pairs.items()):
    commit = ps[-1][0]
    mine = [p for p in ps if p[0] == commit]
    ratios = sorted(p[1] for p in mine)
    n = len(ratios)
    med = ratios[n // 2] if n % 2 else 0.5 * (ratios[n // 2 - 1] + ratios[n // 2])
    print("%-17s %5s %5d %7.2f %6.2f-%-6.2f  %s, %s .. %s" % (scene, ranks, n, med, ratios[0], ratios[-1], commit, mine[0][2], mine[-1][2]))
PYEOF
cat "$TXT"
