#!/usr/bin/env bash
# The README's first quick-start command: install (Debian 12, as root), build, and run the default
# case (the Moys 60 % mill: half a revolution to settle, then one revolution recorded, the least
# that gives every lifter its own toe and shoulder), then write its report and figures.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)" --target millwear
mkdir -p out
MPIRUN=(mpirun -np 2 --oversubscribe)
[ "$(id -u)" -eq 0 ] && MPIRUN+=(--allow-run-as-root)
"${MPIRUN[@]}" build/src/apps/millwear run cases/moys2001/mill60.toml -o out/demo.h5 \
  --set run.settle_revolutions=0.5 --set run.record_revolutions=1
build/src/apps/millwear report out/demo.h5 -o out/demo-plots
echo "result: out/demo.h5 (ParaView: out/demo.xdmf), report and figures: out/demo-plots/"
