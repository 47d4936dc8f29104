#pragma once
// What the orchestrator gives a trial's processes: the trial description (mrtb/description/
// trial_description.hpp: the trial spec plus the run's clock, scale and event-log wish, and the test
// hooks) in the trial's folder, and the key that decides which consecutive trials may share one set of
// processes.
#include <string>

#include "mrtb/description/trial_description.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/sim/trial.hpp"

namespace mrtb::dds {

// The description the processes of trial `spec` of run `cfg` read.
TrialDescription trial_description(const RunConfig& cfg, const TrialSpec& spec);
// Writes DIR/trial.yaml (kTrialDescriptionFile), with `hooks` (the teardown tests' faults) when set.
void write_trial_files(const RunConfig& cfg, const TrialSpec& spec, const std::string& dir,
                       const TestHooks& hooks = {});
// What must be equal for two trials to share a session: the resolved config minus what each trial's
// description carries (the scenario and trial selection, the allocator, channel, timing, planner,
// shell and caps sections), with the spec's grid and team.
std::string session_key(const RunConfig& cfg, const TrialSpec& spec);

}  // namespace mrtb::dds
