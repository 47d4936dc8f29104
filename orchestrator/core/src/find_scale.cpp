// `mrtb run CONFIG --find-scale`: the fastest real-time scale at which this config's trials hold real
// time on this machine (docs/testbed.md "Finding a scale").
#include "mrtb/orchestrator/find_scale.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>

#include "mrtb/core/errors.hpp"
#include "mrtb/core/scratch_dir.hpp"
#include "mrtb/orchestrator/runner.hpp"
#include "mrtb/orchestrator/signals.hpp"
#include "mrtb/sim/trial.hpp"

namespace mrtb {

namespace fs = std::filesystem;

const std::vector<double>& find_scale_ladder() {
  static const std::vector<double> ladder{0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0};
  return ladder;
}

FindScaleResult find_realtime_scale(RunConfig cfg, std::ostream& out, double max_scale) {
  if (cfg.testbed.clock != ClockMode::Realtime)
    throw InputError(cfg.source_file +
                     ": key 'testbed.clock': --find-scale needs clock realtime (a virtual-time run has no scale)");
  std::vector<double> ladder;
  for (double r : find_scale_ladder())
    if (r <= max_scale + 1e-12) ladder.push_back(r);
  if (ladder.empty())
    throw InputError("--max-scale: must be at least the ladder's first rung, " + std::to_string(find_scale_ladder()[0]));
  // Start at the configured scale's rung (the first at or above it), then walk: faster while every
  // trial holds, slower while one misses.
  size_t i = size_t(std::lower_bound(ladder.begin(), ladder.end(), cfg.testbed.realtime_scale - 1e-12) - ladder.begin());
  if (i == ladder.size()) i = ladder.size() - 1;
  auto runner = make_runner(transport_name(cfg.testbed.transport));
  runner->preflight(cfg);
  const ScratchDir scratch("mrtb-find-scale", "--find-scale");
  StopSignals stop_guard("mrtb run --find-scale");
  FindScaleResult res;
  int attempt = 0;
  auto held_at = [&](double scale) -> std::optional<bool> {
    cfg.testbed.realtime_scale = scale;
    long trials = 0, held = 0;
    std::string worst;
    double worst_ratio = -1;
    scan_selected_scenarios(cfg, [&](const Scenario& sc) {
      if (stop_requested()) return false;
      const TrialSpec spec = make_trial_spec(cfg, sc);
      const std::string work = scratch.path() + "/" + std::to_string(attempt++);
      fs::create_directories(work);
      const TrialOutcome o = runner->run(cfg, spec, work);
      ++trials;
      if (o.status != TrialStatus::Completed || !o.realtime) {
        worst = "trial " + std::to_string(sc.trial_id) + " " + status_name(o.status) +
                (o.error.empty() ? "" : ": " + o.error);
        worst_ratio = 1e300;
        return true;
      }
      const RealtimeVerdict v = realtime_verdict(*o.realtime);
      held += v.held;
      if (v.worst().ratio() > worst_ratio) {
        worst_ratio = v.worst().ratio();
        worst = "trial " + std::to_string(sc.trial_id) + ": " + v.worst().text();
      }
      return true;
    });
    if (stop_requested()) return std::nullopt;
    const bool all = trials > 0 && held == trials;
    char line[160];
    std::snprintf(line, sizeof line, "scale %-5g %ld of %ld trials held", scale, held, trials);
    out << line << (all ? "" : "; worst: " + worst) << "\n" << std::flush;
    res.tried.emplace_back(scale, all);
    return all;
  };
  auto first = held_at(ladder[i]);
  if (!first) return res;
  if (*first) {
    res.fastest = ladder[i];
    while (i > 0) {
      auto h = held_at(ladder[i - 1]);
      if (!h) return res;
      if (!*h) break;
      res.fastest = ladder[--i];
    }
  } else {
    while (i + 1 < ladder.size()) {
      auto h = held_at(ladder[++i]);
      if (!h) return res;
      if (*h) {
        res.fastest = ladder[i];
        break;
      }
    }
  }
  res.finished = true;
  return res;
}

}  // namespace mrtb
