#pragma once
// Running the trials of a config with a chosen transport, and writing a run folder.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "mrtb/description/version.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/sim/tables.hpp"
#include "mrtb/sim/trial.hpp"

namespace mrtb {

// One trial, however it is executed. `work_dir` is a folder the runner may use for per-process logs
// and exit statuses (the DDS runner writes them there; the in-process runner writes nothing).
class TrialRunner {
 public:
  virtual ~TrialRunner() = default;
  virtual std::string transport() const = 0;
  virtual TrialOutcome run(const RunConfig& cfg, const TrialSpec& spec, const std::string& work_dir) = 0;
  // What of `cfg` this machine must provide, checked before anything runs or is written (the DDS
  // runner: testbed.hosts' network namespaces, interfaces and addresses). Throws InputError ("FILE:
  // key 'K': reason"); the in-process runner needs nothing.
  virtual void preflight(const RunConfig& cfg) { (void)cfg; }
};

// The in-process runner; with the event log on (cfg.records_events()) and a work dir it writes
// WORK_DIR/events.csv.
class InprocRunner final : public TrialRunner {
 public:
  std::string transport() const override { return "inproc"; }
  TrialOutcome run(const RunConfig& cfg, const TrialSpec& spec, const std::string& work_dir) override;
};

// After a trial: removes the event log when output.event_log says it is not kept (false, or failed and
// the trial succeeded) and draws the trial's picture when output.plots asks (docs/observing.md). A
// picture that cannot be drawn is a warning on stderr, never a failed trial.
void finish_trial_observation(const RunConfig& cfg, const std::string& work_dir, bool trial_ok);
// The trial picture of output.plots from the event log at `log` into `png` (docs/observing.md); a
// picture that cannot be drawn is a warning on stderr, never a failed trial.
void draw_trial_picture(const std::string& log, const std::string& png);

// Factory for a transport name ("inproc", "dds"); the DDS one exists when the project was built with it.
using RunnerFactory = std::function<std::unique_ptr<TrialRunner>()>;
void register_runner(const std::string& transport, RunnerFactory f);
std::unique_ptr<TrialRunner> make_runner(const std::string& transport);

RunMeta run_meta(const RunConfig& c);

// The transports a config or command line may name: "" when `t` is one, else the reason
// ("must be dds or inproc (got 'x')") for the caller's one-line error.
std::string transport_error(const std::string& t);

// The Error outcome of a trial that produced none (a failed process, a runner exception): truth and
// counters of the trial's shape, the allocator's table name.
TrialOutcome failed_outcome(const TrialSpec& spec, const std::string& why);
// Makes a runner's outcome complete enough for the tables: a missing truth (an Error, if the runner
// claimed success), bus counters of the trial's size, the allocator's name.
void complete_outcome(TrialOutcome& o, const TrialSpec& spec);

// Version strings recorded with every run (mrtb_version and mrtb_git_commit: mrtb/description/version.hpp).
std::string cyclonedds_version();

}  // namespace mrtb
