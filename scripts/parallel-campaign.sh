#!/usr/bin/env bash
# Runs an mrtb campaign as N shards with GNU parallel (on this machine, or on several hosts that share
# this folder with --sshloginfile), then merges them into one set of tables.
#
#   scripts/parallel-campaign.sh CAMPAIGN.yaml N [OUT_DIR] [-- extra `mrtb campaign` options]
#
# OUT_DIR defaults to runs/<campaign file stem>; shard I writes OUT_DIR/shard-I-of-N, the merged tables
# go to OUT_DIR/merged. Running the same command again resumes unfinished shards (each shard's journal
# keeps its finished runs). Environment: MRTB (the mrtb tool, default: mrtb on PATH, else this checkout's build/bin/mrtb), SHARD_JOBS (runs at
# a time inside one shard, default 1), PARALLEL_OPTS (more GNU parallel options, e.g.
# "--sshloginfile hosts.txt" or "--jobs 4").
set -euo pipefail
# The mrtb tool: $MRTB, else mrtb on PATH, else this checkout's build/bin/mrtb.
MRTB=${MRTB:-$(command -v mrtb || echo "$(cd "$(dirname "$0")/.." && pwd)/build/bin/mrtb")}
if [[ $# -lt 2 ]]; then
  sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
fi
command -v parallel > /dev/null || bash "$(dirname "$0")/install-packages.sh" parallel
CAMPAIGN=$(realpath "$1"); N=$2; shift 2
OUT=runs/$(basename "$CAMPAIGN" .yaml)
if [[ $# -gt 0 && "$1" != "--" ]]; then OUT=$1; shift; fi
[[ "${1:-}" == "--" ]] && shift
OUT=$(realpath -m "$OUT")
mkdir -p "$OUT"

"$MRTB" campaign "$CAMPAIGN" --list > /dev/null   # a bad campaign file fails here (exit 2)

# One shard per job slot; --halt never: one failed shard does not stop the others.
seq 1 "$N" | parallel --jobs "$N" --halt never --line-buffer --tag --joblog "$OUT/parallel.log" ${PARALLEL_OPTS:-} \
  "\"$MRTB\" campaign \"$CAMPAIGN\" --shard {}/$N --jobs ${SHARD_JOBS:-1} --out \"$OUT/shard-{}-of-$N\" --progress lines $*" \
  || echo "some shards ended with a non-zero status (failed runs, or interrupted); see $OUT/parallel.log" >&2

SHARDS=()
for I in $(seq 1 "$N"); do SHARDS+=("$OUT/shard-$I-of-$N"); done
"$MRTB" merge "${SHARDS[@]}" --out "$OUT/merged"
