// Helpers shared by the test and benchmark programs that run trials: a trial's six tables as one text
// (for byte-for-byte comparisons between runners), and the study's scenarios filtered for a layout.
#pragma once

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "mrtb/core/scenario.hpp"
#include "mrtb/sim/tables.hpp"
#include "mrtb/sim/trial.hpp"

namespace mrtb::test {

// Every table row the trial adds, as CSV text.
inline std::string tables_text(const TrialSpec& spec, const TrialOutcome& out) {
  TrialTables t;
  append_trial(t, spec, out, RunMeta{"m", "l", "c", "s", {}});
  std::ostringstream s;
  t.trial_summary.write_csv(s);
  t.system_performance.write_csv(s);
  t.robot_performance.write_csv(s);
  t.target_performance.write_csv(s);
  t.link_performance.write_csv(s);
  t.drop_trace.write_csv(s);
  return s.str();
}

// DIR/scenarios<robots>.csv: the study's scenario file (19x19) without the rows that put a target on
// one of the start cells of `robots` robots on the west edge.
inline std::string scenarios_for(const std::string& dir, int robots, int grid_size = 19) {
  const auto starts = edge_even_starts(grid_size, robots);
  std::ifstream in(std::string(MRTB_SOURCE_DIR) + "/configs/scenarios/known_visit_10target_300.csv");
  const std::string out_path = dir + "/scenarios" + std::to_string(robots) + ".csv";
  std::ofstream out(out_path);
  std::string line;
  std::getline(in, line);
  out << line << "\n";
  while (std::getline(in, line)) {
    std::vector<int> v;
    std::stringstream ss(line);
    std::string f;
    while (std::getline(ss, f, ',')) v.push_back(std::stoi(f));
    bool ok = true;
    for (size_t i = 1; i + 1 < v.size(); i += 2)
      for (auto c : starts) ok = ok && !(c.x == v[i] && c.y == v[i + 1]);
    if (ok) out << line << "\n";
  }
  return out_path;
}

}  // namespace mrtb::test
