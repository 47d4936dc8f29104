#pragma once
// TrialOutcome <-> text (outcome.yaml), exact: doubles are written as hex floats, world truth as the
// ordered move log it was built from (replayed on a fresh WorldTruth when read).
#include <string>
#include <vector>

#include "mrtb/sim/trial.hpp"

namespace mrtb::dds {

struct MoveRecord {
  int rid;
  Cell cell;
  double t;
};

// What is needed to rebuild world truth: the grid, targets and starts, and every applied move in order.
struct TruthLog {
  int grid_side = 0;
  std::vector<Cell> targets, starts;
  std::vector<MoveRecord> moves;
};

std::string outcome_to_yaml(const TrialOutcome& o, const TruthLog& log);
// Throws std::runtime_error naming the problem.
TrialOutcome outcome_from_yaml(const std::string& text);

// Every field of two outcomes, world truth included; the first difference in `why`.
bool outcomes_equal(const TrialOutcome& a, const TrialOutcome& b, std::string* why = nullptr);

}  // namespace mrtb::dds
