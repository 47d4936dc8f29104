# Bandwidth: each robot's transmit queue drains at 120 bytes/s (message sizes: agents' payload_bytes,
# docs/netem.md "Rate"); a message arriving at a queue of 20 waiting messages is dropped for every
# receiver; on top of Bernoulli loss 0.1 and the reference delay. Only the channel: section differs
# from the other files of configs/loss/.
mission:
  grid_size: 19
  robots: 4
  layout: edge_even
  scenario_file: ../scenarios/known_visit_10target_300.csv
  first_trial: 0
  num_trials: 10
allocator:
  name: hipc
  bundle_length: 3
caps:
  max_events: 20000
  max_stagnant_events: 2000
seed:
  base: 0
  mode: per_trial
testbed:
  transport: dds
  clock: virtual
  wall_clock_limit_s: 120
  teardown_grace_s: 2
  domain_base: 0
output:
  dir: runs/loss_rate
channel:
  model: bernoulli
  p: 0.1
  decisions: sequenced
  delay: {kind: uniform, mean_s: 0.04, jitter_s: 0.01}
  protected: [collision_intent]
  rate: {bytes_per_s: 120, queue_limit: 20}
