#!/usr/bin/env bash
# Runs an mrtb campaign as a Slurm job array: array task I of N runs shard I/N (its own output folder
# and journal), and a dependent job merges the shards into the campaign's combined tables.
#
#   scripts/slurm-campaign.sh CAMPAIGN.yaml N [OUT_DIR] [-- extra `mrtb campaign` options]
#       submits the array (tasks 1..N) and the merge job; OUT_DIR defaults to runs/<campaign file stem>
#
# Inside the array (SLURM_ARRAY_TASK_ID set) the same script is the shard worker. A shard that was
# killed, pre-empted or timed out resumes where it stopped when the task is run again
# (`scontrol requeue JOBID_I`, or resubmit with --array=I): finished runs are never repeated.
# Resubmit only some tasks with TASKS (an sbatch --array list, e.g. TASKS=3,7): they resume, and a new
# merge job (after them) merges all N shard folders.
# Environment: MRTB (path to the mrtb tool, default: mrtb on PATH, else this checkout's build/bin/mrtb), SBATCH_EXTRA (more sbatch options,
# e.g. "--partition=short --account=xyz"), CPUS (cores per shard, default 4), TIME (per shard, default
# 04:00:00), MEM (memory per shard, default: the cluster's default), TASKS (default 1-N).
set -euo pipefail

# The mrtb tool: $MRTB, else mrtb on PATH, else this checkout's build/bin/mrtb.
MRTB=${MRTB:-$(command -v mrtb || echo "$(cd "$(dirname "$0")/.." && pwd)/build/bin/mrtb")}

if [[ -n "${SLURM_ARRAY_TASK_ID:-}" ]]; then
  # ---- shard worker ----
  CAMPAIGN=$1; N=$2; OUT=$3; shift 3
  [[ "${1:-}" == "--" ]] && shift
  I=$SLURM_ARRAY_TASK_ID
  exec "$MRTB" campaign "$CAMPAIGN" --shard "$I/$N" --jobs "${SLURM_CPUS_PER_TASK:-1}" \
    --out "$OUT/shard-$I-of-$N" --progress lines "$@"
fi

# ---- submit ----
if [[ $# -lt 2 ]]; then
  sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
fi
CAMPAIGN=$(realpath "$1"); N=$2; shift 2
OUT=runs/$(basename "$CAMPAIGN" .yaml)
if [[ $# -gt 0 && "$1" != "--" ]]; then OUT=$1; shift; fi
[[ "${1:-}" == "--" ]] && shift
OUT=$(realpath -m "$OUT")
mkdir -p "$OUT/logs"

# The jobs run a copy of this script from Slurm's spool, where this checkout's build/bin is not beside
# it: they get the tool's absolute path in their environment (sbatch exports ours).
command -v "$MRTB" > /dev/null || { echo "slurm-campaign.sh: no mrtb tool at $MRTB (set MRTB)" >&2; exit 2; }
MRTB=$(realpath "$(command -v "$MRTB")")
export MRTB

# Fail early (exit 2) on a bad campaign file, before anything is queued.
"$MRTB" campaign "$CAMPAIGN" --list > /dev/null

TASKS=${TASKS:-1-$N}
MEM_OPT=()
[[ -n "${MEM:-}" ]] && MEM_OPT=(--mem="$MEM")
ARRAY_JOB=$(sbatch --parsable --job-name="mrtb-$(basename "$CAMPAIGN" .yaml)" --array="$TASKS" \
  --cpus-per-task="${CPUS:-4}" --time="${TIME:-04:00:00}" "${MEM_OPT[@]}" --open-mode=append \
  --output="$OUT/logs/shard-%a.out" ${SBATCH_EXTRA:-} "$0" "$CAMPAIGN" "$N" "$OUT" -- "$@")
MERGE_JOB=$(sbatch --parsable --job-name="mrtb-merge" --dependency="afterok:$ARRAY_JOB" \
  --cpus-per-task=1 --time=00:30:00 --output="$OUT/logs/merge.out" ${SBATCH_EXTRA:-} \
  --wrap "\"$MRTB\" merge \"$OUT\"/shard-*-of-$N --out \"$OUT/merged\"")
echo "submitted shards: job array $ARRAY_JOB ($TASKS of 1-$N), merge: job $MERGE_JOB -> $OUT/merged"
echo "watch: squeue -j $ARRAY_JOB,$MERGE_JOB;  per shard: $MRTB campaign $CAMPAIGN --shard I/$N --out $OUT/shard-I-of-$N --status"
