# The first 20 scenarios of virtual-vs-realtime.yaml: ACBBA, PI, HIPC x B in {1, 3, 12} x {ideal,
# Bernoulli 0.25} x both clocks = 720 runs, 360 of them in real time (about 32 min on a quiet 2-core
# machine). Measured and analysed in docs/testbed.md "A measured campaign"; its section 9 tables and
# figure are in docs/figures/clocks-measured/.
#   mrtb campaign configs/campaigns/virtual-vs-realtime-20.yaml
#   mrtb analyze runs/virtual-vs-realtime-20
#   mrtb analyze runs/virtual-vs-realtime-20 --keep-missed --out runs/virtual-vs-realtime-20/analysis-keep-missed
campaign: virtual-vs-realtime-20
base:
  mission: {grid_size: 19, robots: 4, layout: edge_even}
  shell: {blocked_goal_rule: legacy}
  caps: {max_events: 20000, max_stagnant_events: 2000}
  seed: {base: 0, mode: per_trial}
  testbed: {wall_clock_limit_s: 120, realtime_scale: 0.1}
factors:
  scenario_sets:
    - {name: t10, file: ../scenarios/known_visit_10target_300.csv, num_trials: 20}
  allocators: [acbba, pi, hipc]
  bundle_lengths: [1, 3, 12]
  channels:
    - {name: ideal, model: ideal}
    - {name: bernoulli_0.25, model: bernoulli, p: 0.25}
  clocks: [virtual, {clock: realtime, scale: 0.1}]
retries: 2
transport: dds
jobs: 1
output: {dir: runs/virtual-vs-realtime-20}
