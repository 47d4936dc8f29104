// The process zygote (mrtb-zygote, mrtb/testbed/zygote.hpp): local testbed processes forked from it keep
// every supervision guarantee of fork+exec (the orchestrator's own children: exit status and rusage,
// own process group, CPU pinning; no orphans, including after kill -9 of an agent, of the zygote and
// of the orchestrator), outcomes equal in-process, and the fork+exec fallback works. Each test runs in
// a process of its own (gtest_discover_tests), so the zygote's per-process state starts fresh.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <future>
#include <sstream>
#include <thread>

#include "mrtb/core/errors.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/orchestrator/runner.hpp"
#include "mrtb/sim/tables.hpp"
#include "mrtb/testbed/domain_lease.hpp"
#include "mrtb/testbed/runner.hpp"
#include "mrtb/testbed/zygote.hpp"
#include "mrtb/world/outcome_io.hpp"

#include "support/dds_config.hpp"
#include "support/test_util.hpp"
#include "support/trial_util.hpp"

using namespace mrtb;
using test::scenarios_for;
using test::tables_text;
namespace fs = std::filesystem;

namespace {

std::string tmpdir(const std::string& name) { return test::scratch_dir("mrtb-zygote-it", name); }

RunConfig config(const std::string& dir, int robots, bool reuse, const std::string& channel = "{model: bernoulli, p: 0.25}") {
  return test::dds_test_config(dir, robots, "acbba", channel, reuse ? ", reuse_processes: true" : ", reuse_processes: false");
}

dds::DdsRunnerOptions opts() {
  dds::DdsRunnerOptions o;
  o.bin_dir = MRTB_BIN_DIR;
  return o;
}

// Also for /proc/PID/... of processes that may exit while they are read.
std::string read(const std::string& p) { return test::read_file_or_empty(p); }

// A /proc/PID/status field ("Threads", "Cpus_allowed_list"); "" if gone.
std::string status_field(pid_t pid, const std::string& key) {
  std::istringstream in(read("/proc/" + std::to_string(pid) + "/status"));
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key + ":", 0) == 0) {
      auto v = line.substr(key.size() + 1);
      return v.substr(v.find_first_not_of(" \t"));
    }
  return "";
}

// Fields 4 (ppid) and 5 (pgrp) of /proc/PID/stat.
std::pair<pid_t, pid_t> ppid_pgrp(pid_t pid) {
  const std::string s = read("/proc/" + std::to_string(pid) + "/stat");
  std::istringstream in(s.substr(s.rfind(')') + 2));
  std::string state;
  pid_t pp = 0, pg = 0;
  in >> state >> pp >> pg;
  return {pp, pg};
}

bool alive(pid_t pid) { return ::kill(pid, 0) == 0 && read("/proc/" + std::to_string(pid) + "/stat").find(") Z") == std::string::npos; }

// Runs `trials` of `cfg` and checks each against in-process; returns the last trial's process records.
std::vector<dds::ProcessRecord> run_equal(dds::DdsRunner& runner, const RunConfig& cfg, const std::string& d,
                                          std::vector<int> trials) {
  auto scs = load_selected_scenarios(cfg);
  std::vector<dds::ProcessRecord> procs;
  for (int t : trials) {
    TrialSpec spec = make_trial_spec(cfg, scs[size_t(t)]);
    TrialOutcome got = runner.run(cfg, spec, d + "/t" + std::to_string(t));
    EXPECT_NE(got.status, TrialStatus::Error) << got.error;
    EXPECT_EQ(tables_text(spec, run_trial_inproc(spec)), tables_text(spec, got)) << "trial " << t;
    procs = runner.last_stats().procs;
  }
  return procs;
}

}  // namespace

