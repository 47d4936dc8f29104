# Allocator levels as labelled specs (docs/campaigns.md "Allocator levels"): ACBBA with all task cells
# and with at most 3 candidate cells side by side, HIPC, and the nearest-target baseline run once per
# scenario (bundle: none). 10 scenarios x (3 levels x 2 B + 1 bound-free) x 2 channels = 140 runs.
#   mrtb campaign configs/campaigns/allocator-specs.yaml --transport inproc --progress lines
#   mrtb analyze runs/allocator-specs
campaign: allocator-specs
base:
  mission: {grid_size: 19, robots: 4, layout: edge_even}
  shell: {blocked_goal_rule: legacy}
  caps: {max_events: 20000, max_stagnant_events: 2000}
  seed: {base: 0, mode: per_trial}
  testbed: {wall_clock_limit_s: 60}
factors:
  scenario_sets:
    - {name: t10, file: ../scenarios/known_visit_10target_300.csv, num_trials: 10}
  allocators:
    - acbba
    - {label: acbba-c3, name: acbba, max_candidate_cells: 3}
    - hipc
    - {label: nearest, name: nearest, bundle: none}
  bundle_lengths: [1, 3]
  channels:
    - {name: ideal, model: ideal}
    - {name: bernoulli_0.25, model: bernoulli, p: 0.25}
retries: 1
transport: dds
output: {dir: runs/allocator-specs}
