#include "mrtb/orchestrator/run_folder.hpp"

#include <signal.h>
#include <unistd.h>

#include <cerrno>

#include <ctime>
#include <filesystem>
#include <sstream>

#include "mrtb/orchestrator/runner.hpp"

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

RunFolder::RunFolder(std::string final_dir) : final_(std::move(final_dir)) {
  fs::path p = fs::absolute(final_).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  final_ = p.string();
  fs::create_directories(p.parent_path());
  const std::string prefix = "." + p.filename().string() + ".tmp-";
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
