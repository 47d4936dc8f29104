#pragma once
// A run folder written whole (StagedFolder): the trials' rows go to the staging folder's tables as each
// trial finishes (memory flat in the trial count), and the folder is renamed into place at the end, so a
// crash or Ctrl-C never leaves a half-written run folder.
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "mrtb/core/output_target.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/orchestrator/machine_load.hpp"
#include "mrtb/sim/tables.hpp"

namespace YAML {
class Emitter;
}

namespace mrtb {

// `machine: {cpus, load_1min_start, load_1min_end}` of run.yaml and a campaign's manifest.
void emit_machine(YAML::Emitter& e, const MachineLoad& start, const MachineLoad& end);

struct RunRecord {
  struct Trial {
    int trial_id;
    uint64_t seed;
    std::string status;
    std::string error;
    std::string realtime{};         // real time: held | missed ("" in virtual time)
    std::string realtime_reason{};  // the failed criteria when missed
    int attempts = 1;               // real time under testbed.realtime_policy retry: runs of this trial
  };
  std::string started, finished, transport;
  MachineLoad load_start, load_end;  // the machine at the start and end of the run
  std::string realtime_worst;        // real time: the worst criterion of the run (RealtimeCheck::text, trial named)
  std::string folder_id;  // the id the run folder's marker holds too
  std::vector<Trial> trials;
};

std::string now_iso8601();
std::string host_name();
// run.yaml of a run folder (yaml-cpp's emitter: any path or error text reads back as written).
std::string run_yaml(const RunConfig& cfg, const RunRecord& rec);
// The `allocator_plugin` entry of run.yaml and of a campaign's manifest.yaml: the library's path, the
// name and version it declares and the SHA-256 of the file as loaded (the plugin is loaded already).
// With the effective params of the PYTHON plugin (python.module ...), also `python: {module, class,
// path, module_sha256}`: the Python class that ran.
void emit_allocator_plugin(YAML::Emitter& e, const std::string& path,
                           const std::map<std::string, std::string>& params = {});

// The output folder of `mrtb run` (docs/configuration.md "Output folders"): absent, an empty folder,
// or an earlier run folder (its .mrtb-folder marker says kind=run and its run.yaml records the same
// folder_id); an earlier run folder that holds anything mrtb did not write there (a user's notes, say)
// only with `force`. Never the config or scenario file the run reads, nor a folder holding them.
// `option` names the path in messages ("--out", "c.yaml: key 'output.dir'").
OutputTarget run_folder_target(const std::string& option, const std::string& dir, bool force, const RunConfig& cfg);

class RunFolder {
 public:
  // Checks the target before touching anything and creates the staging folder.
  explicit RunFolder(OutputTarget target);
  ~RunFolder();  // the staging folder goes unless commit() was reached
  const std::string& path() const { return folder_.path(); }
  const std::string& staging() const { return folder_.staging(); }
  // Per-trial folder for process logs and exit statuses (inside the staging folder).
  std::string trial_work_dir(int trial_id);
  // Appends one trial's rows to the tables and its line to run.yaml's trial list (both on disk).
  void add_trial(const TrialTables& rows, const RunRecord::Trial& trial);
  // Writes config_used.yaml, finishes the tables, writes run.yaml (rec's times and transport, the
  // trials added; rec.trials is not read), then renames the folder into place (an earlier run folder
  // there is replaced; the target is checked again first).
  void commit(const RunConfig& cfg, RunRecord rec);

 private:
  StagedFolder folder_;
  TableFiles tables_;
  std::FILE* trials_ = nullptr;  // run.yaml's trial lines so far
  int failed_ = 0;
  int rt_trials_ = 0, rt_held_ = 0;  // real-time trials added, of them held
};

}  // namespace mrtb
