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

class RunFolder {
 public:
  explicit RunFolder(std::string final_dir);
  ~RunFolder();  // removes the temporary folder if commit() was not reached
  const std::string& path() const { return final_; }
  const std::string& staging() const { return tmp_; }
  // Per-trial folder for process logs and exit statuses (inside the staging folder).
  std::string trial_work_dir(int trial_id);
  // Writes config_used.yaml, the four tables and run.yaml, then renames the folder into place
  // (an existing folder of the same name is replaced).
  void commit(const RunConfig& cfg, const TrialTables& tables, const RunRecord& rec);

 private:
  std::string final_, tmp_;
  bool committed_ = false;
};

}  // namespace mrtb
