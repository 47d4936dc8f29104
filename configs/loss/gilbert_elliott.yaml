# Gilbert-Elliott, the reference's form (spec 5.3; CLI name gilbert_elliot): pGG 0.75, pBB 0.25 is the study's ge_075.
# A small variant of configs/default.yaml (mrtb run configs/loss/gilbert_elliott.yaml --transport inproc|dds). Only the channel: section differs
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
  dir: runs/loss_gilbert_elliott
channel:
  model: gilbert_elliott      # 'gilbert_elliot' is accepted too
  form: reference
  p_gg: 0.75                  # GOOD stays GOOD
  p_bb: 0.25                  # BAD stays BAD (default 1 - p_gg)
  initial_good: 0.90          # first use of a link: GOOD iff random() < 0.90
