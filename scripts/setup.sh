#!/usr/bin/env bash
# Shared set-up for demo.sh and test.sh: install missing Debian packages
# (apt-get, as root on a fresh Debian 12 machine) and configure + build.
# Idempotent: a second run installs nothing and rebuilds only what changed.
set -euo pipefail

GRASPML_APT_PACKAGES="cmake ninja-build g++ clang libclang-rt-14-dev pkg-config
  libsvm-dev libsvm-tools libopencv-dev libeigen3-dev libhdf5-dev hdf5-tools libcli11-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev libmujoco-dev libgl-dev libnlopt-dev libnlopt-cxx-dev libpugixml-dev
  python3-h5py python3-numpy python3-sklearn python3-matplotlib python3-skimage parallel ccache
  libnanoflann-dev python3-statsmodels
  libbz2-dev liblz4-dev python3-rosbag python3-genpy python3-std-msgs python3-sensor-msgs python3-roslz4"

graspml_root() { cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd; }

graspml_install_packages() {
  local missing=()
  for p in $GRASPML_APT_PACKAGES; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -eq 0 ]; then return 0; fi
  echo "setup: installing ${missing[*]}" >&2
  local sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -q >&2
  $sudo apt-get install -y -q --no-install-recommends "${missing[@]}" >&2
}

# graspml_build <build-dir> [extra cmake args...]
graspml_build() {
  local dir="$1"; shift
  local root; root="$(graspml_root)"
  # ccache with the source root as base dir: a second clone or build folder
  # reuses objects compiled before (relative paths hash the same).
  local launcher=()
  if command -v ccache >/dev/null; then
    export CCACHE_BASEDIR="$root" CCACHE_NOHASHDIR=1
    launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
  fi
  if [ ! -f "$dir/build.ninja" ]; then
    cmake -S "$root" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" "$@" >&2
  fi
  cmake --build "$dir" -j "$(nproc)" >&2
}
