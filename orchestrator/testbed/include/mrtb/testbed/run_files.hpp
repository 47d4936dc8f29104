#pragma once
// The files a trial's processes are started with: the resolved config (dump_run_config of the run's
// config with the trial spec's sections written back) and a trial file (trial id, seed, grid, starts,
// heading, targets). Both runners therefore build the same TrialSpec. Orchestrator layer (it knows
// RunConfig); mrtb-world and mrtb-agent read them with it.
#include <string>

#include "mrtb/orchestrator/config.hpp"
#include "mrtb/sim/trial.hpp"

namespace mrtb::dds {

// Writes DIR/config.yaml and DIR/trial.yaml.
void write_trial_files(const RunConfig& cfg, const TrialSpec& spec, const std::string& dir);
// Reads them back (throws InputError / std::runtime_error). `cfg_out` may be null.
TrialSpec read_trial_spec(const std::string& config_path, const std::string& trial_path, RunConfig* cfg_out);

// The trial of `trial_path` under an already loaded config (a session's processes load the config once;
// read_trial_spec = load_run_config + this).
TrialSpec trial_spec_from(const RunConfig& cfg, const std::string& trial_path);
// What must be equal for two trials to share a session: the resolved config with the spec's sections
// written back, minus the scenario file / trial selection (the per-trial part lives in trial.yaml).
std::string session_key(const RunConfig& cfg, const TrialSpec& spec);

// SCHED_BATCH (use_batch_scheduling) for a virtual-clock process, called before its participant (and so
// any Cyclone thread) exists. A real-time process keeps the normal policy: its timers must wake it on
// time, which is what SCHED_BATCH's wake-up penalty trades away.
void batch_scheduling_for(const RunConfig& cfg);

// What `mrtb-world --version` / `mrtb-agent --version` print (the ssh launcher compares it).
std::string testbed_version_line();

}  // namespace mrtb::dds
