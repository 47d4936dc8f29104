#pragma once
// The oracle: re-runs stored reference trials with the study's settings (legacy blocked-goal rule,
// seed = trial id, event cap 20 000, stagnation cap 2 000; model.md §15) and compares every stored field.
#include <optional>
#include <string>
#include <vector>

#include "mrtb/robot/allocator.hpp"

namespace mrtb {

enum class HipcStallMode { Study, MarkPeers, ResetOnly };

struct OracleOptions {
  std::string reference_csv;  // reference_horizon_trials.csv
  std::string scenario_csv;   // known_visit_10target_300.csv
  std::vector<std::string> allocators{"acbba", "pi", "hipc"};
  std::vector<int> bundles{1, 2, 3, 5, 8, 12};
  std::vector<std::string> channels{"ideal", "bernoulli"};
  int first_trial = 0;
  int last_trial = 299;  // inclusive
  HipcStallMode hipc_stall = HipcStallMode::Study;
  int show_mismatches = 3;  // per condition
};

struct OracleMismatch {
  int trial_id = 0;
  std::vector<std::string> diffs;  // "field: ours X, stored Y"
};

struct OracleCondition {
  std::string allocator;
  int bundle = 0;
  std::string channel;
  int compared = 0;
  int matched = 0;
  std::vector<OracleMismatch> mismatches;  // all of them
};

// The stall-recovery variant the stored HIPC rows of (B, channel, trial) came from (model.md §11).
HipcStallRecovery study_hipc_variant(int bundle, const std::string& channel, int trial_id);

std::vector<OracleCondition> run_oracle(const OracleOptions& opt);

}  // namespace mrtb
