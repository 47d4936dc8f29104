# Gilbert-Elliott with tc-netem's parameters (loss gemodel p r 1-h 1-k): bursty loss, stationary loss pi_G(1-k) + pi_B(1-h), pi_B = p/(p+r) = 0.2, mean bad burst 1/r = 4 messages.
# A small variant of configs/default.yaml (mrtb run configs/loss/gilbert_elliott_netem.yaml --transport inproc|dds). Only the channel: section differs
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
  dir: runs/loss_gilbert_elliott_netem
channel:
  model: gilbert_elliott
  form: netem
  p: 0.0625                   # P(GOOD -> BAD)
  r: 0.25                     # P(BAD -> GOOD)
  one_minus_h: 0.9            # loss probability in BAD
  one_minus_k: 0.01           # loss probability in GOOD
