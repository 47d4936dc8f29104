#include "mrtb/orchestrator/run_folder.hpp"

#include <signal.h>
#include <unistd.h>

#include <cerrno>

#include <ctime>
#include <filesystem>
#include <sstream>

#include "mrtb/orchestrator/runner.hpp"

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

RunFolder::RunFolder(std::string final_dir) : final_(std::move(final_dir)) {
  fs::path p = fs::absolute(final_).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  final_ = p.string();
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
  std::ostringstream r;
  r << "mrtb_version: " << mrtb_version() << "\n"
    << "git_commit: " << mrtb_git_commit() << "\n"
    << "cyclonedds_version: \"" << cyclonedds_version() << "\"\n"
    << "host: " << host_name() << "\n"
    << "config_file: " << fs::absolute(cfg.source_file).lexically_normal().string() << "\n"
    << "transport: " << rec.transport << "\n"
    << "started: " << rec.started << "\n"
    << "finished: " << rec.finished << "\n"
    << "trials:\n";
  int failed = 0;
  for (auto& t : rec.trials) {
    r << "  - {trial_id: " << t.trial_id << ", seed: " << t.seed << ", status: " << t.status;
    if (!t.error.empty()) {
      std::string e = t.error;
      for (auto& c : e) if (c == '"' || c == '\n') c = '\'';
      r << ", error: \"" << e << "\"";
    }
    r << "}\n";
    if (t.status != "ok") ++failed;
  }
  r << "exit_status: " << (failed ? 3 : 0) << "\n";
  write_file_atomic((fs::path(tmp_) / "run.yaml").string(), r.str());
  std::error_code ec;
  if (fs::exists(final_)) {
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
