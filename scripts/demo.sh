#!/usr/bin/env bash
# The README's first quick-start command: install (Debian 12, as root), build, and run the default
# case (the Moys 60 % mill, 0.5 revolution to settle and 0.25 recorded), then draw its figures.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)" --target millwear
mkdir -p out
MPIRUN=(mpirun -np 2 --oversubscribe)
[ "$(id -u)" -eq 0 ] && MPIRUN+=(--allow-run-as-root)
"${MPIRUN[@]}" build/src/apps/millwear run cases/moys2001/mill60.toml -o out/demo.h5 \
  --set run.settle_revolutions=0.5 --set run.record_revolutions=0.25
build/src/apps/millwear plot out/demo.h5 out/demo-plots
echo "result: out/demo.h5 (ParaView: out/demo.xdmf), figures: out/demo-plots/"
