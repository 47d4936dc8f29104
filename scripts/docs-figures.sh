#!/usr/bin/env bash
# Regenerates the study's report and figures (docs/figures/study-report.md, fig_q_curves.png,
# fig_references.png: the bundle-length study; fig_baselines.png: configs/campaigns/allocator-specs.yaml) and the four channel sweeps of
# docs/figures/beyond-the-paper.md (docs/figures/beyond-the-paper/SWEEP/), each from an in-process run
# of its campaign and `mrtb analyze`, so that what the docs show comes from a run, not from typing; the
# text of beyond-the-paper.md is then written from the stored tables by scripts/beyond-the-paper.py
# (a step of its own: `python3 scripts/beyond-the-paper.py write` rewrites the page from the tables
# alone, and ctest beyond_the_paper_page checks that the page is what it writes).
# Usage (from the repository):
#   bash scripts/docs-figures.sh [RUNS_DIR]      # default RUNS_DIR: runs
# Existing campaign folders are resumed (a finished campaign is not run again). 126,000 runs: a few
# minutes on 2 cores. MRTB= picks the mrtb binary (default build/bin/mrtb).
set -euo pipefail
cd "$(dirname "$0")/.."
MRTB=${MRTB:-$PWD/build/bin/mrtb}
RUNS=${1:-runs}
[ -x "$MRTB" ] || { echo "docs-figures: $MRTB not found (build first: bash scripts/build.sh)" >&2; exit 2; }

# Runs campaign $1 in-process into $2. Exit 3 = some runs failed (the loss sweep has one deterministic
# stagnation, left out of its analysis by --drop-unpaired); anything else stops the script.
run_campaign() {
  local rc=0
  "$MRTB" campaign "$1" --transport inproc --out "$2" --progress none || rc=$?
  [ "$rc" = 0 ] || [ "$rc" = 3 ] || exit "$rc"
}

out="$RUNS/study-inproc"
echo "docs-figures: bundle-length study -> $out"
run_campaign configs/campaigns/bundle-length-study.yaml "$out"
"$MRTB" analyze "$out" --out "$out/analysis" --quiet
cp "$out/analysis/report.md" docs/figures/study-report.md
cp "$out/analysis/fig_q_curves.png" "$out/analysis/fig_references.png" docs/figures/

# Allocator specs beside a bound-free baseline (140 runs): the example of fig_baselines.
out="$RUNS/allocator-specs"
echo "docs-figures: allocator specs -> $out"
run_campaign configs/campaigns/allocator-specs.yaml "$out"
"$MRTB" analyze "$out" --out "$out/analysis" --quiet
cp "$out/analysis/fig_baselines.png" docs/figures/

# The analysis of each sweep: its channels in increasing severity (the reference first) and axis.
declare -A ARGS=(
  [loss]='--drop-unpaired --channels bernoulli_0.0=0,bernoulli_0.05=0.05,bernoulli_0.1=0.1,bernoulli_0.15=0.15,bernoulli_0.25=0.25,bernoulli_0.35=0.35,bernoulli_0.5=0.5'
  [burst]='--channels ideal=0,burst_1=1,burst_2=2,burst_4=4,burst_8=8'
  [delay]='--channels delay_0.04=0.04,delay_0.25=0.25,delay_1=1,delay_2=2 --axis-log'
  [rate]='--channels ideal=0,rate_400=2.5,rate_200=5,rate_100=10,rate_50=20'
)
declare -A AXIS=(
  [loss]='loss probability p'
  [burst]='mean burst length L (messages; 0 = ideal)'
  [delay]='mean delivery delay (s)'
  [rate]='seconds per kilobyte (1000 / rate in B/s; 0 = unlimited)'
)
for s in loss burst delay rate; do
  out="$RUNS/$s-sweep"
  echo "docs-figures: $s sweep -> $out"
  run_campaign "configs/campaigns/$s-sweep.yaml" "$out"
  # shellcheck disable=SC2086 # ARGS holds separate options
  "$MRTB" analyze "$out" ${ARGS[$s]} --axis-label "${AXIS[$s]}" --out "$out/analysis" --quiet
  dest="docs/figures/beyond-the-paper/$s"
  mkdir -p "$dest"
  for f in report.md channel_sweep.csv crossover.csv fig_sweep_references.png fig_sweep_cost.png \
           fig_sweep_q_curves.png; do
    cp "$out/analysis/$f" "$dest/$f"
  done
  # The rate sweep's page section also reads the senders' queues: message size, drops, waits.
  if [ "$s" = rate ]; then /usr/bin/python3 scripts/beyond-the-paper.py links "$out/link_performance.csv" "$dest/link_summary.csv"; fi
done
/usr/bin/python3 scripts/beyond-the-paper.py write docs/figures
echo "docs-figures: docs/figures/study-report.md, fig_q_curves.png, fig_references.png, fig_baselines.png and"
echo "docs-figures: docs/figures/beyond-the-paper/{loss,burst,delay,rate} and beyond-the-paper.md rewritten"
