#include "mrtb/orchestrator/run_folder.hpp"

#include <signal.h>
#include <unistd.h>

#include <cerrno>

#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>

#include "mrtb/orchestrator/runner.hpp"
#include "mrtb/world/errors.hpp"

#include <yaml-cpp/yaml.h>

namespace mrtb {
namespace fs = std::filesystem;

std::string now_iso8601() {
  std::time_t t = std::time(nullptr);
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

std::string host_name() {
  char buf[256] = {0};
  if (::gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

std::string run_yaml(const RunConfig& cfg, const RunRecord& rec) {
  YAML::Emitter r;
  r << YAML::BeginMap;
  r << YAML::Key << "mrtb_version" << YAML::Value << mrtb_version();
  r << YAML::Key << "git_commit" << YAML::Value << mrtb_git_commit();
  r << YAML::Key << "cyclonedds_version" << YAML::Value << cyclonedds_version();
  r << YAML::Key << "host" << YAML::Value << host_name();
  r << YAML::Key << "config_file" << YAML::Value << fs::absolute(cfg.source_file).lexically_normal().string();
  r << YAML::Key << "transport" << YAML::Value << rec.transport;
  r << YAML::Key << "started" << YAML::Value << rec.started;
  r << YAML::Key << "finished" << YAML::Value << rec.finished;
  r << YAML::Key << "trials" << YAML::Value << YAML::BeginSeq;
  int failed = 0;
  for (auto& t : rec.trials) {
    r << YAML::Flow << YAML::BeginMap << YAML::Key << "trial_id" << YAML::Value << t.trial_id << YAML::Key << "seed"
      << YAML::Value << t.seed << YAML::Key << "status" << YAML::Value << t.status;
    if (!t.error.empty()) r << YAML::Key << "error" << YAML::Value << YAML::DoubleQuoted << t.error;
    r << YAML::EndMap;
    if (t.status != "ok") ++failed;
  }
  r << YAML::EndSeq;
  r << YAML::Key << "exit_status" << YAML::Value << (failed ? 3 : 0);
  r << YAML::EndMap;
  return std::string(r.c_str()) + "\n";
}

namespace {

fs::path normal_target(const std::string& dir) {
  fs::path p = fs::absolute(dir).lexically_normal();
  if (p.filename().empty() && p.has_parent_path() && p != p.root_path()) p = p.parent_path();
  return p;
}

// A folder whose run.yaml is a regular file that mrtb wrote (it starts with "mrtb_version: ").
bool is_run_folder(const fs::path& p) {
  std::error_code ec;
  if (!fs::is_regular_file(fs::symlink_status(p / "run.yaml", ec))) return false;
  std::ifstream f(p / "run.yaml");
  std::string first;
  std::getline(f, first);
  return first.rfind("mrtb_version: ", 0) == 0;
}

// Classifies what stands at `p`; "" when it may be used, else why not.
std::string why_not_usable(const fs::path& p, const std::function<std::string(const fs::path&)>& folder_check) {
  std::error_code ec;
  auto st = fs::symlink_status(p, ec);
  if (ec && ec != std::errc::no_such_file_or_directory && ec != std::errc::not_a_directory)
    return "cannot inspect it: " + ec.message();
  if (!fs::exists(st)) {
    // Each existing ancestor must be a folder (creating the folder must not fail half-way).
    for (fs::path a = p.parent_path(); !a.empty(); a = a.parent_path()) {
      auto as = fs::status(a, ec);
      if (fs::exists(as)) {
        if (!fs::is_directory(as)) return std::string("'").append(a.string()).append("' is not a folder");
        break;
      }
      if (a == a.root_path()) break;
    }
    return "";
  }
  if (fs::is_symlink(st)) return "it is a symbolic link; give the real folder";
  if (!fs::is_directory(st)) return "it is a file, not a folder; refusing to replace it";
  if (fs::is_empty(p, ec)) return "";
  return folder_check(p);
}

}  // namespace

void check_run_folder_target(const std::string& dir, bool force) {
  const fs::path p = normal_target(dir);
  std::string why = why_not_usable(p, [&](const fs::path& f) -> std::string {
    if (!is_run_folder(f))
      return "it is a folder that is not empty and not an mrtb run folder (no run.yaml written by mrtb); "
             "refusing to replace it (choose another folder, or empty it)";
    if (force) return "";
    static const std::set<std::string> ours = {"config_used.yaml",
                                               "run.yaml",
                                               "trial_summary.csv",
                                               "system_performance.csv",
                                               "robot_performance.csv",
                                               "target_performance.csv",
                                               "link_performance.csv",
                                               "drop_trace.csv",
                                               "trials"};
    std::error_code ec;
    for (auto& e : fs::directory_iterator(f, ec)) {
      const std::string n = e.path().filename().string();
      if (!ours.count(n))
        return "it is an earlier run folder that also holds '" + n +
               "', which mrtb did not write; refusing to replace it (move that away, or use --force to "
               "replace the run folder anyway)";
    }
    return "";
  });
  if (!why.empty()) throw InputError("output folder " + p.string() + ": " + why);
}

void check_output_folder(const std::string& dir, const std::string& what, const std::vector<std::string>& markers) {
  const fs::path p = normal_target(dir);
  std::string why = why_not_usable(p, [&](const fs::path& f) -> std::string {
    std::error_code ec;
    for (auto& m : markers)
      if (fs::exists(fs::symlink_status(f / m, ec))) return "";
    std::string names;
    for (auto& m : markers) names += (names.empty() ? "" : " or ") + m;
    return "it is a folder that is not empty and not a " + what + " (no " + names +
           "); refusing to write into it (choose another folder, or empty it)";
  });
  if (!why.empty()) throw InputError(what + " " + p.string() + ": " + why);
}

RunFolder::RunFolder(std::string final_dir, bool force) : final_(std::move(final_dir)), force_(force) {
  fs::path p = normal_target(final_);
  final_ = p.string();
  check_run_folder_target(final_, force_);
  fs::create_directories(p.parent_path());
  const std::string prefix = std::string(".").append(p.filename().string()).append(".tmp-");
  // Staging folders left by an earlier run of this folder that was killed (its pid is gone) are removed.
  std::error_code ec;
  for (auto& e : fs::directory_iterator(p.parent_path(), ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(prefix, 0) != 0) continue;
    const std::string pid = n.substr(prefix.size());
    if (pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos) continue;
    if (::kill(pid_t(std::stol(pid)), 0) != 0 && errno == ESRCH) fs::remove_all(e.path(), ec);
  }
  tmp_ = (p.parent_path() / (prefix + std::to_string(::getpid()))).string();
  fs::remove_all(tmp_);
  fs::create_directories(tmp_);
}

RunFolder::~RunFolder() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(tmp_, ec);
  }
}

std::string RunFolder::trial_work_dir(int trial_id) {
  fs::path d = fs::path(tmp_) / "trials" / ("trial_" + std::to_string(trial_id));
  return d.string();
}

void RunFolder::commit(const RunConfig& cfg, const TrialTables& tables, const RunRecord& rec) {
  write_file_atomic((fs::path(tmp_) / "config_used.yaml").string(), dump_run_config(cfg));
  write_tables(tables, tmp_);
  write_file_atomic((fs::path(tmp_) / "run.yaml").string(), run_yaml(cfg, rec));
  std::error_code ec;
  // The target may have changed during the run: check it again; if it may no longer be replaced, the
  // results stay in a sibling folder and the user is told where.
  try {
    check_run_folder_target(final_, force_);
  } catch (const InputError& e) {
    const std::string kept = final_ + ".new-" + std::to_string(::getpid());
    fs::rename(tmp_, kept);
    committed_ = true;
    throw InputError(std::string(e.what()) + " (it changed during the run; the results are in " + kept + ")");
  }
  if (fs::exists(fs::symlink_status(final_, ec))) {
    std::string old = final_ + ".old-" + std::to_string(::getpid());
    fs::rename(final_, old);
    fs::rename(tmp_, final_);
    fs::remove_all(old, ec);
  } else {
    fs::rename(tmp_, final_);
  }
  committed_ = true;
}

}  // namespace mrtb
