#!/usr/bin/env bash
# Installs the Debian 12 packages sensorbench needs (apt only when something is missing),
# then configures and builds into build/. Idempotent; safe to run before every command.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

# libopenblas0-openmp: without it libtorch runs on reference BLAS (6-12x slower, deps.md P1).
# libjemalloc2: allocator churn costs ~2x on world-model updates (deps.md P2b).
packages=(
  build-essential cmake ninja-build pkg-config git
  libbullet-dev libeigen3-dev libosmesa6-dev libopencv-dev libnlopt-cxx-dev
  libtorch-dev libopenblas0-openmp libjemalloc2 libhdf5-dev zlib1g-dev
  libcli11-dev nlohmann-json3-dev libgtest-dev libbenchmark-dev
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}" >&2
  sudo=""; [[ $(id -u) -eq 0 ]] || sudo="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -q
  $sudo apt-get -o DPkg::Lock::Timeout=900 install -y -q --no-install-recommends "${missing[@]}"
fi

[[ ${SENSORBENCH_SKIP_BUILD:-0} == 1 ]] && exit 0
build_type=${CMAKE_BUILD_TYPE:-Release}
if [[ ! -f build/build.ninja ]]; then
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE="$build_type" >/dev/null
fi
# Two cores, ~1.4 GB per torch translation unit: -j2 is the ceiling.
cmake --build build -j "${SENSORBENCH_JOBS:-2}"
