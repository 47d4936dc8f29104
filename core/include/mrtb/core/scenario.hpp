#pragma once
// Scenario files (model.md §3) and the generator (model.md §3).
#include <cstdint>
#include <fstream>
#include <iosfwd>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "mrtb/core/cell.hpp"
#include "mrtb/core/errors.hpp"

namespace mrtb {

// Most rows a scenario file may hold, targets a scenario may have, and columns its header may have (an
// id, two per target, and some to spare for columns the reader ignores).
inline constexpr int kMaxScenarioFileRows = 1000000;
inline constexpr int kMaxScenarioTargets = 10000;
inline constexpr int kMaxScenarioColumns = 2 * kMaxScenarioTargets + 100;

struct Scenario {
  int trial_id = 0;
  std::vector<Cell> targets;  // scenario order = target index order
};

// Starts of the `edge_even` layout (model.md §3): robot i at (0, round_half_even(i (G-1)/(N-1))).
std::vector<Cell> edge_even_starts(int grid_side, int robots);

// Reads a scenario CSV one row at a time, each row validated as it comes (see load_scenarios): what it
// holds does not grow with the rows read but for four bytes a trial id (to find duplicates).
class ScenarioReader {
 public:
  // `in` must outlive the reader; `name` is the file's name in messages.
  ScenarioReader(std::istream& in, std::string name, int grid_side, const std::vector<Cell>& starts);
  // The next row into `out`; false at the end. Throws InputError "NAME:LINE: reason" (also at the end
  // of a file without a header or without rows).
  bool next(Scenario& out);

 private:
  InputError fail(int line, const std::string& why) const;
  int seen(int id, int line);
  std::istream& in_;
  std::string name_;
  int G_;
  std::set<Cell> starts_;
  std::vector<std::string> header_;
  int lineno_ = 0, rows_ = 0;
  std::vector<int> first_line_;  // by trial id: the line of its row (0: none)
  std::map<int, int> sparse_;    // the same for ids far above the row count
};
// The scenario file at `path` opened for a ScenarioReader (throws InputError naming it: missing, a folder).
std::ifstream open_scenario_file(const std::string& path);

// Loads and validates a scenario CSV. Throws InputError "FILE:LINE: reason" on any problem: missing
// file, bad header, a row with more or fewer fields than the header, non-integer field, negative or
// duplicate trial_id, no target, duplicate target, out of bounds, target on a start.
std::vector<Scenario> load_scenarios(const std::string& path, int grid_side, const std::vector<Cell>& starts,
                                     std::optional<int> max_trials = std::nullopt);
// Same, from text already read (`name` is used in messages).
std::vector<Scenario> parse_scenarios(const std::string& text, const std::string& name, int grid_side,
                                      const std::vector<Cell>& starts, std::optional<int> max_trials = std::nullopt);

// generate(G, count, K, N, seed): eligible cells = all but the starts, y-major; one Random(seed);
// per trial sample(eligible, K).
std::vector<Scenario> generate_scenarios(int grid_side, int count, int targets, int robots, uint64_t seed);
// Writes the CSV; `comment` (without '#') is written as a first line when non-empty.
void write_scenarios_csv(std::ostream& out, const std::vector<Scenario>& scenarios, const std::string& comment = "");
// One scenario as one line of text ("TRIAL_ID X Y X Y ..."), for handing it to another process of
// this run (the in-process runner's worker); decode_scenario throws std::invalid_argument on anything
// else.
std::string encode_scenario(const Scenario& s);
Scenario decode_scenario(const std::string& text);

}  // namespace mrtb
