#pragma once
// The fastest real-time scale that holds for a config on this machine (`mrtb run --find-scale`;
// docs/testbed.md "Finding a scale").
#include <optional>
#include <ostream>
#include <utility>
#include <vector>

#include "mrtb/orchestrator/config.hpp"

namespace mrtb {

// The scales tried, fastest first (wall seconds per simulated second).
const std::vector<double>& find_scale_ladder();

struct FindScaleResult {
  std::vector<std::pair<double, bool>> tried;  // (scale, every trial held) in the order run
  std::optional<double> fastest;               // the fastest scale at which every trial held
  bool finished = false;                       // false: interrupted (Ctrl-C)
};

// Runs the config's selected trials at rungs of the ladder (up to `max_scale`): from the first rung at or above the
// configured scale, faster while every trial holds, slower while one misses (a scale holds when every
// trial held real time by the verdict). Prints a line per scale to `out`. Writes no run folder; the
// trials' files go to a private scratch folder that is removed. InputError when the clock is virtual.
// `max_scale`: the slowest rung tried (the ladder's last by default).
FindScaleResult find_realtime_scale(RunConfig cfg, std::ostream& out, double max_scale = 1.0);

}  // namespace mrtb
