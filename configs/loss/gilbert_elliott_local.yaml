# Gilbert-Elliott with local decisions (what real time uses): a bursty chain, pGG 0.90, pBB 0.70 (mean loss 0.25, mean loss burst 3.3), collision intents protected. Each link's chain steps once per unprotected message, so the unprotected messages see pBB (docs/netem.md, "Decision sources").
# A small variant of configs/default.yaml (mrtb run configs/loss/gilbert_elliott_local.yaml --transport inproc|dds). Only the channel: section differs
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
  dir: runs/loss_gilbert_elliott_local
channel:
  model: gilbert_elliott
  form: reference
  p_gg: 0.90                  # GOOD stays GOOD
  p_bb: 0.70                  # BAD stays BAD
  initial_good: 0.90
  protected: [collision_intent]
  decisions: local
