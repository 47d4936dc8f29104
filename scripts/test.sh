#!/usr/bin/env bash
# Set-up, build and every test (unit, oracle, DDS integration and smoke). Extra arguments go to ctest,
# e.g. `bash scripts/test.sh -L smoke`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
BUILD_DIR=${MRTB_BUILD_DIR:-build}
ctest --test-dir "$BUILD_DIR" --output-on-failure --timeout 900 -j"$(nproc)" "$@"
