# Shared helpers of the bench scripts (sourced, bash). Paths, build, machine description and
# CSV rows. Every row starts with: commit,date_utc,machine,cpu,nproc,loadavg_1m_before,
# loadavg_1m_after (the load average before and after the measurement: the machine is shared).
set -euo pipefail
BENCH_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
REPO="$(cd "$BENCH_DIR/.." && pwd)"
BUILD="${MW_BENCH_BUILD:-$REPO/build-perf}"
RESULTS="${MW_BENCH_RESULTS:-$BENCH_DIR/results}"
PY=/usr/bin/python3
MPIRUN=(mpirun --allow-run-as-root --oversubscribe)
MILLWEAR="$BUILD/src/apps/millwear"
BENCH_MILL="$BUILD/bench/engine/bench_mill"
BENCH_STEP="$BUILD/bench/engine/bench_step"
WORK="${MW_BENCH_WORK:-/tmp/mw-bench}"
mkdir -p "$RESULTS" "$WORK"

# Configure (Release) and build the programs the benchmarks run. MW_BENCH_NOBUILD=1 keeps the
# binaries already in $BUILD; so does a failed build (the tree is shared and may be mid-edit),
# with a warning. Either way rows then carry "+prebuilt" after the commit: the binaries may be
# older than the tree.
BENCH_PREBUILT=""
bench_build() {
    BENCH_COMMIT=$(head_sha)
    if [ "${MW_BENCH_NOBUILD:-0}" = 1 ]; then
        BENCH_PREBUILT="+prebuilt"
        return 0
    fi
    if [ ! -f "$BUILD/CMakeCache.txt" ]; then
        cmake -S "$REPO" -B "$BUILD" -DCMAKE_BUILD_TYPE=Release >/dev/null
    fi
    if ! cmake --build "$BUILD" -j2 --target millwear bench_mill bench_step >"$WORK/build.log" 2>&1; then
        echo "bench: build failed (see $WORK/build.log): using the binaries already in $BUILD" >&2
        BENCH_PREBUILT="+prebuilt"
        [ -x "$MILLWEAR" ] && [ -x "$BENCH_MILL" ] && [ -x "$BENCH_STEP" ]
    fi
}

# HEAD when the binaries were built, with "+wip" when src/ or include/ held uncommitted changes
# then (shared working tree), "+prebuilt" when bench_build kept older binaries.
head_sha() {
    local s; s=$(git -C "$REPO" rev-parse --short HEAD)
    if [ -n "$(git -C "$REPO" status --porcelain -- src include)" ]; then s="$s+wip"; fi
    echo "$s"
}
BENCH_COMMIT=""
commit_sha() {
    [ -n "$BENCH_COMMIT" ] || BENCH_COMMIT=$(head_sha)
    echo "$BENCH_COMMIT$BENCH_PREBUILT"
}
cpu_model() { grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//; s/,/ /g'; }
load1() { cut -d' ' -f1 /proc/loadavg; }
# Common leading columns; $1 = load average before the measurement.
row_prefix() {
    printf '%s,%s,%s,%s,%s,%s,%s' "$(commit_sha)" "$(date -u +%Y-%m-%dT%H:%M:%SZ)" \
        "$(uname -m)" "$(cpu_model)" "$(nproc)" "$1" "$(load1)"
}
PREFIX_HEADER="commit,date_utc,machine,cpu,nproc,loadavg_1m_before,loadavg_1m_after"

# csv_init FILE HEADER_REST: writes the header when the file is new.
csv_init() {
    if [ ! -s "$1" ]; then echo "$PREFIX_HEADER,$2" >"$1"; fi
}

# h5attr FILE ATTR: an attribute of /summary.
h5attr() {
    "$PY" -c "import h5py,sys; print(h5py.File(sys.argv[1],'r')['/summary'].attrs[sys.argv[2]])" "$1" "$2"
}

# peak_rss_kb CMD...: runs CMD under /usr/bin/time -v, prints its output, and leaves the peak
# RSS [kB] of the largest process in $WORK/last_rss_kb.
peak_rss_kb() {
    /usr/bin/time -v -o "$WORK/time.txt" "$@"
    grep 'Maximum resident set size' "$WORK/time.txt" | awk '{print $NF}' >"$WORK/last_rss_kb"
}
