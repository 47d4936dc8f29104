# Beyond the paper: does bandwidth move the reference bundle length?
# No random loss; each robot's transmit queue drains at 400, 200, 100 or 50 bytes/s (message sizes:
# payload_bytes, docs/netem.md "Rate"; the study's robots publish about 1-2 messages of 33-100+ bytes
# per second each), a message finding 20 queued messages is dropped; plus the unlimited ideal channel.
# Severity = seconds per kilobyte = 1000 / rate (0 for the ideal channel).
# 300 study scenarios x 3 allocators x 6 B x 5 channels = 27,000 runs.
#
#   mrtb campaign configs/campaigns/rate-sweep.yaml --transport inproc
#   mrtb analyze runs/rate-sweep ...   # the channels and axis: scripts/docs-figures.sh, which runs
#                                    # and analyses all four sweeps into docs/figures/beyond-the-paper/
campaign: rate-sweep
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
    - {name: rate_400, model: ideal, rate: {bytes_per_s: 400, queue_limit: 20}}
    - {name: rate_200, model: ideal, rate: {bytes_per_s: 200, queue_limit: 20}}
    - {name: rate_100, model: ideal, rate: {bytes_per_s: 100, queue_limit: 20}}
    - {name: rate_50, model: ideal, rate: {bytes_per_s: 50, queue_limit: 20}}
retries: 2
transport: dds
output: {dir: runs/rate-sweep}
