#pragma once
// Shared by the config and `mrtb run` tests: a private folder holding a copy of the study's scenario
// file, a base config (c.yaml), the error a config gives and `mrtb run` in the folder.
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "mrtb/core/errors.hpp"
#include "mrtb/core/scratch_dir.hpp"
#include "mrtb/orchestrator/config.hpp"

#include "support/test_util.hpp"

namespace mrtb::config_test {

namespace fs = std::filesystem;

struct TempDir {
  ScratchDir dir{"mrtb-cfg", "config test"};
  fs::path p{dir.path()};
  TempDir() {
    fs::copy_file(std::string(MRTB_SOURCE_DIR) + "/configs/scenarios/known_visit_10target_300.csv", p / "s.csv");
  }
  std::string write(const std::string& name, const std::string& text) {
    std::ofstream(p / name) << text;
    return (p / name).string();
  }
};

inline const std::string kBase = R"(mission:
  grid_size: 19
  robots: 4
  scenario_file: s.csv
  num_trials: 2
allocator:
  name: nearest
  bundle_length: 3
channel:
  model: bernoulli
  p: 0.25
)";

// The InputError of config `yaml` written as c.yaml ("" when it loads).
inline std::string error_of(TempDir& d, const std::string& yaml) {
  std::string path = d.write("c.yaml", yaml);
  try {
    load_run_config(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

struct RunResult {
  int rc = -1;
  std::string err;
};
// `mrtb run ARGS --transport inproc --quiet`, its exit status and stderr.
inline RunResult run_mrtb(TempDir& d, const std::string& args) {
  std::string cmd =
      test::mrtb_tool() + " run " + args + " --transport inproc --quiet >/dev/null 2>" + (d.p / "err.txt").string();
  int rc = std::system(cmd.c_str());
  std::ifstream ef(d.p / "err.txt");
  RunResult r;
  r.err.assign((std::istreambuf_iterator<char>(ef)), {});
  r.rc = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  return r;
}

}  // namespace mrtb::config_test