TEST(Zygote, FreshProcessesAreForkedByTheZygoteAndEqualInProcess) {
  ASSERT_TRUE(fs::exists(std::string(MRTB_BIN_DIR) + "/mrtb-zygote"));
  ::unsetenv("MRTB_ZYGOTE");
  std::string d = tmpdir("fresh");
  RunConfig cfg = config(d, 4, false);
  dds::DdsRunner runner(opts());
  auto procs = run_equal(runner, cfg, d, {0, 1});
  ASSERT_EQ(procs.size(), 5u);
  for (auto& p : procs) {
    EXPECT_EQ(p.launch, "zygote") << p.name;
    EXPECT_TRUE(p.exited && p.exit_code == 0) << p.name;  // wait4 on our own child: status and rusage
    EXPECT_GT(p.cpu_ms, 0.0) << p.name;
    EXPECT_GT(p.maxrss_kb, 0) << p.name;
  }
  EXPECT_NE(read(d + "/t1/processes.yaml").find("launch: zygote"), std::string::npos);
  // The zygote: alive, our child, single-threaded (never a Cyclone domain: that would start threads).
  const pid_t z = dds::zygote_pid();
  ASSERT_GT(z, 0);
  EXPECT_TRUE(alive(z));
  EXPECT_EQ(ppid_pgrp(z).first, ::getpid());
  EXPECT_EQ(status_field(z, "Threads"), "1");
  // Its command line (ps, mrtb dds-ps) is its own, not the padding kept for its children's lines.
  std::string zcmd = read("/proc/" + std::to_string(z) + "/cmdline");
  zcmd.erase(zcmd.find_last_not_of('\0') + 1);
  std::replace(zcmd.begin(), zcmd.end(), '\0', ' ');
  EXPECT_EQ(zcmd, std::string(MRTB_BIN_DIR) + "/mrtb-zygote --parent " + std::to_string(::getpid()));
  // It holds stdio and its socket only: no descriptor of a run (a domain lease it kept would block that
  // DDS domain id for the orchestrator's lifetime).
  std::vector<std::string> zfds;
  for (auto& e : fs::directory_iterator("/proc/" + std::to_string(z) + "/fd")) zfds.push_back(e.path().filename());
  std::sort(zfds.begin(), zfds.end());
  EXPECT_EQ(zfds, (std::vector<std::string>{"0", "1", "2", "3"}));
  EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(runner.last_stats().session_id)).empty());
}

// Session processes too; while they live: our children, each its own process group, pinned to the
// session's CPU, and visible to find_testbed_processes (the orphan checks) under their own names.
TEST(Zygote, SessionProcessesAreOurChildrenInTheirOwnGroupsPinnedAndListed) {
  ::unsetenv("MRTB_ZYGOTE");
  std::string d = tmpdir("session");
  RunConfig cfg = config(d, 3, true);
  dds::DdsRunner runner(opts());
  auto procs = run_equal(runner, cfg, d, {0, 1});
  ASSERT_EQ(procs.size(), 4u);
  const std::string sid = dds::run_id_hex(runner.session_id());
  auto listed = dds::find_testbed_processes(sid);
  ASSERT_EQ(listed.size(), 4u);
  int worlds = 0;
  for (auto& l : listed) worlds += l.find(" mrtb-world ") != std::string::npos;
  EXPECT_EQ(worlds, 1);
  for (auto& p : procs) {
    EXPECT_EQ(p.launch, "zygote") << p.name;
    auto [pp, pg] = ppid_pgrp(p.pid);
    EXPECT_EQ(pp, ::getpid()) << p.name;
    EXPECT_EQ(pg, p.pid) << p.name;
    if (runner.last_stats().cpu >= 0) {
      EXPECT_EQ(status_field(p.pid, "Cpus_allowed_list"), std::to_string(runner.last_stats().cpu)) << p.name;
    }
    EXPECT_NE(read("/proc/" + std::to_string(p.pid) + "/cmdline").find(sid), std::string::npos) << p.name;
    EXPECT_EQ(read("/proc/" + std::to_string(p.pid) + "/comm"), p.name == "world" ? "mrtb-world\n" : "mrtb-agent\n");
  }
  runner.end_session();
  EXPECT_TRUE(dds::find_testbed_processes(sid).empty());
}

// The lock files (paths ending ".lock") process `pid` holds open.
std::vector<std::string> lock_files_of(pid_t pid) {
  std::vector<std::string> out;
  std::error_code ec;
  for (auto& e : fs::directory_iterator("/proc/" + std::to_string(pid) + "/fd", ec)) {
    std::error_code e2;
    const std::string target = fs::read_symlink(e.path(), e2).string();
    if (!e2 && target.size() > 5 && target.compare(target.size() - 5, 5, ".lock") == 0) out.push_back(target);
  }
  return out;
}

