# Link matrix: a drop probability per ordered pair of robots, with a default.
# A small variant of configs/default.yaml (mrtb run configs/loss/link_matrix.yaml --transport inproc|dds). Only the channel: section differs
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
  dir: runs/loss_link_matrix
channel:
  model: link_matrix
  default_p: 0.1
  links:
    - {from: 0, to: 3, p: 0.6, both: true}   # the two far corners hear each other badly
    - {from: 1, to: 2, p: 0.0}               # a clean one-way link
