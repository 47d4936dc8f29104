# Partition: robots {0, 1} are cut from {2, 3} from t = 30 s to t = 90 s, over the study's Bernoulli channel.
# A small variant of configs/default.yaml (mrtb run configs/loss/schedule_partition.yaml --transport inproc|dds). Only the channel: section differs
# between the files of configs/loss/; see docs/netem.md for every key.
mission:
  grid_size: 19
  robots: 4
  layout: edge_even
  scenario_file: ../scenarios/known_visit_10target_300.csv
  first_trial: 0
  num_trials: 10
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
  dir: runs/loss_schedule_partition
channel:
  model: schedule
  base: {model: bernoulli, p: 0.25}
  events:
    - {at: 30.0, action: partition, robots: [0, 1]}
    - {at: 90.0, action: heal}
