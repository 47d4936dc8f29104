// The run config the DDS test programs start from: the study's 19x19 mission with `robots` robots on
// the west edge (scenarios_for), `alloc` with B = 3, `channel` (a YAML flow map), a 60 s wall-clock
// limit and 1 s teardown grace, plus `testbed_extra` inside the testbed map (", key: value ...") and
// `extra` as further top-level YAML.
#pragma once

#include <fstream>
#include <string>

#include "mrtb/orchestrator/config.hpp"
#include "trial_util.hpp"

namespace mrtb::test {

inline RunConfig dds_test_config(const std::string& dir, int robots, const std::string& alloc,
                                 const std::string& channel, const std::string& testbed_extra = "",
                                 const std::string& extra = "") {
  const std::string path = dir + "/cfg.yaml";
  std::ofstream(path) << "mission:\n  grid_size: 19\n  robots: " << robots
                      << "\n  scenario_file: " << scenarios_for(dir, robots) << "\n"
                      << "allocator: {name: " << alloc << ", bundle_length: 3}\n"
                      << "channel: " << channel << "\n"
                      << "testbed: {wall_clock_limit_s: 60, teardown_grace_s: 1" << testbed_extra << "}\n"
                      << extra;
  return load_run_config(path);
}

}  // namespace mrtb::test
