#!/usr/bin/env bash
# Installs every Debian package graspose needs (idempotent: quiet and quick when all are present)
# and builds graspose in Release into ./build (or $GRASPOSE_BUILD_DIR).
#
#   scripts/setup.sh            install + configure + build
#   scripts/setup.sh --no-build install only
set -euo pipefail
cd "$(dirname "$0")/.."

# Why each package (README, "Dependencies"):
packages=(
  build-essential cmake pkg-config git
  libeigen3-dev            # linear algebra (geometry, camera)
  nlohmann-json3-dev       # JSON configs, BOP files, manifests
  libcli11-dev             # command-line parsing (apps/ only)
  libopencv-dev            # images, video, calibration, PnP, Poisson blending
  libopencv-contrib-dev    # aruco marker boards
  libmujoco-dev libqhull-dev  # the simulated worlds (MuJoCo 2.2; its CMake target needs qhull)
  libosmesa6-dev           # offscreen OpenGL for MuJoCo rendering without a display
  libnanoflann-dev         # k-d tree for ADD-S nearest neighbours
  libtorch-dev             # the learned models (PyTorch C++ 1.13)
  libgloo-dev              # headers of the Gloo library libtorch's c10d uses (train --world-size)
  libopenblas0-openmp      # fast BLAS; Debian's default reference BLAS is slow
  python3-torch            # bench/ape_torch_compare.py: side-by-side with graspose
  googletest libgtest-dev libgmock-dev libbenchmark-dev  # tests and benchmarks
  clang-format             # formatting check in CI
)

missing=()
for package in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$package")
  fi
done
if ((${#missing[@]} > 0)); then
  echo "setup: installing ${#missing[@]} Debian packages: ${missing[*]}" >&2
  sudo_cmd=()
  if [[ $(id -u) -ne 0 ]]; then sudo_cmd=(sudo); fi
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

if [[ "${1:-}" == "--no-build" ]]; then exit 0; fi

build_dir="${GRASPOSE_BUILD_DIR:-build}"
jobs="${GRASPOSE_JOBS:-$(nproc)}"
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release ${GRASPOSE_CMAKE_ARGS:-} >/dev/null
cmake --build "$build_dir" -j "$jobs"
