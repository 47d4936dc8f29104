#pragma once
// What the real-time tests share (test_realtime.cpp, test_realtime_verdict.cpp): a scratch folder, a
// study run config, the runner's options, reading a file and running a shell command.
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "mrtb/testbed/runner.hpp"

#include "support/test_util.hpp"

namespace mrtb::rt_test {

namespace fs = std::filesystem;

inline std::string tmpdir(const std::string& name) { return test::scratch_dir("mrtb-rt", name); }
inline std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}
inline int sh(const std::string& cmd) {
  int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}
inline const std::string kStudy = std::string(MRTB_SOURCE_DIR) + "/configs/scenarios/known_visit_10target_300.csv";

// A run config of the study mission (19x19, `robots` robots, the study's scenario file).
inline std::string write_config(const std::string& dir, int robots, const std::string& alloc, int b, const std::string& channel,
                         const std::string& testbed, int first = 0, int num = 1) {
  const std::string path = dir + "/cfg.yaml";
  std::ofstream(path) << "mission: {grid_size: 19, robots: " << robots << ", scenario_file: " << kStudy
                      << ", first_trial: " << first << ", num_trials: " << num << "}\n"
                      << "allocator: {name: " << alloc << ", bundle_length: " << b << "}\n"
                      << "channel: " << channel << "\n"
                      << "testbed: " << testbed << "\n"
                      << "output: {dir: " << dir << "/out}\n";
  return path;
}

inline dds::DdsRunnerOptions opts() {
  dds::DdsRunnerOptions o;
  o.bin_dir = MRTB_BIN_DIR;
  return o;
}

inline long jsum(const TrialOutcome& o) {
  long s = 0;
  for (auto& c : o.truth->credit()) s += c.steps_total;
  return s;
}

}  // namespace mrtb::rt_test
