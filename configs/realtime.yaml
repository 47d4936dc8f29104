# The study's mission in real time: every robot its own process on its own clock over Cyclone DDS,
# the world advancing the grid in wall time (docs/testbed.md "Real time").
# 19x19 grid, 4 robots, 10 known targets, HIPC B=3, Bernoulli loss 0.25 (collision intents protected).
# realtime_scale: wall seconds per simulated second (0.1 = ten times faster than real time).
#   mrtb run configs/realtime.yaml
mission:
  grid_size: 19
  robots: 4
  layout: edge_even
  scenario_file: scenarios/known_visit_10target_300.csv   # relative to this file's folder
  first_trial: 0
  num_trials: 10
allocator:
  name: hipc
  bundle_length: 3
channel:
  model: bernoulli
  p: 0.25
  delay: {kind: uniform, mean_s: 0.04, jitter_s: 0.01}
  protected: [collision_intent]
  # decisions: local   (what an unspecified `decisions` means with clock realtime; sequenced is an error)
caps:
  max_events: 20000
  max_stagnant_events: 2000
seed:
  base: 0
  mode: per_trial
testbed:
  transport: dds
  clock: realtime
  realtime_scale: 0.1
  wall_clock_limit_s: 300
  teardown_grace_s: 2
output:
  dir: runs/realtime
