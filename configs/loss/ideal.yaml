# Ideal channel: every message is delivered (after the delay).
# A small variant of configs/default.yaml (mrtb run configs/loss/ideal.yaml --transport inproc|dds). Only the channel: section differs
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
  dir: runs/loss_ideal
channel:
  model: ideal
  decisions: sequenced
  delay: {kind: uniform, mean_s: 0.04, jitter_s: 0.01}
  protected: [collision_intent]
