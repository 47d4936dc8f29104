# A small campaign for CI: 3 scenarios x 3 allocators x 2 bundle lengths x 2 channels = 36 runs.
#   mrtb campaign configs/campaigns/ci-small.yaml --transport inproc --progress lines
campaign: ci-small
base:
  mission: {grid_size: 19, robots: 4, layout: edge_even}
  shell: {blocked_goal_rule: legacy}
  caps: {max_events: 20000, max_stagnant_events: 2000}
  seed: {base: 0, mode: per_trial}
  testbed: {wall_clock_limit_s: 60}
factors:
  scenario_sets:
    - {name: t10, file: ../scenarios/known_visit_10target_300.csv, num_trials: 3}
  allocators: [acbba, pi, hipc]
  bundle_lengths: [1, 3]
  channels:
    - {name: ideal, model: ideal}
    - {name: bernoulli_0.25, model: bernoulli, p: 0.25}
retries: 1
transport: dds
output: {dir: runs/ci-small}
