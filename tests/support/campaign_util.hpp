// Helpers shared by the campaign test programs (orchestrator/campaign/test, tests/campaign): a
// temporary folder, small campaign files over the study's scenarios, quiet options, the tables of an
// output folder, and `mrtb` processes started and waited for.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "mrtb/core/scratch_dir.hpp"
#include "mrtb/campaign/campaign.hpp"
#include "mrtb/campaign/execute.hpp"
#include "mrtb/campaign/journal.hpp"
#include "mrtb/robot/allocator.hpp"
#include "mrtb/sim/tables.hpp"
#include "support/test_util.hpp"

namespace mrtb::test {

inline std::string scen_file() {
  return std::string(MRTB_SOURCE_DIR) + "/configs/scenarios/known_visit_10target_300.csv";
}
inline std::string mrtb_bin() { return std::string(MRTB_BIN_DIR) + "/mrtb"; }

// A private folder (mkdtemp under $TMPDIR, else /tmp), removed with what it holds.
struct TempDir {
  ScratchDir dir{"mrtb-campaign-test", "test folder"};
  std::filesystem::path p{dir.path()};
  std::string operator/(const std::string& s) const { return (p / s).string(); }
};

inline std::string read(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}
inline void write(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}

// Up to three of the project's allocators (the study's ACBBA, PI, HIPC once they exist).
inline std::string alloc_list(int n = 3) {
  std::vector<std::string> names;
  for (auto& a : allocator_names())
    if (a != "nearest") names.push_back(a);
  if (names.empty()) names.push_back("nearest");
  std::string s = "[";
  for (int i = 0; i < n && i < int(names.size()); ++i) s += (i ? ", " : "") + names[size_t(i)];
  return s + "]";
}

inline std::string campaign_yaml(int trials, const std::string& extra_factors = "", const std::string& bls = "[1, 3]",
                                 const std::string& name = "test-small") {
  std::ostringstream y;
  y << "campaign: " << name << "\n"
    << "base:\n  mission: {grid_size: 19, robots: 4}\n  shell: {blocked_goal_rule: legacy}\n"
    << "  caps: {max_events: 20000, max_stagnant_events: 2000}\n  seed: {base: 0, mode: per_trial}\n"
    << "factors:\n"
    << "  scenario_sets:\n    - {name: t10, file: " << scen_file() << ", num_trials: " << trials << "}\n"
    << "  allocators: " << alloc_list() << "\n"
    << "  bundle_lengths: " << bls << "\n"
    << "  channels:\n    - {name: ideal, model: ideal}\n    - {name: bernoulli_0.25, model: bernoulli, p: 0.25}\n"
    << extra_factors << "retries: 2\ntransport: inproc\n";
  return y.str();
}

inline campaign::Campaign parse_text(const std::string& text, const std::string& name = "c.yaml") {
  return campaign::parse_campaign(YAML::Load(text), name, ".");
}

inline campaign::Options quiet(const std::string& out, int jobs = 2) {
  campaign::Options o;
  o.out_dir = out;
  o.jobs = jobs;
  o.progress = campaign::ProgressMode::None;
  o.transport = "inproc";
  return o;
}

inline std::map<std::string, std::string> tables_of(const std::string& dir) {
  std::map<std::string, std::string> m;
  for (auto* f : campaign::kTableFiles) m[f] = read((std::filesystem::path(dir) / f).string());
  return m;
}

inline pid_t spawn(const std::vector<std::string>& args, const std::string& log) {
  return test::spawn_logged(args, log, test::LogMode::Truncate);
}
inline int wait_exit(pid_t pid) {
  int st = 0;
  ::waitpid(pid, &st, 0);
  if (WIFEXITED(st)) return WEXITSTATUS(st);
  if (WIFSIGNALED(st)) return 128 + WTERMSIG(st);
  return -1;
}

// Waits (polling every 20 ms, for at most `timeout_s`) until the journal is larger than `min_size`
// bytes; false if `pid` exited first (then it is reaped).
inline bool wait_for_journal(pid_t pid, const std::string& journal, size_t min_size, double timeout_s = 300) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    std::error_code ec;
    if (std::filesystem::exists(journal, ec) && std::filesystem::file_size(journal, ec) > min_size) return true;
    int st;
    if (::waitpid(pid, &st, WNOHANG) == pid) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;  // not there yet, but the campaign is still running: go on with it
}

}  // namespace mrtb::test
