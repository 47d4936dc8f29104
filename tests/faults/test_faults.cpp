// Fault injection (ctest label `faults`): a campaign over DDS whose processes are killed with
// SIGKILL at random points: world processes, agent processes, and the `mrtb campaign` orchestrator itself
// (then resumed). Checks 0 runs lost (the tables equal the in-process campaign's byte for byte), 0 runs
// repeated (each run has exactly one "ok" record in the journal), 0 orphans (no testbed process of the
// test outlives its orchestrator, nor does its process zygote). Bounded: one small campaign, a few
// kills, deadlines everywhere.
// The random points come from MRTB_FAULT_SEED (printed; default: the time).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <sstream>
#include <thread>

#include "mrtb/core/scratch_dir.hpp"
#include "mrtb/campaign/campaign.hpp"
#include "mrtb/campaign/execute.hpp"
#include "mrtb/campaign/journal.hpp"

#include "support/test_util.hpp"

namespace fs = std::filesystem;
using namespace mrtb;
using namespace mrtb::campaign;
using Clock = std::chrono::steady_clock;

namespace {

std::string bin(const std::string& name) { return std::string(MRTB_BIN_DIR) + "/" + name; }

std::string read(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

// A private folder (mkdtemp under $TMPDIR, else /tmp), removed with what it holds.
struct TempDir {
  ScratchDir dir{"mrtb-faults", "test folder"};
  fs::path p{dir.path()};
  std::string operator/(const std::string& s) const { return (p / s).string(); }
};

pid_t spawn(const std::vector<std::string>& args, const std::string& log) {
  return test::spawn_logged(args, log, test::LogMode::Append);
}

// Exit status (128 + signal if signalled); -1 if still running after `limit` (then it is killed).
int wait_exit(pid_t pid, std::chrono::seconds limit) {
  const auto end = Clock::now() + limit;
  int st = 0;
  while (::waitpid(pid, &st, WNOHANG) == 0) {
    if (Clock::now() > end) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &st, 0);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (WIFEXITED(st)) return WEXITSTATUS(st);
  if (WIFSIGNALED(st)) return 128 + WTERMSIG(st);
  return -1;
}

// Live processes whose command line mentions `tag` (the test's folder), by program name.
std::multimap<std::string, pid_t> processes_of(const std::string& tag) {
  std::multimap<std::string, pid_t> out;
  std::error_code ec;
  for (auto& e : fs::directory_iterator("/proc", ec)) {
    const std::string n = e.path().filename().string();
    if (n.find_first_not_of("0123456789") != std::string::npos) continue;
    const pid_t pid = pid_t(std::stol(n));
    if (pid == ::getpid()) continue;
    std::string cmd = test::read_file_or_empty((e.path() / "cmdline").string());
    if (cmd.empty() || cmd.find(tag) == std::string::npos) continue;
    std::string argv0 = cmd.substr(0, cmd.find('\0'));
    out.emplace(fs::path(argv0).filename().string(), pid);
  }
  return out;
}

// Waits (up to 20 s) until no process of the test is left; returns those still there.
std::multimap<std::string, pid_t> orphans_after(const std::string& tag) {
  std::multimap<std::string, pid_t> left;
  for (int i = 0; i < 1000; ++i) {
    left = processes_of(tag);
    if (left.empty()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  for (auto& [name, pid] : left) ::kill(pid, SIGKILL);  // do not leave them to other tests
  return left;
}

// Waits (up to 20 s) until the process zygote of orchestrator `orch` (mrtb-zygote --parent ORCH) is
// gone; returns the pids still there.
std::vector<pid_t> zygotes_after(pid_t orch) {
  std::vector<pid_t> z;
  for (int i = 0; i < 1000; ++i) {
    z.clear();
    std::error_code ec;
    for (auto& e : fs::directory_iterator("/proc", ec)) {
      const std::string n = e.path().filename().string();
      if (n.find_first_not_of("0123456789") != std::string::npos) continue;
      std::string cmd = test::read_file_or_empty((e.path() / "cmdline").string());
      for (auto& c : cmd)
        if (c == '\0') c = ' ';
      if (cmd.find("mrtb-zygote --parent " + std::to_string(orch) + " ") != std::string::npos)
        z.push_back(pid_t(std::stol(n)));
    }
    if (z.empty()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  for (pid_t p : z) ::kill(p, SIGKILL);
  return z;
}

std::string campaign_yaml(const std::string& scen, int trials) {
  std::ostringstream y;
  y << "campaign: faults\n"
    << "base:\n  mission: {grid_size: 19, robots: 4}\n  shell: {blocked_goal_rule: legacy}\n"
    << "  caps: {max_events: 20000, max_stagnant_events: 2000}\n  seed: {base: 0, mode: per_trial}\n"
    << "  testbed: {wall_clock_limit_s: 30, teardown_grace_s: 1}\n"
    << "factors:\n  scenario_sets:\n    - {name: t10, file: " << scen << ", num_trials: " << trials << "}\n"
    << "  allocators: [hipc]\n  bundle_lengths: [3]\n"
    << "  channels:\n    - {name: ideal, model: ideal}\n    - {name: bernoulli_0.25, model: bernoulli, p: 0.25}\n"
    << "retries: 8\ntransport: dds\n";
  return y.str();
}

// The seed of the random points: MRTB_FAULT_SEED, or the time; printed so a failure can be replayed.
unsigned fault_seed() {
  unsigned seed = unsigned(std::chrono::system_clock::now().time_since_epoch().count());
  if (const char* s = std::getenv("MRTB_FAULT_SEED")) seed = unsigned(std::stoul(s));
  std::cout << "MRTB_FAULT_SEED=" << seed << "\n";
  return seed;
}

std::chrono::milliseconds uniform_ms(std::mt19937& rng, int lo, int hi) {
  return std::chrono::milliseconds(std::uniform_int_distribution<int>(lo, hi)(rng));
}

// The records in the campaign's journal so far (0 while it is missing or being written).
size_t journal_records(const std::string& journal) {
  try {
    return fs::exists(journal) ? read_journal(journal).records.size() : 0;
  } catch (...) {
    return 0;
  }
}

// The campaign under test and what the kills did to it.
struct FaultRun {
  const std::string tag;         // the test's folder: every process of the test names it
  std::vector<std::string> cmd;  // `mrtb campaign` over DDS, resuming what the journal holds
  std::string journal;
  std::string log;
  std::mt19937 rng;
  int killed_world = 0, killed_agent = 0, killed_orchestrator = 0;
  size_t records() const { return journal_records(journal); }
};

// Kills a random live process of program `kind` (waiting up to 10 s for one to exist) while
// `alive()` holds.
template <class Alive>
void kill_one(FaultRun& r, const std::string& kind, const Alive& alive) {
  for (int i = 0; i < 500 && alive(); ++i) {
    auto ps = processes_of(r.tag);
    auto [a, b] = ps.equal_range(kind);
    std::vector<pid_t> v;
    for (auto it = a; it != b; ++it) v.push_back(it->second);
    if (!v.empty()) {
      ::kill(v[std::uniform_int_distribution<size_t>(0, v.size() - 1)(r.rng)], SIGKILL);
      ++(kind == "mrtb-world" ? r.killed_world : r.killed_agent);
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

// One interrupted session of the campaign: with `kill_workers`, worlds and agents are killed at random
// points first; then the orchestrator, once it has recorded something new, after a random extra delay.
// Then no process of the test and no process zygote may be left.
void interrupted_session(FaultRun& r, int session, bool kill_workers) {
  const size_t before = r.records();
  pid_t pid = spawn(r.cmd, r.log);
  bool exited = false;
  auto alive = [&] {
    int st;
    if (!exited && ::waitpid(pid, &st, WNOHANG) == pid) exited = true;
    return !exited;
  };
  if (kill_workers) {
    for (int k = 0; k < 4 && alive(); ++k) {
      std::this_thread::sleep_for(uniform_ms(r.rng, 100, 600));
      kill_one(r, (k % 2 == 0) ? "mrtb-world" : "mrtb-agent", alive);
    }
  }
  for (int i = 0; i < 3000 && alive() && r.records() <= before; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::this_thread::sleep_for(uniform_ms(r.rng, 0, 400));
  if (alive()) {
    ::kill(pid, SIGKILL);
    EXPECT_EQ(wait_exit(pid, std::chrono::seconds(30)), 128 + SIGKILL);
    ++r.killed_orchestrator;
  }
  auto left = orphans_after(r.tag);
  EXPECT_TRUE(left.empty()) << left.size() << " orphan(s) after session " << session << ", e.g. "
                            << (left.empty() ? "" : left.begin()->first);
  EXPECT_TRUE(zygotes_after(pid).empty()) << "the process zygote outlived orchestrator " << pid;
}

// 0 repeated: each of the campaign's `runs` runs has exactly one "ok" record in the journal; failed
// attempts (the killed ones) name a reason.
void expect_each_run_ok_once(const std::string& journal, size_t runs) {
  JournalContents jc = read_journal(journal);
  EXPECT_TRUE(jc.damage.empty());
  std::map<size_t, int> ok;
  size_t failed_attempts = 0;
  for (auto& r : jc.records) {
    if (r.status == "ok")
      ++ok[r.index];
    else {
      ++failed_attempts;
      EXPECT_FALSE(r.error.empty()) << r.run_id;
    }
  }
  EXPECT_EQ(ok.size(), runs);
  for (auto& [i, n] : ok) EXPECT_EQ(n, 1) << "run " << i << " recorded ok " << n << " times";
  std::cout << failed_attempts << " failed attempt(s) recorded and retried\n";
}

}  // namespace

TEST(Faults, KillWorldAgentAndOrchestratorAtRandomPointsLosesRepeatsAndOrphansNothing) {
  for (auto* b : {"mrtb", "mrtb-world", "mrtb-agent"}) ASSERT_TRUE(fs::exists(bin(b))) << "build " << b << " first";
  const unsigned seed = fault_seed();
  TempDir d;
  const std::string scen = std::string(MRTB_SOURCE_DIR) + "/configs/scenarios/known_visit_10target_300.csv";
  {
    std::ofstream f(d / "c.yaml");
    // 200 runs: long enough that the world / agent kills of session 0 (up to ~3 s) end before the
    // campaign does, so the orchestrator is still there to be killed (with 40 runs a fast machine
    // finishes the whole campaign within them).
    f << campaign_yaml(scen, 100);
  }
  Campaign c = load_campaign(d / "c.yaml");
  ASSERT_EQ(c.size(), 200u);
  Options ref;
  ref.out_dir = d / "ref";
  ref.transport = "inproc";
  ref.jobs = 2;
  ref.progress = ProgressMode::None;
  run_campaign(c, ref);

  FaultRun r{d.p.string(),
             {bin("mrtb"), "campaign", d / "c.yaml", "--out", d / "out", "--transport", "dds", "--jobs", "2",
              "--progress", "lines"},
             d / "out/journal.mrtbj",
             d / "log.txt",
             std::mt19937(seed)};
  // Sessions 0-1: kill worlds and agents at random points, then the orchestrator itself.
  // Sessions 2-3: kill the orchestrator at a random point after it recorded something new.
  for (int session = 0; session < 4 && r.records() < c.size(); ++session) interrupted_session(r, session, session < 2);
  std::cout << "killed: " << r.killed_world << " world, " << r.killed_agent << " agent, " << r.killed_orchestrator
            << " orchestrator process(es); " << r.records() << " records before the final session\n";
  EXPECT_GE(r.killed_world, 1);
  EXPECT_GE(r.killed_agent, 1);
  EXPECT_GE(r.killed_orchestrator, 1);

  // The final session runs to the end.
  pid_t pid = spawn(r.cmd, r.log);
  ASSERT_EQ(wait_exit(pid, std::chrono::seconds(600)), 0) << read(r.log);  // generous: the machine may be loaded
  auto left = orphans_after(r.tag);
  EXPECT_TRUE(left.empty()) << left.size() << " orphan(s) at the end";
  EXPECT_TRUE(zygotes_after(pid).empty()) << "the process zygote outlived the final orchestrator";

  // 0 lost: every table equals the in-process campaign's.
  for (auto* f : kTableFiles) EXPECT_EQ(read(d / ("out/" + std::string(f))), read(d / ("ref/" + std::string(f)))) << f;
  expect_each_run_ok_once(r.journal, c.size());
}
