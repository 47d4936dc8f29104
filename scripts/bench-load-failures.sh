#!/usr/bin/env bash
# Spurious failures of DDS trials on a busy machine (docs/testbed.md, "A silent agent is noticed in
# seconds"): runs a DDS campaign of about TRIALS trials (the first scenarios of the study file x ACBBA,
# PI, HIPC x B in {1, 3, 12} x {ideal, Bernoulli 0.25}; no retries, so every failed attempt is a failed
# run) while LOAD busy loops run beside it, and prints how many trials failed, each failure's reason,
# whether every log a reason names was kept, how many liveliness losses the world did not count
# because it had itself just been stalled (docs/testbed.md), and
# the load average seen (sampled every 5 s).
#
#   scripts/bench-load-failures.sh [--trials N] [--load K] [--jobs J] [--out DIR]
#
#   --trials N  about N trials (rounded up to a multiple of 18; default 2000)
#   --load K    busy loops (`while :; do :; done`) beside the campaign (default 2: both cores saturated;
#               0: none, e.g. when another job loads the machine already)
#   --jobs J    the campaign's runs at a time (default 2)
#   --out DIR   the campaign's output folder (default: a temporary folder, removed unless a trial failed)
# Environment: MRTB (the mrtb tool; default build/bin/mrtb of this checkout).
# Exit status: 0 if no trial failed, 1 otherwise, 2 on bad arguments.
set -euo pipefail
HERE=$(cd "$(dirname "$0")/.." && pwd)
MRTB=${MRTB:-$HERE/build/bin/mrtb}
TRIALS=2000 LOAD=2 JOBS=2 OUT=""
while [ $# -gt 0 ]; do
  case $1 in
    --trials) TRIALS=$2; shift 2 ;;
    --load) LOAD=$2; shift 2 ;;
    --jobs) JOBS=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    *) sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; exit 2 ;;
  esac
done
[[ $TRIALS =~ ^[1-9][0-9]*$ && $LOAD =~ ^[0-9]+$ && $JOBS =~ ^[1-9][0-9]*$ ]] || { echo "bad arguments" >&2; exit 2; }
SCEN=$(( (TRIALS + 17) / 18 ))
[ "$SCEN" -le 300 ] || { echo "--trials: at most 5400 (300 scenarios)" >&2; exit 2; }

TMP=$(mktemp -d "${TMPDIR:-/tmp}/mrtb-bench-load-XXXXXX")
[ -n "$OUT" ] || OUT=$TMP/out
loops=() sampler=""
cleanup() {
  trap - EXIT INT TERM
  for p in "${loops[@]}"; do kill "$p" 2>/dev/null || true; done
  [ -z "$sampler" ] || kill "$sampler" 2>/dev/null || true
  wait 2>/dev/null || true
  rm -rf "$TMP"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

cat >"$TMP/campaign.yaml" <<EOF
campaign: bench-load-failures
base:
  mission: {grid_size: 19, robots: 4, layout: edge_even}
  shell: {blocked_goal_rule: legacy}
  caps: {max_events: 20000, max_stagnant_events: 2000}
  seed: {base: 0, mode: per_trial}
  testbed: {wall_clock_limit_s: 120}
factors:
  scenario_sets:
    - {name: t10, file: $HERE/configs/scenarios/known_visit_10target_300.csv, num_trials: $SCEN}
  allocators: [acbba, pi, hipc]
  bundle_lengths: [1, 3, 12]
  channels:
    - {name: ideal, model: ideal}
    - {name: bernoulli_0.25, model: bernoulli, p: 0.25}
retries: 0
transport: dds
output: {dir: $OUT}
EOF

for _ in $(seq 1 "$LOAD"); do
  (while :; do :; done) &
  loops+=($!)
done
(while :; do cut -d' ' -f1 /proc/loadavg; sleep 5; done >"$TMP/load") &
sampler=$!

echo "bench-load-failures: $((SCEN * 18)) DDS trials, jobs $JOBS, $LOAD busy loops beside them ($(nproc) cores)"
start=$(date +%s)
rc=0
"$MRTB" campaign "$TMP/campaign.yaml" --jobs "$JOBS" --progress none --keep-work >"$TMP/campaign.out" \
  2>"$TMP/campaign.err" || rc=$?
secs=$(( $(date +%s) - start ))
kill "$sampler" 2>/dev/null || true
for p in "${loops[@]}"; do kill "$p" 2>/dev/null || true; done
loops=() sampler=""
if [ "$rc" != 0 ] && [ "$rc" != 3 ]; then
  echo "the campaign ended with exit status $rc:" >&2
  cat "$TMP/campaign.err" "$TMP/campaign.out" >&2
  exit 1
fi

summary=$(grep '^campaign bench-load-failures:' "$TMP/campaign.out" || true)
failed=$(grep -c '^  t10/' "$TMP/campaign.out" || true)
echo "$summary"
echo "load average (1 min, every 5 s): $(sort -n "$TMP/load" | awk '{a[NR]=$1; s+=$1} END {if (NR) printf "min %s, median %s, max %s, mean %.1f (%d samples)", a[1], a[int((NR+1)/2)], a[NR], s/NR, NR}')"
echo "wall time: $secs s"
missing=0
if [ "$failed" -gt 0 ]; then
  echo "failures:"
  "$MRTB" campaign "$TMP/campaign.yaml" --list >"$TMP/list"
  while IFS= read -r line; do
    echo "$line"
    id=$(echo "$line" | sed -E 's/^  ([^:]+):.*/\1/')
    idx=$(awk -v id="$id" '$2 == id {print $1}' "$TMP/list")
    for log in $(echo "$line" | grep -oE 'see [a-z_0-9]+\.log' | sed 's/^see //'); do
      if [ -s "$OUT/work/$idx-a1/$log" ]; then
        echo "    kept: $OUT/work/$idx-a1/$log"
      else
        echo "    NOT KEPT: $OUT/work/$idx-a1/$log"
        missing=$((missing + 1))
      fi
    done
  done < <(grep '^  t10/' "$TMP/campaign.out")
fi
stalled=$(cat "$OUT"/work/*/world.log 2>/dev/null | grep -c "after this process was stalled: not counted" || true)
echo "liveliness losses not counted (the world had just been stalled): $stalled"
echo "failed trials: $failed of $((SCEN * 18)); logs named by a reason and not kept: $missing"
if [ "$failed" -gt 0 ] && [ "$OUT" != "$TMP/out" ]; then echo "the campaign's folder: $OUT"; fi
if [ "$failed" -gt 0 ] && [ "$OUT" = "$TMP/out" ]; then
  mv "$OUT" "${TMPDIR:-/tmp}/mrtb-bench-load-failed-$$"
  echo "the campaign's folder (kept): ${TMPDIR:-/tmp}/mrtb-bench-load-failed-$$"
elif [ "$failed" = 0 ] && [ "$OUT" != "$TMP/out" ]; then
  rm -rf "$OUT/work"  # the runs' work folders (kept for the count above)
fi
[ "$failed" = 0 ]
