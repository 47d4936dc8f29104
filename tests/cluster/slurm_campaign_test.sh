#!/usr/bin/env bash
# The `cluster` test: scripts/slurm-campaign.sh against a real, private, single-node Slurm
# cluster on this machine.
#
#   tests/cluster/slurm_campaign_test.sh MRTB_BIN SOURCE_DIR
#
# 1. installs slurm-wlm and munge (scripts/install-slurm.sh), needs root;
# 2. starts munged, slurmctld and slurmd with scripts/local-slurm.sh up (the recipe of docs/campaigns.md:
#    generated key and slurm.conf, 127.0.0.1 only, ports chosen free, state in a temporary folder);
#    nothing of the system's own munge/slurm configuration is used or changed;
# 3. submits configs/campaigns/ci-small.yaml as a job array of 4 shards with scripts/slurm-campaign.sh
#    (3 scenarios: shards 1-3 hold one each with its 12 runs, shard 4 is empty and says so),
#    cancels shard 1 mid-run (scancel) and the merge job that then waits for ever, resubmits shard 1
#    (TASKS=1 scripts/slurm-campaign.sh ...), waits for the new merge job (bounded), checks that the
#    resumed shard lost and repeated nothing (journal counts) and that the merged tables are
#    byte-identical to `mrtb campaign` of the same file on this machine, then analyses the merged folder
#    (same results as the reference's analysis);
# 4. stops the cluster with scripts/local-slurm.sh down (its daemons by pid) on exit (also on failure or
#    Ctrl-C), checks nothing of it is left, and removes the folder.
# Exit 0 pass, 1 fail, 77 skipped (not root, no sudo).
set -euo pipefail
MRTB=$(realpath "$1")
SRC=$(realpath "$2")
CAMPAIGN=$SRC/configs/campaigns/ci-small.yaml
N=4
STEP_TIMEOUT=${SLURM_TEST_TIMEOUT:-240}   # seconds, per wait

say() { echo "[slurm-test $(date +%T)] $*"; }
fail() { echo "[slurm-test] FAIL: $*" >&2; exit 1; }

if [[ $(id -u) -ne 0 ]]; then
  # slurmd must run as root to start jobs as the submitting user; munged's key must be owned by it.
  echo "[slurm-test] SKIP: needs root (slurmd runs jobs as root here)" >&2
  exit 77
fi

bash "$SRC/scripts/install-slurm.sh"
for b in munged slurmctld slurmd sbatch squeue scancel scontrol sinfo; do
  command -v "$b" >/dev/null || fail "$b not found after scripts/install-slurm.sh"
done

