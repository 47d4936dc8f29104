# Do the study's conclusions survive real asynchrony, DDS latency and CPU contention? The first 50
# ten-target scenarios x ACBBA, PI, HIPC x B in {1, 3, 12} x {ideal, Bernoulli 0.25} x both clocks
# (virtual: the exact lock-step sequencer; realtime: every robot on its own clock at 0.1 wall s per
# simulated s; on a quiet 2-core machine about 94 % of the trials hold it, the rest missing on
# single spikes of a few ms, which scale 0.2 did not remove where it was tried: docs/testbed.md
# "A measured campaign", docs/performance.md "Which real-time scales hold") = 1,800 runs in one set of tables (docs/testbed.md "Real time",
# docs/campaigns.md). Missed trials are kept and flagged (policy record); `mrtb analyze` leaves them
# out by default, each allocator losing the scenarios its missed trials were in (--keep-missed keeps them).
# Each real-time run takes about 50 simulated s x 0.1 = 5 wall s plus its start; real-time runs
# share the CPU with whatever else runs (jobs: 1 keeps the timers honest on a 2-core machine).
#   mrtb campaign configs/campaigns/virtual-vs-realtime.yaml
#   mrtb analyze runs/virtual-vs-realtime
campaign: virtual-vs-realtime
base:
  mission: {grid_size: 19, robots: 4, layout: edge_even}
  shell: {blocked_goal_rule: legacy}
  caps: {max_events: 20000, max_stagnant_events: 2000}
  seed: {base: 0, mode: per_trial}
  testbed: {wall_clock_limit_s: 120, realtime_scale: 0.1}
factors:
  scenario_sets:
    - {name: t10, file: ../scenarios/known_visit_10target_300.csv, num_trials: 50}
  allocators: [acbba, pi, hipc]
  bundle_lengths: [1, 3, 12]
  channels:
    - {name: ideal, model: ideal}
    - {name: bernoulli_0.25, model: bernoulli, p: 0.25}
  clocks: [virtual, {clock: realtime, scale: 0.1}]
retries: 2
transport: dds
jobs: 1
output: {dir: runs/virtual-vs-realtime}
