#pragma once
// The typed run configuration, loaded strictly from YAML (unknown keys and bad values are errors that
// name the file, the key and the reason).
#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "mrtb/core/scenario.hpp"
#include "mrtb/description/sections.hpp"
#include "mrtb/description/trial_description.hpp"
#include "mrtb/netem/channel.hpp"
#include "mrtb/robot/allocator.hpp"
#include "mrtb/robot/shell.hpp"
#include "mrtb/sim/trial.hpp"

namespace mrtb {

// Upper bounds of sizes (documented in docs/configuration.md); larger values are refused by the loader.
inline constexpr int kMaxRobots = 99;                          // two-digit robot ids
inline constexpr int kMaxScenarioRows = kMaxScenarioFileRows;  // num_trials, a generated set's count
inline constexpr double kMaxSeconds = 86400.0 * 7;             // testbed.wall_clock_limit_s, teardown_grace_s
// (the grid side's bound, kMaxGridSide, lives with the grid in mrtb/core/cell.hpp; kMaxBundleLength with
// AllocatorConfig in mrtb/robot/allocator.hpp; kMaxCapEvents with CapsConfig in mrtb/sim/trial.hpp)

// mission.layout: where the robots start (edge_even: evenly along the west edge, facing east).
enum class MissionLayout { EdgeEven };
inline EnumNames<MissionLayout> names_of(MissionLayout) {
  static constexpr std::pair<MissionLayout, const char*> k[] = {{MissionLayout::EdgeEven, "edge_even"}};
  return k;
}

struct MissionConfig {
  int grid_size = 19;
  int robots = 4;
  MissionLayout layout = MissionLayout::EdgeEven;
  std::string scenario_file;      // as written in the config (required)
  std::string scenario_path;      // resolved against the config file's folder (not a key)
  int first_trial = 0;            // index into the file's rows (0-based)
  std::optional<int> num_trials;  // none = to the end of the file
  // The `mission:` section (mrtb/core/name_value.hpp); robots is also checked against the grid side
  // and kMaxRobots by the loader.
  template <class A>
  void Serialize(A* a) {
    a->Visit(MRTB_NVP(grid_size), Bound::range(2, kMaxGridSide));
    a->Visit(MRTB_NVP(robots), Bound::at_least(1));
    a->Visit(MRTB_NVP(layout));
    a->Visit(MRTB_NVP(scenario_file));
    a->Visit(MRTB_NVP(first_trial), Bound::at_least(0));
    a->Visit(MRTB_NVP(num_trials), Bound::range(1, kMaxScenarioRows));
  }
};

enum class SeedMode { PerTrial, RunTrials };  // seed + trial_id (horizon study) | seed + 1009 trial_id
inline EnumNames<SeedMode> names_of(SeedMode) {
  static constexpr std::pair<SeedMode, const char*> k[] = {{SeedMode::PerTrial, "per_trial"},
                                                           {SeedMode::RunTrials, "run_trials"}};
  return k;
}

// `seed:` (a mapping, or a number: the base).
struct SeedConfig {
  uint64_t base = 0;
  SeedMode mode = SeedMode::PerTrial;
  template <class A>
  void Serialize(A* a) {
    a->Visit(MRTB_NVP(base), Bound::at_least(0));
    a->Visit(MRTB_NVP(mode));
  }
};

// testbed.transport: robots as DDS processes, or all in this process.
enum class Transport { Dds, Inproc };
inline EnumNames<Transport> names_of(Transport) {
  static constexpr std::pair<Transport, const char*> k[] = {{Transport::Dds, "dds"}, {Transport::Inproc, "inproc"}};
  return k;
}
const char* transport_name(Transport t);  // dds | inproc
// "" and sets `t` when `s` names a transport, else the reason ("must be dds or inproc (got 'x')").
std::string parse_transport(const std::string& s, Transport& t);

struct TestbedConfig {
  Transport transport = Transport::Dds;
  double wall_clock_limit_s = 120.0;  // per run, DDS transport
  double teardown_grace_s = 2.0;      // SIGTERM -> SIGKILL
  ClockMode clock = ClockMode::Virtual;
  double realtime_scale = 1.0;  // realtime: wall seconds per simulated second
  // realtime: what a trial that missed real time becomes (docs/testbed.md "Real time: the verdict")
  RealtimePolicy realtime_policy = RealtimePolicy::Record;
  int domain_base = 0;          // DDS domain ids are taken from [domain_base, domain_base + 100)
  bool reuse_processes = true;  // DDS: consecutive compatible trials share one set of processes
  std::string cyclonedds_xml;   // DDS: extra Cyclone settings (children of <Domain>), merged into the generated config
  // DDS: where the processes run (empty = every process local, over loopback). See docs/testbed.md.
  struct Host {
    std::string name;
    std::string launcher = "local";  // local | ssh HOST | netns NAME
    std::string interface;           // Cyclone's NetworkInterface on that host (name or address)
    std::string address;             // that host's unicast address (a discovery peer of every process)
    std::string bin_dir;             // ssh: folder of mrtb-world / mrtb-agent there ("" = the local one)
    // One `testbed.hosts[i]` entry; name, interface and address are required, and every value is
    // checked by the loader (docs/testbed.md "Hosts").
    template <class A>
    void Serialize(A* a) {
      a->Visit(MRTB_NVP(name));
      a->Visit(MRTB_NVP(launcher));
      a->Visit(MRTB_NVP(interface));
      a->Visit(MRTB_NVP(address));
      a->Visit(MRTB_NVP(bin_dir));
    }
  };
  std::vector<Host> hosts;
  std::string world_host;                // a hosts[].name
  std::vector<std::string> agent_hosts;  // agent r runs on agent_hosts[r % size]
  // The `testbed:` section's scalar fields (mrtb/core/name_value.hpp); hosts, world_host and
  // agent_hosts are read together by the loader, and cyclonedds_xml is checked as XML.
  template <class A>
  void Serialize(A* a) {
    a->Visit(MRTB_NVP(transport));
    a->Visit(MRTB_NVP(wall_clock_limit_s), Bound{0, kMaxSeconds, true});
    a->Visit(MRTB_NVP(teardown_grace_s), Bound::interval_of(0, kMaxSeconds));
    a->Visit(MRTB_NVP(clock));
    a->Visit(MRTB_NVP(realtime_scale), Bound::above(0));
    a->Visit(MRTB_NVP(realtime_policy));
    a->Visit(MRTB_NVP(domain_base), Bound::interval_of(0, 132));
    a->Visit(MRTB_NVP(reuse_processes));
    a->Visit(MRTB_NVP(cyclonedds_xml));
  }
};

// output.event_log (docs/observing.md): the per-trial event log. Default: on for `mrtb run`, off in
// campaigns (resolved by the command before anything runs, so config_used.yaml names what ran).
enum class EventLogMode { Default, Off, On, Failed };
const char* event_log_mode_name(EventLogMode m);  // default | false | true | failed
// The value of an `event_log` key: true, false or failed (InputError "FILE: key 'KEY': ..." otherwise).
EventLogMode parse_event_log_value(const YAML::Node& v, const std::string& file, const std::string& key);
// The mode a trial records with: Default resolved to `dflt`.
inline EventLogMode resolve_event_log(EventLogMode m, EventLogMode dflt) {
  return m == EventLogMode::Default ? dflt : m;
}

// A run's config: the trial settings every trial of the run gets (allocator, channel, timing, planner,
// shell, caps: TrialSettings, mrtb/sim/trial.hpp) and the run's own sections.
struct RunConfig : TrialSettings {
  std::string source_file;
  MissionConfig mission;
  SeedConfig seed;
  TestbedConfig testbed;
  // Not a config key: a live view's pacing of the runs' event logs (mrtb run --view, --view-pace,
  // --view-control), passed to the writers as an argument.
  ViewPacing view;
  std::string output_dir = "runs/default";
  EventLogMode event_log = EventLogMode::Default;  // output.event_log: true | false | failed
  bool plots = false;                              // output.plots: a trajectory picture per trial
  // The `output:` section's plain fields (event_log is read by parse_event_log_value).
  template <class A>
  void SerializeOutput(A* a) {
    a->Visit(NameValue<std::string>{"dir", &output_dir});
    a->Visit(NameValue<bool>{"plots", &plots});
  }
  // Whether the trial's processes write the event log (On or Failed; plots need it too).
  bool records_events() const { return event_log == EventLogMode::On || event_log == EventLogMode::Failed || plots; }
};

// Parses a config; throws InputError naming file/key/reason.
RunConfig load_run_config(const std::string& path);
// testbed.clock realtime (docs/configuration.md): what the real-time clock cannot honour in `c`, as
// {key, reason}; empty key = fine. The DDS transport on one host; loss models that need no positions;
// no rate limit, trace or replay.
std::pair<std::string, std::string> realtime_problem(const RunConfig& c);
RunConfig parse_run_config(const YAML::Node& root, const std::string& source_name, const std::string& base_dir);
// The fully resolved config as YAML (every default written out).
std::string dump_run_config(const RunConfig& c);
// The keys every section of a run config accepts, from the field lists the loader reads them with
// (the channel's, which depend on its model, excepted): docs/configuration.md's key table is checked
// against them.
std::map<std::string, std::set<std::string>> run_config_section_keys();

std::vector<Cell> mission_starts(const MissionConfig& m);
// Reads the config's scenario file row by row (every row validated; throws InputError) and hands each
// row the config selects to `each` (may be empty) until it returns false; returns how many it handed.
// `first_name` / `num_name` name mission.first_trial / mission.num_trials in messages when they came
// from elsewhere (a command-line option); by default the messages name the config file's keys. A
// selection past the file's last row is found at the end of the file.
size_t scan_selected_scenarios(const RunConfig& c, const std::function<bool(const Scenario&)>& each,
                               const std::string& first_name = "", const std::string& num_name = "");
// The scenarios the config selects, all in memory (the same checks).
std::vector<Scenario> load_selected_scenarios(const RunConfig& c, const std::string& first_name = "",
                                              const std::string& num_name = "");
uint64_t trial_seed(const SeedConfig& s, int trial_id);
TrialSpec make_trial_spec(const RunConfig& c, const Scenario& sc);

}  // namespace mrtb
