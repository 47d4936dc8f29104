// Helpers of the DDS system tests against the in-process runner (test_integration_*.cpp): a scratch
// folder, a whole-file read, an agent's pid, the test config and the runner's options.
#pragma once

#include <sys/types.h>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <string>

#include "mrtb/orchestrator/config.hpp"
#include "mrtb/orchestrator/runner.hpp"
#include "mrtb/testbed/runner.hpp"

#include "support/dds_config.hpp"
#include "support/test_util.hpp"

namespace mrtb::test {

inline std::string tmpdir(const std::string& name) { return scratch_dir("mrtb-dds-it", name); }

inline std::string read_all(const std::string& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// The pid of agent `robot` among the testbed processes whose arguments carry `tag` (a session id); 0 if none.
inline pid_t agent_pid(const std::string& tag, int robot) {
  for (auto& p : dds::find_testbed_processes(tag))
    if (p.find(" mrtb-agent ") != std::string::npos &&
        p.find("--robot " + std::to_string(robot) + " ") != std::string::npos)
      return pid_t(std::stol(p));
  return 0;
}

inline RunConfig config(const std::string& dir, int robots, const std::string& alloc, const std::string& channel,
                        const std::string& extra = "") {
  return dds_test_config(dir, robots, alloc, channel, "", extra);
}

inline bool has_allocator(const std::string& a) {
  auto v = allocator_names();
  return std::find(v.begin(), v.end(), a) != v.end();
}

inline dds::DdsRunnerOptions opts() {
  dds::DdsRunnerOptions o;
  o.bin_dir = MRTB_BIN_DIR;
  return o;
}

}  // namespace mrtb::test
