# A quick slice of the bundle-length study for a demo: the first 10 ten-target scenarios x
# ACBBA, PI, HIPC x B in {1, 3, 12} x {ideal, Bernoulli 0.25} = 180 runs (seconds in-process,
# well under two minutes over DDS on a 2-core machine).
#   mrtb campaign configs/campaigns/quick-slice.yaml
#   mrtb analyze runs/quick-slice
campaign: quick-slice
base:
  mission: {grid_size: 19, robots: 4, layout: edge_even}
  shell: {blocked_goal_rule: legacy}
  caps: {max_events: 20000, max_stagnant_events: 2000}
  seed: {base: 0, mode: per_trial}
  testbed: {wall_clock_limit_s: 120}
factors:
  scenario_sets:
    - {name: t10, file: ../scenarios/known_visit_10target_300.csv, num_trials: 10}
  allocators: [acbba, pi, hipc]
  bundle_lengths: [1, 3, 12]
  channels:
    - {name: ideal, model: ideal}
    - {name: bernoulli_0.25, model: bernoulli, p: 0.25}
retries: 2
transport: dds
output: {dir: runs/quick-slice}
