#!/usr/bin/env bash
# Set-up, build, then the main job on its default config. Extra arguments go to `mrtb run`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
BUILD_DIR=${MRTB_BUILD_DIR:-build}
"$BUILD_DIR/bin/mrtb" run configs/default.yaml "$@"
