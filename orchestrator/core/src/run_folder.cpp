#include "mrtb/orchestrator/run_folder.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>

#include "mrtb/core/errors.hpp"
#include "mrtb/orchestrator/runner.hpp"
#include "mrtb/robot/plugin_allocator.hpp"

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

MachineLoad machine_load() {
  MachineLoad m;
  double l[1];
  if (::getloadavg(l, 1) == 1) m.load_1min = l[0];
  const long n = ::sysconf(_SC_NPROCESSORS_ONLN);
  m.cpus = n > 0 ? int(n) : 0;
  return m;
}

void emit_machine(YAML::Emitter& e, const MachineLoad& start, const MachineLoad& end) {
  e << YAML::Key << "machine" << YAML::Value << YAML::Flow << YAML::BeginMap;
  e << YAML::Key << "cpus" << YAML::Value << start.cpus;
  auto load = [](double v) {  // as uptime prints it (a YAML number)
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f", v);
    return std::string(buf);
  };
  e << YAML::Key << "load_1min_start" << YAML::Value << load(start.load_1min);
  e << YAML::Key << "load_1min_end" << YAML::Value << load(end.load_1min);
  e << YAML::EndMap;
}

void emit_allocator_plugin(YAML::Emitter& e, const std::string& path, const std::map<std::string, std::string>& params) {
  const LoadedPlugin& p = load_allocator_plugin(path);
  e << YAML::Key << "allocator_plugin" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "file" << YAML::Value << p.path;
  e << YAML::Key << "name" << YAML::Value << p.name;
  e << YAML::Key << "version" << YAML::Value << YAML::DoubleQuoted << p.version;
  e << YAML::Key << "sha256" << YAML::Value << p.sha256;
  if (params.count("python.module")) {
    e << YAML::Key << "python" << YAML::Value << YAML::BeginMap;
    for (const char* k : {"module", "class", "path", "module_sha256"})
      if (auto it = params.find(std::string("python.") + k); it != params.end())
        e << YAML::Key << k << YAML::Value << it->second;
    e << YAML::Key << "algorithm" << YAML::Value << plugin_algorithm_name(p, params);  // the tables' name
    e << YAML::EndMap;
  }
  e << YAML::EndMap;
}

namespace {

// run.yaml's keys before the trial list (no final newline).
std::string run_yaml_head(const RunConfig& cfg, const RunRecord& rec) {
  YAML::Emitter r;
  r << YAML::BeginMap;
  r << YAML::Key << "mrtb_version" << YAML::Value << mrtb_version();
  r << YAML::Key << "folder_id" << YAML::Value << rec.folder_id;
  r << YAML::Key << "git_commit" << YAML::Value << mrtb_git_commit();
  r << YAML::Key << "cyclonedds_version" << YAML::Value << cyclonedds_version();
  r << YAML::Key << "host" << YAML::Value << host_name();
  r << YAML::Key << "config_file" << YAML::Value << fs::absolute(cfg.source_file).lexically_normal().string();
  r << YAML::Key << "transport" << YAML::Value << rec.transport;
  if (!cfg.allocator.plugin.empty()) emit_allocator_plugin(r, cfg.allocator.plugin, cfg.allocator.params);
  r << YAML::Key << "started" << YAML::Value << rec.started;
  r << YAML::Key << "finished" << YAML::Value << rec.finished;
  emit_machine(r, rec.load_start, rec.load_end);
  r << YAML::EndMap;
  return r.c_str();
}

// One item of run.yaml's trial list, with its newline.
std::string run_yaml_trial(const RunRecord::Trial& t) {
  YAML::Emitter r;
  r << YAML::Flow << YAML::BeginMap << YAML::Key << "trial_id" << YAML::Value << t.trial_id << YAML::Key << "seed"
    << YAML::Value << t.seed << YAML::Key << "status" << YAML::Value << t.status;
  if (!t.error.empty()) r << YAML::Key << "error" << YAML::Value << YAML::DoubleQuoted << t.error;
  if (!t.realtime.empty()) {
    r << YAML::Key << "realtime" << YAML::Value << t.realtime;
    if (!t.realtime_reason.empty())
      r << YAML::Key << "realtime_reason" << YAML::Value << YAML::DoubleQuoted << t.realtime_reason;
    r << YAML::Key << "attempts" << YAML::Value << t.attempts;
  }
  r << YAML::EndMap;
  return std::string("  - ") + r.c_str() + "\n";
}

// The run's real-time summary (only when it ran real-time trials) and its exit status.
std::string run_yaml_tail(const RunConfig& cfg, const RunRecord& rec, int failed, int rt_trials, int rt_held) {
  std::string s;
  if (rt_trials > 0) {
    YAML::Emitter r;
    r << YAML::BeginMap << YAML::Key << "realtime" << YAML::Value << YAML::Flow << YAML::BeginMap;
    r << YAML::Key << "policy" << YAML::Value << realtime_policy_name(cfg.testbed.realtime_policy);
    r << YAML::Key << "trials" << YAML::Value << rt_trials;
    r << YAML::Key << "held" << YAML::Value << rt_held;
    r << YAML::Key << "missed" << YAML::Value << rt_trials - rt_held;
    r << YAML::Key << "worst" << YAML::Value << YAML::DoubleQuoted << rec.realtime_worst;
    r << YAML::EndMap << YAML::EndMap;
    s = std::string(r.c_str()) + "\n";
  }
  return s + "exit_status: " + std::to_string(failed ? 3 : 0) + "\n";
}

}  // namespace

