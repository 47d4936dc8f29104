#!/usr/bin/env bash
# Installs the Debian packages the project needs (if missing), then configures and builds into build/
# (MRTB_BUILD_DIR overrides; MRTB_WERROR=ON makes warnings errors, as CI does).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
BUILD_DIR=${MRTB_BUILD_DIR:-build}
if [ ! -f "$BUILD_DIR/build.ninja" ]; then
  cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release -DMRTB_WERROR="${MRTB_WERROR:-OFF}" >/dev/null
fi
cmake --build "$BUILD_DIR" -j"$(nproc)"
