#include "mrtb/testbed/run_files.hpp"

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <sstream>

#include "mrtb/core/errors.hpp"
#include "mrtb/core/scenario.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/link/trial_files.hpp"
#include "mrtb/orchestrator/runner.hpp"
#include "mrtb/sim/tables.hpp"

namespace mrtb::dds {

namespace {
RunConfig trial_run_config(const RunConfig& cfg0, const TrialSpec& spec) {
  RunConfig cfg = cfg0;
  cfg.mission.grid_size = spec.grid_side;
  cfg.mission.robots = spec.robots;
  cfg.allocator = spec.allocator;
  cfg.channel = spec.channel;
  cfg.shell = spec.shell;
  cfg.scheduler = spec.scheduler;
  cfg.caps = spec.caps;
  return cfg;
}
}  // namespace

std::string session_key(const RunConfig& cfg0, const TrialSpec& spec) {
  RunConfig cfg = trial_run_config(cfg0, spec);
  cfg.mission.scenario_file = cfg.mission.scenario_path = "/session-scenario.csv";
  cfg.mission.first_trial = 0;
  cfg.mission.num_trials = 1;
  cfg.source_file.clear();
  return dump_run_config(cfg);
}

void write_trial_files(const RunConfig& cfg0, const TrialSpec& spec, const std::string& dir) {
  RunConfig cfg = trial_run_config(cfg0, spec);
  std::filesystem::create_directories(dir);
  // The processes read a one-row scenario file of this trial only (faster, and independent of the
  // run's scenario file); trial.yaml is the authority for targets, starts and seed.
  {
    std::ostringstream csv;
    write_scenarios_csv(csv, {spec.scenario});
    write_file_atomic(dir + "/scenario.csv", csv.str(), kScratch);
  }
  cfg.mission.scenario_file = cfg.mission.scenario_path = std::filesystem::absolute(dir + "/scenario.csv").string();
  cfg.mission.first_trial = 0;
  cfg.mission.num_trials = 1;
  write_file_atomic(dir + "/config.yaml", dump_run_config(cfg), kScratch);
  YAML::Emitter o;
  o << YAML::BeginMap;
  o << YAML::Key << "trial_id" << YAML::Value << spec.scenario.trial_id;
  o << YAML::Key << "seed" << YAML::Value << spec.seed;
  o << YAML::Key << "grid_side" << YAML::Value << spec.grid_side;
  o << YAML::Key << "robots" << YAML::Value << spec.robots;
  o << YAML::Key << "heading" << YAML::Value << YAML::Flow << YAML::BeginSeq << spec.heading.x << spec.heading.y
    << YAML::EndSeq;
  o << YAML::Key << "starts" << YAML::Value;
  emit_cells(o, spec.starts);
  o << YAML::Key << "targets" << YAML::Value;
  emit_cells(o, spec.scenario.targets);
  o << YAML::EndMap;
  write_file_atomic(dir + "/trial.yaml", std::string(o.c_str()) + "\n", kScratch);
}

TrialSpec read_trial_spec(const std::string& config_path, const std::string& trial_path, RunConfig* cfg_out) {
  RunConfig cfg = load_run_config(config_path);
  TrialSpec spec = trial_spec_from(cfg, trial_path);
  if (cfg_out) *cfg_out = cfg;
  return spec;
}

TrialSpec trial_spec_from(const RunConfig& cfg, const std::string& trial_path) {
  YAML::Node t;
  try {
    t = YAML::LoadFile(trial_path);
  } catch (const std::exception& e) {
    throw InputError(trial_path + ": " + e.what());
  }
  Scenario sc;
  sc.trial_id = t["trial_id"].as<int>();
  sc.targets = read_cells(t["targets"]);
  TrialSpec spec = make_trial_spec(cfg, sc);
  spec.seed = t["seed"].as<uint64_t>();
  spec.grid_side = t["grid_side"].as<int>();
  spec.robots = t["robots"].as<int>();
  spec.heading = Cell{t["heading"][0].as<int>(), t["heading"][1].as<int>()};
  spec.starts = read_cells(t["starts"]);
  if (int(spec.starts.size()) != spec.robots) throw InputError(trial_path + ": one start per robot needed");
  return spec;
}

std::string testbed_version_line() { return "mrtb " + mrtb_version() + " (" + mrtb_git_commit() + ")"; }

void batch_scheduling_for(const RunConfig& cfg) {
  if (cfg.testbed.clock != "realtime") use_batch_scheduling();
}

}  // namespace mrtb::dds
