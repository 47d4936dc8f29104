#include "mrtb/testbed/run_files.hpp"

#include <filesystem>

#include "mrtb/core/errors.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/sim/tables.hpp"

namespace mrtb::dds {

std::string session_key(const RunConfig& cfg0, const TrialSpec& spec) {
  RunConfig cfg = cfg0;
  cfg.mission.grid_size = spec.grid_side;
  cfg.mission.robots = spec.robots;
  // What each trial's description carries is no part of a session: its trial block (the scenario)
  // and its settings (allocator and B, channel, timing, planner, shell, caps), which the processes
  // read at every trial. The rest (team, grid, clock, the testbed section: Cyclone's config,
  // placement, timeouts) is what they are spawned with.
  static_cast<TrialSettings&>(cfg) = TrialSettings{};
  cfg.mission.scenario_file = cfg.mission.scenario_path = "/session-scenario.csv";
  cfg.mission.first_trial = 0;
  cfg.mission.num_trials = 1;
  cfg.source_file.clear();
  return dump_run_config(cfg);
}

TrialDescription trial_description(const RunConfig& cfg, const TrialSpec& spec) {
  TrialDescription d;
  d.spec = spec;
  d.clock = cfg.testbed.clock;
  d.realtime_scale = cfg.testbed.realtime_scale;
  d.event_log = cfg.records_events();
  d.view = cfg.view;
  return d;
}

void write_trial_files(const RunConfig& cfg, const TrialSpec& spec, const std::string& dir, const TestHooks& hooks) {
  std::filesystem::create_directories(dir);
  TrialDescription d = trial_description(cfg, spec);
  d.hooks = hooks;
  write_file_atomic(dir + "/" + kTrialDescriptionFile, dump_trial_description(d), kScratch);
}

}  // namespace mrtb::dds
