# Rayleigh-style: distance path loss and Rayleigh fading against a sensitivity (spec 5.3, appendix B defaults; the study's sensitivity was -50.66 dBm).
# A small variant of configs/default.yaml (mrtb run configs/loss/rayleigh_style.yaml --transport inproc|dds). Only the channel: section differs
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
  dir: runs/loss_rayleigh_style
channel:
  model: rayleigh_style
  sensitivity_dbm: -50.66
  tx_dbm: 30.0
  pl_ref_db: 40.0
  exponent: 3.0
  d_ref_m: 1.0
  cell_m: 1.0
