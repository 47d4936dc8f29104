# Beyond the paper: the reference bundle length as a function of the loss level.
# ACBBA, PI, HIPC x B in {1, 2, 3, 5, 8, 12} x Bernoulli p in {0, 0.05, 0.1, 0.15, 0.25, 0.35, 0.5}
# on the 300 paired study scenarios: 300 x 3 x 6 x 7 = 37,800 runs. Study settings as in
# bundle-length-study.yaml. p = 0 is the reference level (a Bernoulli channel that never drops; it
# takes the same draws as the others, so it is not the `ideal` model's trial stream).
#
#   mrtb campaign configs/campaigns/loss-sweep.yaml --transport inproc
#   mrtb analyze runs/loss-sweep ...   # the channels and axis: scripts/docs-figures.sh, which runs
#                                    # and analyses all four sweeps into docs/figures/beyond-the-paper/
campaign: loss-sweep
base:
  mission: {grid_size: 19, robots: 4, layout: edge_even}
  shell: {blocked_goal_rule: legacy}
  caps: {max_events: 20000, max_stagnant_events: 2000}
  seed: {base: 0, mode: per_trial}
  testbed: {wall_clock_limit_s: 120, teardown_grace_s: 2}
factors:
  scenario_sets:
    - {name: t10, file: ../scenarios/known_visit_10target_300.csv}
  allocators: [acbba, pi, hipc]
  bundle_lengths: [1, 2, 3, 5, 8, 12]
  channels:
    - {name: bernoulli_0.0, model: bernoulli, p: 0.0}
    - {name: bernoulli_0.05, model: bernoulli, p: 0.05}
    - {name: bernoulli_0.1, model: bernoulli, p: 0.1}
    - {name: bernoulli_0.15, model: bernoulli, p: 0.15}
    - {name: bernoulli_0.25, model: bernoulli, p: 0.25}
    - {name: bernoulli_0.35, model: bernoulli, p: 0.35}
    - {name: bernoulli_0.5, model: bernoulli, p: 0.5}
retries: 2
transport: dds
output: {dir: runs/loss-sweep}
