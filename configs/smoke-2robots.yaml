# Two-robot smoke test of the DDS testbed (the CI smoke test runs it and compares with inproc).
mission:
  grid_size: 19
  robots: 2
  layout: edge_even
  scenario_file: scenarios/known_visit_10target_300.csv
  first_trial: 0
  num_trials: 2
allocator:
  name: acbba
  bundle_length: 3
channel:
  model: bernoulli
  p: 0.25
caps:
  max_events: 20000
  max_stagnant_events: 2000
seed: 0
testbed:
  transport: dds
  wall_clock_limit_s: 60
  teardown_grace_s: 2
output:
  dir: runs/smoke-2robots
