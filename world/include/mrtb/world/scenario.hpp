#pragma once
// Scenario files (model.md §3) and the generator (model.md §3).
#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "mrtb/world/cell.hpp"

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

}  // namespace mrtb
