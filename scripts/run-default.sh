#!/usr/bin/env bash
# Set-up, build, then the main job:
#   1. `mrtb run configs/default.yaml`: the study's mission on the DDS testbed (every robot its own
#      process), 10 trials, with a summary table of J_sum, J_max, messages sent and dropped;
#   2. `mrtb campaign configs/campaigns/quick-slice.yaml`: a quick slice of the bundle-length study
#      (180 runs over DDS);
#   3. `mrtb analyze runs/quick-slice`: its report, CSVs and figures.
set -euo pipefail
cd "$(dirname "$0")/.."
# Only the four programs the main job runs (tests and benchmarks build in scripts/test.sh).
echo "run-default: building the mrtb programs (mrtb, mrtb-world, mrtb-agent, mrtb-zygote); from a fresh clone on 2 cores this takes a few minutes" >&2
bash scripts/build.sh mrtb mrtb-world mrtb-agent mrtb-zygote
BIN=${MRTB_BUILD_DIR:-build}/bin
"$BIN/mrtb" run configs/default.yaml
"$BIN/mrtb" campaign configs/campaigns/quick-slice.yaml
"$BIN/mrtb" analyze runs/quick-slice
echo "report: runs/quick-slice/analysis/report.md"
