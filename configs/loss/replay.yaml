# Replay: the fates and delays come from a drop trace instead of a model. traces/bernoulli_trial0.csv is
# the drop_trace.csv of `bernoulli.yaml` (HIPC, trial 0) run with `channel: {trace: true}`; replaying it with
# the same allocator and seed reproduces that run's tables (docs/netem.md, "Replay"). To regenerate the
# trace: run bernoulli.yaml with `trace: true` added to its channel and --num-trials 1, and copy the run
# folder's drop_trace.csv to traces/bernoulli_trial0.csv.
# A small variant of configs/default.yaml (mrtb run configs/loss/replay.yaml --transport inproc|dds).
mission:
  grid_size: 19
  robots: 4
  layout: edge_even
  scenario_file: ../scenarios/known_visit_10target_300.csv
  first_trial: 0
  num_trials: 1               # the trace holds trial 0 only
allocator:
  name: hipc
  bundle_length: 3
caps:
  max_events: 20000
  max_stagnant_events: 2000
seed:
  base: 0
  mode: per_trial
testbed:
  transport: dds
  clock: virtual
  wall_clock_limit_s: 120
  teardown_grace_s: 2
  domain_base: 0
output:
  dir: runs/loss_replay
channel:
  model: replay
  trace_file: traces/bernoulli_trial0.csv   # relative to this file's folder
  missing: error              # a (sender, receiver, msg_seq) not in the trace: error | deliver | drop
