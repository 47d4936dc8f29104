# The bundle-length study: ACBBA, PI and HIPC at B in {1, 2, 3, 5, 8, 12} over an ideal
# channel and a Bernoulli(0.25) loss channel.
#   t10: the 300 paired ten-target scenarios of the study   -> 300 x 3 x 6 x 2 = 10,800 runs
#   t5, t20: 25 paired scenarios each from the project's generator with fixed seeds
#                                                            ->  25 x 3 x 6 x 2 x 2 = 1,800 runs
# Study settings: legacy blocked-goal rule, seed = trial id (per_trial mode, base 0),
# caps 20,000 events / 2,000 stagnant events.
#
#   mrtb campaign configs/campaigns/bundle-length-study.yaml            # over DDS, one run per core
#   mrtb campaign configs/campaigns/bundle-length-study.yaml --transport inproc
#   mrtb campaign configs/campaigns/bundle-length-study.yaml --shard 3/8   # one slice (see docs/campaigns.md)
campaign: bundle-length-study
base:
  mission: {grid_size: 19, robots: 4, layout: edge_even}
  shell: {blocked_goal_rule: legacy}
  caps: {max_events: 20000, max_stagnant_events: 2000}
  seed: {base: 0, mode: per_trial}
  testbed: {wall_clock_limit_s: 120, teardown_grace_s: 2}
factors:
  scenario_sets:
    - {name: t10, file: ../scenarios/known_visit_10target_300.csv}
    - {name: t5, generate: {grid: 19, robots: 4, targets: 5, count: 25, seed: 5}}
    - {name: t20, generate: {grid: 19, robots: 4, targets: 20, count: 25, seed: 20}}
  allocators: [acbba, pi, hipc]
  bundle_lengths: [1, 2, 3, 5, 8, 12]
  channels:
    - {name: ideal, model: ideal}
    - {name: bernoulli_0.25, model: bernoulli, p: 0.25}
retries: 2
transport: dds
output: {dir: runs/bundle-length-study}
