# The study's mission on the DDS testbed: 19x19 grid, 4 robots, 10 known targets per trial,
# Bernoulli loss 0.25 (collision intents protected), HIPC with bundle length 3.
#   mrtb run configs/default.yaml                 # every robot its own process, over Cyclone DDS
#   mrtb run configs/default.yaml --transport inproc
mission:
  grid_size: 19
  robots: 4
  layout: edge_even
  scenario_file: scenarios/known_visit_10target_300.csv   # relative to this file's folder
  first_trial: 0
  num_trials: 10
allocator:
  name: hipc
  bundle_length: 3
channel:
  model: bernoulli
  p: 0.25
  delay: {kind: uniform, mean_s: 0.04, jitter_s: 0.01}
  protected: [collision_intent]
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
  dir: runs/default
