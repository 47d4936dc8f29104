# The greedy nearest-unclaimed allocator of greedy_claim.py on the study's mission.
#   mrtb run examples/python-allocator/greedy.yaml --transport inproc
#   mrtb run examples/python-allocator/greedy.yaml        # over DDS: every mrtb-agent runs its own Python
mission:
  grid_size: 19
  robots: 4
  layout: edge_even
  scenario_file: ../../configs/scenarios/known_visit_10target_300.csv
  num_trials: 5
allocator:
  name: python
  module: greedy_claim          # greedy_claim.py in `path`
  class: GreedyClaim
  path: .                       # relative to this file's folder (the default)
  bundle_length: 3
  params: {claim_timeout_s: 45, tie_break: random}
channel:
  model: bernoulli
  p: 0.25
  protected: [collision_intent]
testbed:
  clock: virtual
output:
  dir: runs/python-greedy
