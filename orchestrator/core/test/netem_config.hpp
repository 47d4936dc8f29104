// What the netem run tests (test_netem_runs.cpp, test_netem_rate.cpp) share: a run config made of
// the study mission and a channel given as YAML, read as if from a file in configs/loss.
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>

#include "mrtb/core/errors.hpp"
#include "mrtb/orchestrator/config.hpp"

namespace mrtb::test::netem_config {

inline const std::string kLossDir = std::string(MRTB_SOURCE_DIR) + "/configs/loss";

inline RunConfig parse(const std::string& channel_yaml, int trials = 2) {
  YAML::Node root = YAML::Load("mission:\n  scenario_file: ../scenarios/known_visit_10target_300.csv\n  num_trials: " +
                               std::to_string(trials) + "\n" + channel_yaml);
  return parse_run_config(root, kLossDir + "/inline_test.yaml", kLossDir);
}

// The loader's error for the channel ("" when it loads).
inline std::string error_of(const std::string& channel_yaml) {
  try {
    parse(channel_yaml);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace mrtb::test::netem_config