std::string run_yaml(const RunConfig& cfg, const RunRecord& rec) {
  std::string s = run_yaml_head(cfg, rec) + "\ntrials:" + (rec.trials.empty() ? " []\n" : "\n");
  int failed = 0, rt = 0, held = 0;
  for (auto& t : rec.trials) {
    s += run_yaml_trial(t);
    failed += t.status != "ok";
    rt += !t.realtime.empty();
    held += t.realtime == "held";
  }
  return s + run_yaml_tail(cfg, rec, failed, rt, held);
}

namespace {

// The first lines of DIR/run.yaml (a regular file, not a link) record `folder_id: ID`.
bool run_yaml_records(const fs::path& dir, const std::string& id) {
  std::error_code ec;
  if (!fs::is_regular_file(fs::symlink_status(dir / "run.yaml", ec))) return false;
  std::ifstream f(dir / "run.yaml");
  std::string line;
  for (int i = 0; i < 10 && std::getline(f, line); ++i)
    if (line == "folder_id: " + id) return true;
  return false;
}

// A run folder of an mrtb before folder markers: a run.yaml whose first line is "mrtb_version: ...".
bool old_run_folder(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_regular_file(fs::symlink_status(dir / "run.yaml", ec))) return false;
  std::ifstream f(dir / "run.yaml");
  std::string first;
  std::getline(f, first);
  return first.rfind("mrtb_version: ", 0) == 0;
}

}  // namespace

OutputTarget run_folder_target(const std::string& option, const std::string& dir, bool force, const RunConfig& cfg) {
  OutputTarget t;
  t.option = option;
  t.what = "output folder";
  t.path = dir;
  t.force = force;
  t.inputs = {cfg.source_file, cfg.mission.scenario_path};
  t.earlier = [](const fs::path& f, bool force) -> std::string {
    if (!read_folder_marker(f) && old_run_folder(f)) return older_mrtb_folder("a run folder", "a run.yaml");
    return earlier_marked_folder(f, force, "run", "run folder", run_yaml_records);
  };
  return t;
}

RunFolder::RunFolder(OutputTarget target) : folder_(std::move(target), "run"), tables_(folder_.staging()) {
  const std::string p = staging() + "/.run.yaml.trials";
  trials_ = std::fopen(p.c_str(), "w+bx");
  if (!trials_) throw std::runtime_error("cannot write " + p + ": " + std::strerror(errno));
}

RunFolder::~RunFolder() {
  if (trials_) std::fclose(trials_);
}

std::string RunFolder::trial_work_dir(int trial_id) {
  fs::path d = fs::path(staging()) / "trials" / ("trial_" + std::to_string(trial_id));
  return d.string();
}

void RunFolder::add_trial(const TrialTables& rows, const RunRecord::Trial& trial) {
  tables_.append(rows);
  const std::string line = run_yaml_trial(trial);
  if (std::fwrite(line.data(), 1, line.size(), trials_) != line.size())
    throw std::runtime_error("write failed: " + staging() + "/.run.yaml.trials: " + std::strerror(errno));
  failed_ += trial.status != "ok";
  rt_trials_ += !trial.realtime.empty();
  rt_held_ += trial.realtime == "held";
}

void RunFolder::commit(const RunConfig& cfg, RunRecord rec) {
  write_file_atomic((fs::path(staging()) / "config_used.yaml").string(), dump_run_config(cfg));
  tables_.finish();
  // run.yaml: the head, the trial lines as they were appended, the exit status.
  rec.folder_id = folder_.id();
  const std::string path = staging() + "/run.yaml";
  std::FILE* out = std::fopen(path.c_str(), "wbx");
  if (!out) throw std::runtime_error("cannot write " + path + ": " + std::strerror(errno));
  bool ok = true;
  auto put = [&](const char* p, size_t n) { ok = ok && std::fwrite(p, 1, n, out) == n; };
  const std::string head = run_yaml_head(cfg, rec) + "\ntrials:";
  put(head.data(), head.size());
  if (std::ftell(trials_) == 0) put(" []", 3);
  put("\n", 1);
  std::rewind(trials_);
  char buf[1 << 16];
  for (size_t got; (got = std::fread(buf, 1, sizeof buf, trials_)) > 0;) put(buf, got);
  const std::string tail = run_yaml_tail(cfg, rec, failed_, rt_trials_, rt_held_);
  put(tail.data(), tail.size());
  ok = ok && std::fflush(out) == 0 && ::fsync(::fileno(out)) == 0;
  std::fclose(out);
  if (!ok) throw std::runtime_error("write failed: " + path + ": " + std::strerror(errno));
  std::fclose(trials_);
  trials_ = nullptr;
  fs::remove(fs::path(staging()) / ".run.yaml.trials");
  folder_.commit();
}

}  // namespace mrtb
