#include "mrtb/orchestrator/runner.hpp"

#include <filesystem>
#include <iostream>
#include <map>
#include <stdexcept>

#include "mrtb/description/channel_yaml.hpp"
#include "mrtb/orchestrator/observe.hpp"
#include "mrtb/robot/allocator.hpp"
#include "mrtb/sim/event_log.hpp"

namespace mrtb {

namespace {
std::map<std::string, RunnerFactory>& registry() {
  static std::map<std::string, RunnerFactory> r{{"inproc", [] { return std::make_unique<InprocRunner>(); }}};
  return r;
}
}  // namespace

TrialOutcome InprocRunner::run(const RunConfig& cfg, const TrialSpec& spec, const std::string& work_dir) {
  if (!cfg.records_events() || work_dir.empty()) return run_trial_inproc(spec);
  std::filesystem::create_directories(work_dir);
  EventLogWriter log(work_dir + "/" + kEventLogFile,
                     event_log_header(spec, clock_name(cfg.testbed.clock), cfg.testbed.realtime_scale),
                     view_writer_options(cfg.view));
  return run_trial_inproc(spec, &log);
}

void finish_trial_observation(const RunConfig& cfg, const std::string& work_dir, bool trial_ok) {
  if (work_dir.empty()) return;
  const std::string log = work_dir + "/" + kEventLogFile;
  std::error_code ec;
  if (!std::filesystem::exists(log, ec)) return;
  if (cfg.plots) draw_trial_picture(log, work_dir + "/trajectories.png");
  if (cfg.event_log == EventLogMode::Off || cfg.event_log == EventLogMode::Default ||
      (cfg.event_log == EventLogMode::Failed && trial_ok))
    std::filesystem::remove(log, ec);
}

void draw_trial_picture(const std::string& log, const std::string& png) {
  try {
    // Inside a folder of ours (a trial folder, a campaign's plots/): an earlier picture is replaced.
    // A failed trial's log may stop early (a killed process): its picture shows it up to there.
    plot_trial(read_event_log(log, true), file_target("", "trajectory picture", png, true));
  } catch (const std::exception& e) {
    std::cerr << "mrtb: warning: no trajectory picture " << png << ": " << e.what() << "\n";
  }
}

void register_runner(const std::string& transport, RunnerFactory f) { registry()[transport] = std::move(f); }

std::unique_ptr<TrialRunner> make_runner(const std::string& transport) {
  auto it = registry().find(transport);
  if (it == registry().end())
    throw std::invalid_argument("transport '" + transport + "' is not available in this build");
  return it->second();
}

RunMeta run_meta(const RunConfig& c) {
  RunMeta m;
  m.comm_model = netem::model_name(c.channel.loss);
  m.comm_level = netem::level_label(c.channel.loss);
  m.condition_id = c.allocator.name + "_h" + std::to_string(c.allocator.bundle_length) + "_" + channel_label(c.channel);
  m.scenario_file = c.mission.scenario_file;
  return m;
}

std::string transport_error(const std::string& t) {
  Transport parsed;
  return parse_transport(t, parsed);
}

const char* transport_name(Transport t) { return t == Transport::Inproc ? "inproc" : "dds"; }

std::string parse_transport(const std::string& s, Transport& t) {
  for (auto& [v, name] : names_of(Transport{}))
    if (s == name) {
      t = v;
      return "";
    }
  return "must be dds or inproc (got '" + s + "')";
}

TrialOutcome failed_outcome(const TrialSpec& spec, const std::string& why) {
  TrialOutcome o;
  o.status = TrialStatus::Error;
  o.error = why;
  o.shell.assign(size_t(spec.robots), ShellCounters{});
  complete_outcome(o, spec);
  return o;
}

void complete_outcome(TrialOutcome& o, const TrialSpec& spec) {
  if (!o.truth) {
    o.truth.emplace(Grid{spec.grid_side}, spec.scenario.targets, spec.starts);
    o.bus = BusCounters(spec.robots);
    if (o.status == TrialStatus::Completed) {
      o.status = TrialStatus::Error;
      o.error = "runner returned no world truth";
    }
  }
  if (o.bus.sent_by_robot.size() < size_t(spec.robots)) o.bus = BusCounters(spec.robots);
  if (o.algorithm.empty()) {
    try {
      o.algorithm = make_allocator(spec.allocator)->name();
    } catch (...) {
      o.algorithm = spec.allocator.name;
    }
  }
}

std::string cyclonedds_version() {
#ifdef MRTB_CYCLONEDDS_VERSION
  return MRTB_CYCLONEDDS_VERSION;
#else
  return "0.10.2 (Debian cyclonedds-dev)";
#endif
}

}  // namespace mrtb