// The run's domain lease goes to the run's own processes (a straggler of the run keeps the domain
// reserved), by either launch, and to nothing else: not the zygote, not an unrelated child started while
// the lease is held.
TEST(Zygote, TheDomainLeaseGoesToTheRunsProcessesOnly) {
  for (const char* z : {"on", "off"}) {
    ::setenv("MRTB_ZYGOTE", z, 1);
    std::string d = tmpdir(std::string("lease-") + z);
    RunConfig cfg = config(d, 2, true);
    dds::DdsRunner runner(opts());
    auto procs = run_equal(runner, cfg, d, {0});
    const std::vector<std::string> lease{dds::domain_lease_dir() + "/" + std::to_string(runner.last_stats().domain) +
                                         ".lock"};
    ASSERT_EQ(procs.size(), 3u);
    for (auto& p : procs) {
      EXPECT_EQ(p.launch, std::string(z) == "on" ? "zygote" : "exec") << p.name;
      EXPECT_EQ(lock_files_of(p.pid), lease) << "MRTB_ZYGOTE=" << z << ": " << p.name;
    }
    EXPECT_EQ(lock_files_of(::getpid()), lease);
    if (std::string(z) == "on") {
      ASSERT_GT(dds::zygote_pid(), 0);
      EXPECT_TRUE(lock_files_of(dds::zygote_pid()).empty());
    }
    const pid_t other = test::spawn_logged({"/bin/sleep", "30"}, d + "/sleep.log");
    ASSERT_GT(other, 0);
    std::vector<std::string> held;
    for (int i = 0; i < 3000; ++i) {  // until it runs sleep (the fork's copy of our descriptors is gone)
      if (read("/proc/" + std::to_string(other) + "/comm") == "sleep\n") break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    EXPECT_EQ(read("/proc/" + std::to_string(other) + "/comm"), "sleep\n");
    held = lock_files_of(other);
    ::kill(other, SIGKILL);
    ::waitpid(other, nullptr, 0);
    EXPECT_TRUE(held.empty()) << "an unrelated child holds " << held.front();
    runner.end_session();
  }
  ::unsetenv("MRTB_ZYGOTE");
}

// kill -9 of a zygote-forked agent mid-trial: the trial fails naming it, its signal is recorded.
TEST(Zygote, KilledAgentFailsTheTrialWithItsSignalRecorded) {
  ::unsetenv("MRTB_ZYGOTE");
  std::string d = tmpdir("kill-agent");
  RunConfig cfg = config(d, 2, false, "{model: ideal}");
  cfg.testbed.wall_clock_limit_s = 60;
  auto scs = load_selected_scenarios(cfg);
  auto o = opts();
  o.hang_agent = 0;  // keeps the trial going until the victim is found
  o.hang_at_event = 3;
  dds::DdsRunner runner(o);
  const std::string wd = d + "/w";
  auto fut = std::async(std::launch::async, [&] { return runner.run(cfg, make_trial_spec(cfg, scs[0]), wd); });
  pid_t victim = 0;
  for (int i = 0; i < 2000 && !victim; ++i) {
    for (auto& p : dds::find_testbed_processes(wd))
      if (p.find(" mrtb-agent ") != std::string::npos && p.find("--robot 1 ") != std::string::npos)
        victim = pid_t(std::stol(p));
    if (!victim) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_GT(victim, 0);
  ASSERT_EQ(::kill(victim, SIGKILL), 0);
  TrialOutcome out = fut.get();
  EXPECT_EQ(out.status, TrialStatus::Error);
  EXPECT_NE(out.error.find("agent 01 exited with signal 9"), std::string::npos) << out.error;
  const std::string py = read(wd + "/processes.yaml");
  EXPECT_NE(py.find("signal: 9"), std::string::npos) << py;
  EXPECT_NE(py.find("launch: zygote"), std::string::npos) << py;
  EXPECT_TRUE(dds::find_testbed_processes(wd).empty());
}

// kill -9 of the zygote: later processes are fork+exec'd, outcomes unchanged, the zygote reaped.
TEST(Zygote, KilledZygoteFallsBackToForkExec) {
  ::unsetenv("MRTB_ZYGOTE");
  std::string d = tmpdir("kill-zygote");
  RunConfig cfg = config(d, 2, false);
  dds::DdsRunner runner(opts());
  auto procs = run_equal(runner, cfg, d, {0});
  ASSERT_EQ(procs.at(0).launch, "zygote");
  const pid_t z = dds::zygote_pid();
  ASSERT_GT(z, 0);
  ASSERT_EQ(::kill(z, SIGKILL), 0);
  for (int i = 0; i < 3000 && alive(z); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  procs = run_equal(runner, cfg, d, {1, 2});
  for (auto& p : procs) EXPECT_EQ(p.launch, "exec") << p.name;
  EXPECT_TRUE(dds::zygote_failed());
  EXPECT_EQ(dds::zygote_pid(), -1);
  int st = 0;
  EXPECT_EQ(::waitpid(z, &st, WNOHANG), -1);  // reaped already (no zombie left)
  EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(runner.last_stats().session_id)).empty());
}

TEST(Zygote, OffMeansForkExecAndBadValuesAreRefused) {
  std::string d = tmpdir("off");
  RunConfig cfg = config(d, 2, false);
  ::setenv("MRTB_ZYGOTE", "off", 1);
  dds::DdsRunner runner(opts());
  auto procs = run_equal(runner, cfg, d, {0});
  for (auto& p : procs) EXPECT_EQ(p.launch, "exec") << p.name;
  EXPECT_EQ(dds::zygote_pid(), -1);
  ::setenv("MRTB_ZYGOTE", "maybe", 1);
  auto scs = load_selected_scenarios(cfg);
  EXPECT_THROW(runner.run(cfg, make_trial_spec(cfg, scs[0]), d + "/bad"), InputError);
  ::unsetenv("MRTB_ZYGOTE");
}

// kill -9 of the orchestrator (`mrtb run`, fresh processes): its processes and its zygote go with it.
TEST(Zygote, KilledOrchestratorLeavesNoProcessAndNoZygote) {
  ::unsetenv("MRTB_ZYGOTE");
  std::string d = tmpdir("kill-orch");
  const std::string scen = std::string(MRTB_SOURCE_DIR) + "/configs/scenarios/known_visit_10target_300.csv";
  std::ofstream(d + "/c.yaml") << "mission: {grid_size: 19, robots: 4, scenario_file: " << scen
                               << ", num_trials: 50}\nallocator: {name: acbba, bundle_length: 3}\n"
                               << "channel: {model: bernoulli, p: 0.25}\n"
                               << "testbed: {transport: dds, wall_clock_limit_s: 60, reuse_processes: false}\n";
  const pid_t orch = test::spawn_logged({std::string(MRTB_BIN_DIR) + "/mrtb", "run", d + "/c.yaml", "--out", d + "/out"},
                                        d + "/log.txt");
  ASSERT_GT(orch, 0);
  auto zygotes = [&] {
    std::vector<pid_t> z;
    std::error_code ec;
    for (auto& e : fs::directory_iterator("/proc", ec)) {
      const std::string n = e.path().filename().string();
      if (n.find_first_not_of("0123456789") != std::string::npos) continue;
      std::string cmd = read(e.path().string() + "/cmdline");
      for (auto& c : cmd)
        if (c == '\0') c = ' ';
      if (cmd.find("mrtb-zygote --parent " + std::to_string(orch) + " ") != std::string::npos)
        z.push_back(pid_t(std::stol(n)));
    }
    return z;
  };
  bool seen = false;
  for (int i = 0; i < 3000 && !seen; ++i) {
    seen = !dds::find_testbed_processes(d).empty() && !zygotes().empty();
    if (!seen) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(seen) << read(d + "/log.txt");
  ::kill(orch, SIGKILL);
  int st = 0;
  ::waitpid(orch, &st, 0);
  std::vector<std::string> left;
  std::vector<pid_t> zleft;
  for (int i = 0; i < 1000; ++i) {
    left = dds::find_testbed_processes(d);
    zleft = zygotes();
    if (left.empty() && zleft.empty()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_TRUE(left.empty()) << left.size() << " orphan(s), e.g. " << (left.empty() ? "" : left[0]);
  EXPECT_TRUE(zleft.empty()) << "zygote " << (zleft.empty() ? 0 : zleft[0]) << " outlived its orchestrator";
  for (auto& l : left) ::kill(pid_t(std::stol(l)), SIGKILL);
  for (auto z : zleft) ::kill(z, SIGKILL);
}
