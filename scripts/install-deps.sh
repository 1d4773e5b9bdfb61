#!/usr/bin/env bash
# Installs everything millwear needs on Debian 12 (run as root). Idempotent.
#   --no-paraview  leave out ParaView (the viewer of the XDMF files; its pvpython runs the
#                  ctest output_xdmf_paraview, which opens them headless)
set -euo pipefail
PARAVIEW=1
for a in "$@"; do
  case "$a" in
    --no-paraview) PARAVIEW=0 ;;
    *) echo "install-deps.sh: unknown option $a (known: --no-paraview)" >&2; exit 2 ;;
  esac
done
export DEBIAN_FRONTEND=noninteractive
PKGS=(
  build-essential cmake pkg-config git
  libopenmpi-dev openmpi-bin
  libeigen3-dev
  libhdf5-openmpi-dev hdf5-tools
  petsc-dev
  libcgal-dev libgmp-dev libmpfr-dev
  catch2
  libtomlplusplus-dev libcli11-dev libfmt-dev
  libbenchmark-dev
  clang-format clang libclang-rt-14-dev   # format check; libFuzzer target (-DMW_BUILD_FUZZ=ON)
  python3-numpy python3-h5py python3-matplotlib python3-scipy
)
((PARAVIEW)) && PKGS+=(paraview python3-paraview)
missing=()
for p in "${PKGS[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if ((${#missing[@]})); then
  if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
  $SUDO apt-get update -q
  $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
