#pragma once
// The process-facing trial description: everything mrtb-world and mrtb-agent are given of a trial, in
// one YAML file (DIR/trial.yaml) that the orchestrator writes and the processes read. It holds the
// TrialSpec (the trial's id, seed, grid, robots, starts, heading and targets, and its allocator,
// channel, timing, planner, shell and caps sections, written with the run config's own section
// writers) and what the processes take from the run: the clock, the real-time scale and whether the
// world records the event log; and, for the teardown tests only, the test hooks. The processes never
// see the run config.
#include <yaml-cpp/yaml.h>

#include <string>

#include "mrtb/core/name_value.hpp"
#include "mrtb/sim/event_log.hpp"
#include "mrtb/sim/trial.hpp"

namespace mrtb {

// testbed.clock: the engine's virtual clock, or each process on CLOCK_MONOTONIC (docs/testbed.md).
enum class ClockMode { Virtual, Realtime };
inline EnumNames<ClockMode> names_of(ClockMode) {
  static constexpr std::pair<ClockMode, const char*> k[] = {{ClockMode::Virtual, "virtual"},
                                                            {ClockMode::Realtime, "realtime"}};
  return k;
}
const char* clock_name(ClockMode c);  // virtual | realtime
// "" and sets `c` when `s` names a clock, else the reason for a one-line error.
std::string parse_clock(const std::string& s, ClockMode& c);

// Test hooks: the faults the teardown tests inject (docs/testbed.md "Test hooks"). Agent `robot`
// aborts (crash) or hangs (hang) when it is about to serve its event `at_event` (virtual time: the
// WAKE of that event; real time: its at_event-th step). Unset: robot -1. Each agent reads them from
// the trial's description; they are no part of the control protocol.
struct FaultHook {
  int robot = -1;
  long at_event = -1;
  bool set() const { return robot >= 0; }
  long at(int rid) const { return robot >= 0 && robot == rid ? at_event : -1; }  // -1: not this robot
};
struct TestHooks {
  FaultHook crash, hang;
  bool any() const { return crash.set() || hang.set(); }
};

struct TrialDescription {
  TrialSpec spec;
  ClockMode clock = ClockMode::Virtual;
  double realtime_scale = 1.0;  // realtime: wall seconds per simulated second
  bool event_log = false;       // the world writes the trial's event log (events.csv)
  ViewPacing view;              // a live view's pacing of the event log's writer (none by default)
  TestHooks hooks;              // the optional test_hooks section (written only when a hook is set)
};

// The description's file in a trial's folder.
inline constexpr const char* kTrialDescriptionFile = "trial.yaml";

// The description as YAML (every field written; doubles in their shortest exact form).
std::string dump_trial_description(const TrialDescription& d);
// Strict reading (unknown keys, bad types and values are InputErrors naming `file`, the key and the
// reason); a plugin allocator is loaded and checked against its pinned sha256 as the config loader does.
TrialDescription parse_trial_description(const YAML::Node& root, const std::string& file);
TrialDescription load_trial_description(const std::string& path);

// Reads the descriptions of a session's trials, one after another, as load_trial_description does.
// Within a session everything after the `trial:` block (the settings) changes only with the
// condition, which a campaign's runs keep for many trials in a row, and reading it is most of the
// cost (yaml-cpp scans character by character): when a
// file's text after its `trial:` block equals the last one read in full, only the block is read and
// the settings are those read then (the same text, so the same result, errors included). Settings
// that name a plugin (resolved against the file's folder, the library loaded and its hash checked)
// are read in full every time.
class TrialDescriptionReader {
 public:
  TrialDescription load(const std::string& path);
  long full_reads() const { return full_reads_; }  // files read in full so far

 private:
  std::string rest_;       // the text after the `trial:` block of the last file read in full ("": none to reuse)
  TrialDescription last_;  // what it held
  long full_reads_ = 0;
};

}  // namespace mrtb
