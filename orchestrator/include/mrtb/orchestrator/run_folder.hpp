#pragma once
// A run folder written whole: everything goes to a temporary sibling folder that is renamed into place
// at the end, so a crash or Ctrl-C never leaves a half-written run folder.
#include <string>
#include <vector>

#include "mrtb/orchestrator/config.hpp"
#include "mrtb/sim/tables.hpp"

namespace mrtb {

struct RunRecord {
  struct Trial {
    int trial_id;
    uint64_t seed;
    std::string status;
    std::string error;
  };
  std::string started, finished, transport;
  std::vector<Trial> trials;
};

std::string now_iso8601();
std::string host_name();
// run.yaml of a run folder (yaml-cpp's emitter: any path or error text reads back as written).
std::string run_yaml(const RunConfig& cfg, const RunRecord& rec);

// Output-folder safety: mrtb never deletes or writes into a regular file or a folder it did not make.
// Throws InputError (exit 2) unless `dir` is absent, an empty folder, or an earlier run folder (a
// folder whose run.yaml mrtb wrote). An earlier run folder that holds anything mrtb does not write
// there (a user's notes, say) is refused too unless `force`; nothing else is ever replaced.
void check_run_folder_target(const std::string& dir, bool force);
// The same rule for other output folders (campaigns, merges): absent, an empty folder, or a folder
// holding one of `markers` (e.g. a campaign's journal). `what` names the folder kind in the message.
void check_output_folder(const std::string& dir, const std::string& what, const std::vector<std::string>& markers);

class RunFolder {
 public:
  // Checks `final_dir` with check_run_folder_target before touching anything.
  explicit RunFolder(std::string final_dir, bool force = false);
  ~RunFolder();  // removes the temporary folder if commit() was not reached
  const std::string& path() const { return final_; }
  const std::string& staging() const { return tmp_; }
  // Per-trial folder for process logs and exit statuses (inside the staging folder).
  std::string trial_work_dir(int trial_id);
  // Writes config_used.yaml, the four tables and run.yaml, then renames the folder into place
  // (an earlier run folder of the same name is replaced; the target is checked again first).
  void commit(const RunConfig& cfg, const TrialTables& tables, const RunRecord& rec);

 private:
  std::string final_, tmp_;
  bool force_ = false;
  bool committed_ = false;
};

}  // namespace mrtb
