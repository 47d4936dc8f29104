#!/usr/bin/env bash
# Test programs remove their scratch folders when every test passed and keep them when asked
# (tests/support/scratch_cleanup.cpp): one test of test_observe that makes a scratch folder, run in a
# temporary directory of its own, once kept with MRTB_TEST_KEEP_SCRATCH=1 and once as the suite runs it.
#   scratch_cleanup_test.sh BIN_DIR
set -euo pipefail
bin=$1
test=EventLog.RecordingChangesNoOutcomeAndTheLogHoldsEveryCount
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir "$work/kept" "$work/removed"
TMPDIR=$work/kept MRTB_TEST_KEEP_SCRATCH=1 "$bin/test_observe" --gtest_filter=$test >"$work/kept.log" 2>&1 ||
  { cat "$work/kept.log"; exit 1; }
kept=$(ls -A "$work/kept")
if [[ "$kept" != mrtb-observe-* ]]; then
  echo "FAIL: with MRTB_TEST_KEEP_SCRATCH=1 the test's scratch folder should stay; found: '$kept'"
  exit 1
fi
grep -q "scratch folder kept: $work/kept/mrtb-observe-" "$work/kept.log" ||
  { echo "FAIL: the kept folder's path is not printed"; cat "$work/kept.log"; exit 1; }
TMPDIR=$work/removed "$bin/test_observe" --gtest_filter=$test >"$work/removed.log" 2>&1 ||
  { cat "$work/removed.log"; exit 1; }
left=$(ls -A "$work/removed")
if [[ -n "$left" ]]; then
  echo "FAIL: a passing test program left in its temporary directory: $left"
  exit 1
fi
echo "ok: kept $kept when asked, nothing left otherwise"