T=$(mktemp -d /tmp/mrtb-slurm-test-XXXXXX)
chmod 755 "$T"                       # jobs (run as root here) and daemons read it
# Every process this test starts (daemons, and through sbatch's exported environment every job process)
# carries this mark in its environment (slurmstepd: files of the folder open): the final sweep and the
# watchdog find them by it.
export MRTB_SLURM_TEST_DIR=$T
MARK="MRTB_SLURM_TEST_DIR=$T"
DEADLINE=$((SECONDS + ${SLURM_TEST_BUDGET:-480}))  # every wait ends before this (ctest's TIMEOUT is 600)
WATCHDOG=
our_pids() {  # pids carrying the mark, except this shell (and the watchdog); bash builtins only
  local d p e env
  for d in /proc/[0-9]*; do
    p=${d#/proc/}
    [[ $p == "$$" || $p == "$BASHPID" || $p == "${WATCHDOG:-x}" ]] && continue
    mapfile -d '' -t env 2>/dev/null < "$d/environ" || continue
    for e in "${env[@]}"; do [[ "$e" == "$MARK" ]] && { echo "$p"; continue 2; }; done
    # slurmd starts slurmstepd with a clean environment; ours hold the folder's log files open.
    read -r e 2>/dev/null < "$d/comm" || continue
    if [[ "$e" == slurmstepd ]]; then
      for e in "$d"/fd/*; do [[ "$(readlink "$e" 2>/dev/null)" == "$T/"* ]] && { echo "$p"; continue 2; }; done
    fi
  done
  return 0
}
cleanup() {
  local rc=$?
  set +e
  if [[ -n "$WATCHDOG" ]]; then kill -KILL "$WATCHDOG" 2>/dev/null; wait "$WATCHDOG" 2>/dev/null; WATCHDOG=; fi
  if [[ $rc -ne 0 && $rc -ne 77 ]]; then
    echo "---- logs ($T) ----" >&2
    for f in "$T"/cluster/*.log "$T"/out/logs/*.out "$T"/*.txt; do
      [[ -f "$f" ]] && { echo "== $f" >&2; tail -n 40 "$f" >&2; }
    done
  fi
  # The cluster's jobs, then its daemons by pid, and the job processes slurmd left (the recipe's down).
  if [[ -n "${CLUSTER_UP:-}" ]]; then bash "$SRC/scripts/local-slurm.sh" down "$T/cluster" >&2 || rc=1; fi
  # Nothing of ours may be left (a job process slurmd did not reap, a slurmstepd): kill it and fail.
  local left
  left=$(our_pids)
  left=${left//$'\n'/ }
  if [[ -n "${left// /}" ]]; then
    echo "[slurm-test] FAIL: processes left after stopping the cluster: $left" >&2
    ps -o pid,ppid,args -p "$(echo $left | tr " " ",")" >&2
    kill -KILL $left 2>/dev/null
    [[ $rc -eq 0 ]] && rc=1
  fi
  if [[ -n "${KEEP_SLURM_TEST_DIR:-}" ]]; then echo "[slurm-test] kept $T" >&2; else rm -rf "$T"; fi
  exit $rc
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
# Watchdog, in its own process group: if this script is killed outright (SIGKILL, e.g. by a harness),
# it kills what the script started (found by the mark) and removes the folder.
SCRIPT_PID=$$
mkfifo "$T/watchdog.fifo"
set -m
(
  trap '' INT TERM HUP
  set +e
  WATCHDOG=$BASHPID
  exec 3<> "$T/watchdog.fifo"   # read -t on it: a one-second pause without a child process
  while kill -0 "$SCRIPT_PID" 2>/dev/null; do read -r -t 1 -u 3 _ || true; done
  for p in $(our_pids); do kill -KILL "$p" 2>/dev/null; done
  [[ -n "${KEEP_SLURM_TEST_DIR:-}" ]] || rm -rf "$T"
) </dev/null >/dev/null 2>&1 &
WATCHDOG=$!
set +m

wait_for() {  # wait_for SECONDS DESCRIPTION COMMAND...: polls every 0.2 s
  local limit=$1 what=$2; shift 2
  local t0=$SECONDS
  until "$@" >/dev/null 2>&1; do
    ((SECONDS - t0 < limit)) || fail "timed out after ${limit}s waiting for $what"
    ((SECONDS < DEADLINE)) || fail "the test's time budget ran out waiting for $what"
    sleep 0.2
  done
}

# ---- the cluster: scripts/local-slurm.sh (the recipe users run), its state in $T/cluster; one node on
# 127.0.0.1 with 4 CPUs so all 4 shards run at once ----
CLUSTER_UP=1
CPUS=4 bash "$SRC/scripts/local-slurm.sh" up "$T/cluster" > "$T/up.txt" 2>&1 || { cat "$T/up.txt" >&2; fail "scripts/local-slurm.sh up failed"; }
export SLURM_CONF=$T/cluster/slurm.conf
say "cluster $(head -1 "$T/up.txt")"

# ---- the reference: the same campaign file on this machine, outside Slurm ----
say "reference: mrtb campaign ci-small.yaml (single machine)"
"$MRTB" campaign "$CAMPAIGN" --out "$T/ref" --progress none > "$T/ref.txt" 2>&1 || fail "reference campaign failed"

# ---- submit the array of 4 shards (and its merge job) ----
OUT=$T/out
export MRTB CPUS=1 TIME=00:20:00
SUB=$(bash "$SRC/scripts/slurm-campaign.sh" "$CAMPAIGN" "$N" "$OUT") || fail "slurm-campaign.sh failed: $SUB"
echo "$SUB"
ARRAY_JOB=$(sed -n 's/^submitted shards: job array \([0-9]*\) .*merge: job \([0-9]*\) .*/\1/p' <<< "$SUB")
MERGE_JOB=$(sed -n 's/^submitted shards: job array \([0-9]*\) .*merge: job \([0-9]*\) .*/\2/p' <<< "$SUB")
[[ -n "$ARRAY_JOB" && -n "$MERGE_JOB" ]] || fail "cannot read the job ids from: $SUB"

# ---- cancel shard 1 once it has recorded a run, before it finishes ----
S1=$OUT/shard-1-of-$N
recorded() {  # runs recorded in a shard's journal (0 before it exists)
  "$MRTB" campaign "$CAMPAIGN" --shard "$1/$N" --out "$OUT/shard-$1-of-$N" --status 2>/dev/null \
    | sed -n 's/.*): \([0-9]*\)\/[0-9]* runs recorded.*/\1/p' || true
}
S1_TOTAL=$("$MRTB" campaign "$CAMPAIGN" --shard "1/$N" --list | wc -l)
has_one_record() { local n; n=$(recorded 1); [[ -n "$n" && "$n" -ge 1 ]]; }
wait_for "$STEP_TIMEOUT" "shard 1 to record its first run" has_one_record
[[ ! -f "$S1/manifest.yaml" ]] || fail "shard 1 finished before it could be cancelled"
scancel "${ARRAY_JOB}_1"
task_gone() { [[ -z "$(squeue -h -j "${ARRAY_JOB}_1" -o %i 2>/dev/null)" ]]; }
wait_for 60 "the cancelled task to leave the queue" task_gone
[[ ! -f "$S1/manifest.yaml" ]] || fail "shard 1 finished although it was cancelled"
K=$(recorded 1)
((K >= 1 && K < S1_TOTAL)) || fail "cancelled shard 1 holds $K of $S1_TOTAL runs (want 1..$((S1_TOTAL - 1)))"
cp "$S1/journal.mrtbj" "$T/shard1-journal-at-cancel"
# The journal as the cancel left it (a run in flight whose processes died first may have been recorded
# as a failed attempt before the campaign process itself was killed: F0 such attempts).
mkdir -p "$T/at-cancel" && cp "$S1/journal.mrtbj" "$T/at-cancel/"
AT_CANCEL=$("$MRTB" campaign "$CAMPAIGN" --shard "1/$N" --out "$T/at-cancel" --status)
F0=$(sed -n 's/.* runs recorded, [0-9]* ok, \([0-9]*\) failed attempts.*/\1/p' <<< "$AT_CANCEL")
[[ -n "$F0" ]] || fail "cannot read the cancelled journal's status: $AT_CANCEL"
say "cancelled shard 1 after $K/$S1_TOTAL runs ($F0 failed attempts recorded)"

# The merge job depends on every task (afterok): with task 1 cancelled it must not run; once the other
# tasks are done it waits for ever (DependencyNeverSatisfied) and is cancelled, as on a real cluster.
others_done() { [[ -z "$(squeue -h -j "$ARRAY_JOB" -o %i 2>/dev/null)" ]]; }
wait_for "$STEP_TIMEOUT" "shards 2-$N to finish" others_done
sleep 2
MSTATE=$(squeue -h -j "$MERGE_JOB" -o '%T %r' 2>/dev/null || true)
say "first merge job $MERGE_JOB: ${MSTATE:-gone}"
[[ ! -d "$OUT/merged" ]] || fail "a merge ran although shard 1 was cancelled"
[[ -z "$MSTATE" || "$MSTATE" == PENDING* ]] || fail "first merge job is $MSTATE, expected it pending"
scancel "$MERGE_JOB" 2>/dev/null || true
merge_gone() { [[ -z "$(squeue -h -j "$MERGE_JOB" -o %i 2>/dev/null)" ]]; }
wait_for 60 "the first merge job to leave the queue" merge_gone

# ---- resubmit shard 1 only (and a new merge job) ----
SUB2=$(TASKS=1 bash "$SRC/scripts/slurm-campaign.sh" "$CAMPAIGN" "$N" "$OUT") || fail "resubmission failed: $SUB2"
echo "$SUB2"
MERGE2=$(sed -n 's/^submitted shards: job array \([0-9]*\) .*merge: job \([0-9]*\) .*/\2/p' <<< "$SUB2")
[[ -n "$MERGE2" ]] || fail "cannot read the merge job id from: $SUB2"
all_done() { [[ -z "$(squeue -h -o %i 2>/dev/null)" ]]; }
wait_for "$STEP_TIMEOUT" "the shards and the merge job to finish" all_done
[[ -f "$OUT/merged/manifest.yaml" ]] || fail "no merged manifest (merge job failed?)"

# ---- no loss, no repetition ----
for I in $(seq 1 $N); do
  [[ -f "$OUT/shard-$I-of-$N/manifest.yaml" ]] || fail "shard $I not finished"
done
# A shard holds whole scenarios: ci-small's 3 scenarios fill shards 1-3 and shard 4 says it is empty.
grep -q "shard 4/$N holds no runs: a shard holds whole scenarios and the campaign has 3 scenario(s)" \
  "$OUT/logs/shard-4.out" || fail "the empty shard 4 did not say so: $(cat "$OUT/logs/shard-4.out")"
# --status counts every run with a record; resume counts the finished ones: a run the cancel caught in
# flight has one failed attempt (F0 of them, retries left) and runs again.
DONE0=$((K - F0))
grep -q "resuming, $DONE0/$S1_TOTAL runs already in the journal" "$OUT/logs/shard-1.out" \
  || fail "the resubmitted shard 1 did not resume from $DONE0 runs ($K recorded, $F0 failed attempts at the cancel)"
# What was recorded before the cancel is still there, byte for byte (the journal only grew) ...
SIZE_AT_CANCEL=$(stat -c %s "$T/shard1-journal-at-cancel")
cmp -n "$SIZE_AT_CANCEL" "$T/shard1-journal-at-cancel" "$S1/journal.mrtbj" >/dev/null 2>&1 \
  || fail "shard 1's journal lost or rewrote records recorded before the cancel"
# ... and every run of the shard is in it exactly once (no run repeated, none lost).
STATUS=$("$MRTB" campaign "$CAMPAIGN" --shard "1/$N" --out "$S1" --status)
echo "$STATUS"
grep -q "): $S1_TOTAL/$S1_TOTAL runs recorded, $S1_TOTAL ok, $F0 failed attempts" <<< "$STATUS" \
  || fail "shard 1's journal: $STATUS (want $S1_TOTAL ok and only the $F0 failed attempts of the cancel)"
ATTEMPTS=$(sed -n 's/^  attempts: \([0-9]*\)$/\1/p' "$S1/manifest.yaml")
[[ "$ATTEMPTS" == "$((S1_TOTAL + F0))" ]] \
  || fail "shard 1 made $ATTEMPTS attempts for $S1_TOTAL runs and $F0 failed attempts (repetition)"
grep -q "^  from_earlier_sessions: $DONE0$" "$S1/manifest.yaml" || fail "manifest: not $DONE0 runs from the cancelled session"
grep -q "^  runs: 36$" "$OUT/merged/manifest.yaml" || fail "merged manifest does not count 36 runs"

# ---- the merged tables are the single-machine campaign's, byte for byte ----
for f in trial_summary.csv system_performance.csv robot_performance.csv target_performance.csv link_performance.csv; do
  cmp "$T/ref/$f" "$OUT/merged/$f" || fail "$f differs between the Slurm merge and the single-machine campaign"
done
if [[ -f "$T/ref/drop_trace.csv" || -f "$OUT/merged/drop_trace.csv" ]]; then
  cmp "$T/ref/drop_trace.csv" "$OUT/merged/drop_trace.csv" || fail "drop_trace.csv differs"
fi
say "merged tables byte-identical to the single-machine campaign"
# The merged folder resumes like a campaign folder: nothing is run again, the tables stay the same.
cp "$OUT/merged/system_performance.csv" "$T/merged-system_performance.csv"
"$MRTB" campaign "$CAMPAIGN" --out "$OUT/merged" --progress none > "$T/resume-merged.txt" 2>&1 \
  || fail "mrtb campaign --out merged failed: $(cat "$T/resume-merged.txt")"
grep -q "36 from earlier sessions, 0 run now" "$T/resume-merged.txt" \
  || fail "resuming the merged folder ran something: $(cat "$T/resume-merged.txt")"
cmp "$T/merged-system_performance.csv" "$OUT/merged/system_performance.csv" || fail "resume changed the merged tables"

# ---- analysis of the merged folder: the same results as the reference's ----
"$MRTB" analyze "$OUT/merged" --out "$T/analysis-merged" > "$T/analyze-merged.txt" 2>&1 || fail "mrtb analyze failed"
"$MRTB" analyze "$T/ref" --out "$T/analysis-ref" > "$T/analyze-ref.txt" 2>&1 || fail "mrtb analyze (reference) failed"
[[ -f "$T/analysis-merged/report.md" ]] || fail "no report.md from mrtb analyze"
# Every analysis output but the two that name the source folder and the time taken.
for f in "$T"/analysis-ref/*; do
  case $(basename "$f") in run_info.csv | report.md) continue ;; esac
  cmp "$f" "$T/analysis-merged/$(basename "$f")" || fail "analysis output $(basename "$f") differs"
done
say "PASS"
