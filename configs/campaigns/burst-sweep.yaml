# Beyond the paper: does the burst length of the loss move the reference bundle length?
# Gilbert-Elliott (tc-netem gemodel form: every message in the bad state is lost, none in the good
# state) at a mean loss of 0.25 with mean burst lengths L = 1, 2, 4, 8 messages per link:
# r = 1/L (bad -> good), p = r/3 (good -> bad), stationary loss p/(p+r) = 0.25; plus the ideal
# channel as the reference; channel burst_L has mean burst length L.
# 300 study scenarios x 3 allocators x 6 B x 5 channels = 27,000 runs.
#
#   mrtb campaign configs/campaigns/burst-sweep.yaml --transport inproc
#   mrtb analyze runs/burst-sweep ...   # the channels and axis: scripts/docs-figures.sh, which runs
#                                    # and analyses all four sweeps into docs/figures/beyond-the-paper/
campaign: burst-sweep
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
    - {name: ideal, model: ideal}
    - {name: burst_1, model: gilbert_elliott, form: netem, p: 0.3333333333333333, r: 1.0, one_minus_h: 1.0, one_minus_k: 0.0}
    - {name: burst_2, model: gilbert_elliott, form: netem, p: 0.16666666666666666, r: 0.5, one_minus_h: 1.0, one_minus_k: 0.0}
    - {name: burst_4, model: gilbert_elliott, form: netem, p: 0.08333333333333333, r: 0.25, one_minus_h: 1.0, one_minus_k: 0.0}
    - {name: burst_8, model: gilbert_elliott, form: netem, p: 0.041666666666666664, r: 0.125, one_minus_h: 1.0, one_minus_k: 0.0}
retries: 2
transport: dds
output: {dir: runs/burst-sweep}
