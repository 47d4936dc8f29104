# Schedule: time-stamped changes on top of a base model (a change at time t applies to messages published at t or later).
# A small variant of configs/default.yaml (mrtb run configs/loss/schedule.yaml --transport inproc|dds). Only the channel: section differs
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
  dir: runs/loss_schedule
channel:
  model: schedule
  base: {model: bernoulli, p: 0.1}
  events:
    - {at: 20.0, action: set_link, from: 0, to: 1, p: 0.8, both: true}
    - {at: 40.0, action: partition, robots: [0, 1]}          # {0,1} cut from {2,3}
    - {at: 60.0, action: heal}                               # back to the base model everywhere
    - {at: 80.0, action: blackout, robot: 2, until: 100.0}   # robot 2 hears and is heard by no one
