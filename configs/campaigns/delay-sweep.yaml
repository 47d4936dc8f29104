# Beyond the paper: does latency move the reference bundle length?
# No loss; delivery delay uniform with mean 0.04 (the study's ideal channel), 0.25, 1 and 2 s, jitter
# +-0.01 s (a robot steps every ~1.6 s, so 1 and 2 s delay a message by one or more steps).
# 300 study scenarios x 3 allocators x 6 B x 4 channels = 21,600 runs.
#
#   mrtb campaign configs/campaigns/delay-sweep.yaml --transport inproc
#   mrtb analyze runs/delay-sweep ...   # the channels and axis: scripts/docs-figures.sh, which runs
#                                    # and analyses all four sweeps into docs/figures/beyond-the-paper/
campaign: delay-sweep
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
    - {name: delay_0.04, model: ideal}   # the ideal model's default delay: the study's ideal channel
    - {name: delay_0.25, model: ideal, delay: {kind: uniform, mean_s: 0.25, jitter_s: 0.01}}
    - {name: delay_1, model: ideal, delay: {kind: uniform, mean_s: 1.0, jitter_s: 0.01}}
    - {name: delay_2, model: ideal, delay: {kind: uniform, mean_s: 2.0, jitter_s: 0.01}}
retries: 2
transport: dds
output: {dir: runs/delay-sweep}
