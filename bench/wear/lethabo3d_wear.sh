#!/usr/bin/env bash
# 3D Lethabo wear run (issue 5, "a 3D Lethabo wear run (coarse axial grid) in bench/").
#
# cases/lethabo/full3d.toml SHORTENED so that it runs in minutes on this 2-core machine: the mill
# is 0.579 m long (a tenth of the 5.79 m, so ~18 400 balls instead of 183 684), the wear grid has
# 4 axial cells (0.145 m), each wear step settles 0.25 and records 0.25 revolution (the case: 2 +
# 1), and 3 wear steps run, each calibrated to remove what one of the thesis' 8 steps removes
# (target 3/8 of 38.5 % of the lifter volume over the 3 steps). Everything else (D, speed,
# filling, balls, contact, weights, lambda, enforced coplanarity, y_min) is the case's.
#
#   bash bench/wear/lethabo3d_wear.sh [ranks]     (default 2 ranks)
# Needs a built millwear in $MW_BENCH_BUILD (default build-wear); writes
# bench/results/wear_lethabo3d.csv (one row per wear step) and wear_lethabo3d.txt (the log).
set -euo pipefail
export MW_BENCH_BUILD="${MW_BENCH_BUILD:-$(cd "$(dirname "$0")/../.." && pwd)/build-wear}"
source "$(dirname "$0")/../scripts/common.sh"
RANKS="${1:-2}"
[ -x "$MILLWEAR" ] || { echo "no millwear in $BUILD: build it first" >&2; exit 1; }
BENCH_PREBUILT="+prebuilt" # this script never rebuilds
OUT="$WORK/wear_lethabo3d.h5"
LOG="$RESULTS/wear_lethabo3d.txt"
CSV="$RESULTS/wear_lethabo3d.csv"
before=$(load1)
start=$(date +%s.%N)
"${MPIRUN[@]}" -np "$RANKS" "$MILLWEAR" run "$REPO/cases/lethabo/full3d.toml" -o "$OUT" \
    --set mill.length=0.579 --set lifters.axial_segments=4 \
    --set run.settle_revolutions=0.25 --set run.record_revolutions=0.25 \
    --set wear.steps=3 --set wear.target_area_fraction=0.144375 2>&1 | tee "$LOG.tmp"
wall=$(echo "$(date +%s.%N) - $start" | bc)
{
    echo "# $(commit_sha) $(date -u +%Y-%m-%dT%H:%M:%SZ) $(cpu_model), $(nproc) cores, load $before -> $(load1), $RANKS ranks, wall $wall s"
    cat "$LOG.tmp"
} >"$LOG"
rm -f "$LOG.tmp"
csv_init "$CSV" "ranks,wall_s,step,balls,sum_V_m3,sum_Vp_m3,ratio,fixed_cells,iterations,coplanarity_residual_m,power_W,toe_deg,shoulder_deg,volume_lost_fraction"
"$PY" - "$OUT" "$(row_prefix "$before"),$RANKS,$wall" >>"$CSV" <<'PYEOF'
import sys, h5py, numpy as np
f = h5py.File(sys.argv[1], "r")
prefix = sys.argv[2]
balls = int(f["/summary"].attrs["n_particles"])
steps = sorted(k for k in f["/wear"].keys())
s = f["/cells/s_nodes"][()]
z = f["/cells/z_nodes"][()]
def volume(h):  # bilinear trapezoid rule over the grid, m^3 (as wear::grid_volume)
    ws = np.diff(s); wz = np.diff(z)
    c = 0.25 * (h[:-1, :-1] + h[1:, :-1] + h[:-1, 1:] + h[1:, 1:])
    return float((c * ws[:, None] * wz[None, :]).sum())
v0 = volume(f["/wear/" + steps[0] + "/height"][()])
for k in steps[:-1]:
    g = f["/wear/" + k]
    V = g["predicted_volume"][()]; Vp = g["removed_volume"][()]
    nxt = f["/wear/" + steps[steps.index(k) + 1] + "/height"][()]
    a = g.attrs
    print(f"{prefix},{int(k[5:]) + 1},{balls},{V.sum():.6g},{Vp.sum():.6g},{Vp.sum() / V.sum():.6f},"
          f"{int((V == 0).sum())},{int(a['iterations'])},{float(a['max_coplanarity_residual_m']):.3g},"
          f"{float(a['power_W']):.6g},{float(a['toe_deg']):.4g},{float(a['shoulder_deg']):.4g},"
          f"{1 - volume(nxt) / v0:.6f}")
PYEOF
tail -n 3 "$CSV"
