#!/usr/bin/env bash
# Installs the Debian packages the project needs (if missing), then configures and builds into build/
# (MRTB_BUILD_DIR overrides; MRTB_WERROR=ON makes warnings errors, as CI does):
#   build.sh            every target (programs, tests, benchmarks)
#   build.sh TARGET...  only these targets and what they need
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
BUILD_DIR=${MRTB_BUILD_DIR:-build}
if [ ! -f "$BUILD_DIR/build.ninja" ]; then
  cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release -DMRTB_WERROR="${MRTB_WERROR:-OFF}" >/dev/null
fi
targets=()
for t in "$@"; do targets+=(--target "$t"); done
cmake --build "$BUILD_DIR" -j"$(nproc)" "${targets[@]}"
