// The DDS testbed's sessions (testbed.reuse_processes) against the in-process runner: logs, the end
// handshake, config switches, crashes and orphans; every shipped loss model; transport loss and its
// retry paths; the event log; `mrtb dds-ps`. Equivalence and failure handling are in
// test_integration_failure.cpp.
#include <gtest/gtest.h>

#include <pwd.h>
#include <signal.h>
#include <unistd.h>
#include <cctype>
#include <chrono>

#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <thread>
#include <tuple>

#include "mrtb/core/errors.hpp"
#include "mrtb/core/scenario.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/orchestrator/runner.hpp"
#include "mrtb/sim/tables.hpp"
#include "mrtb/testbed/runner.hpp"
#include "mrtb/world/outcome_io.hpp"

#include "integration_util.hpp"
#include "support/dds_config.hpp"
#include "support/test_util.hpp"
#include "support/trial_util.hpp"

using namespace mrtb;
using test::agent_pid;
using test::config;
using test::has_allocator;
using test::opts;
using test::read_all;
using test::scenarios_for;
using test::tables_text;
using test::tmpdir;
namespace fs = std::filesystem;

namespace {

// A DDS session (testbed.reuse_processes) whose processes ran trial 0 in DIR/w0; `sid` is their run id.
struct SessionAfterTrial0 {
  std::string d;
  RunConfig cfg;
  std::vector<Scenario> scs;
  dds::DdsRunner runner;
  std::string sid;
  SessionAfterTrial0(const std::string& name, int robots, const std::string& alloc, const std::string& channel)
      : d(tmpdir(name)), cfg(config(d, robots, alloc, channel)), scs(load_selected_scenarios(cfg)), runner(opts()) {
    TrialOutcome first = run(0, d + "/w0");
    EXPECT_EQ(first.status, TrialStatus::Completed) << first.error;
    sid = dds::run_id_hex(runner.session_id());
  }
  TrialOutcome run(size_t trial, const std::string& wd) {
    return runner.run(cfg, make_trial_spec(cfg, scs[trial]), wd);
  }
};

}  // namespace

// ---------------- sessions (testbed.reuse_processes) ----------------

// A session's process moves to a trial's folder when that trial begins, so what it writes between two
// trials goes to the previous trial's log; a campaign removes that folder once the trial succeeded. A
// process that dies between trials fails the next trial with a reason naming its log: the failed
// trial's folder has that log, with the lines it wrote since the previous trial.
TEST(DdsSession, AFailedTrialKeepsTheLogsItsReasonNames) {
  SessionAfterTrial0 s("keeplogs", 2, "acbba", "{model: ideal}");
  const std::string& d = s.d;
  const pid_t victim = agent_pid(s.sid, 1);
  ASSERT_GT(victim, 0);
  // Its last words between the trials (appended to the file it writes, as it would), then its folder
  // removed as a campaign removes a succeeded attempt's, then the process dies.
  std::ofstream(d + "/w0/agent_01.log", std::ios::app) << "the last words of agent_01\n";
  fs::remove_all(d + "/w0");
  ASSERT_EQ(::kill(victim, SIGKILL), 0);
  TrialOutcome out = s.run(1, d + "/w1");
  EXPECT_EQ(out.status, TrialStatus::Error);
  const size_t see = out.error.find("(see agent_01.log)");
  ASSERT_NE(see, std::string::npos) << out.error;
  const std::string log = read_all(d + "/w1/agent_01.log");
  EXPECT_NE(log.find("the last words of agent_01"), std::string::npos) << "w1/agent_01.log:\n" << log;
  EXPECT_TRUE(fs::exists(d + "/w1/world.log"));
  EXPECT_TRUE(dds::find_testbed_processes(s.sid).empty());
}

// The session's end on a loaded machine: an agent slow to answer QUIT (stopped for 0.2 s, as a busy
// CPU can hold it) delays the world's FIN; the agents whose BYE went out at once still wait for that
// FIN (no "no FIN"), and every agent exits on its own.
TEST(DdsSession, TheEndHandshakeWaitsForAnAgentSlowToSayBye) {
  SessionAfterTrial0 s("slowbye", 4, "acbba", "{model: ideal}");
  const std::string& d = s.d;
  const pid_t slow = agent_pid(s.sid, 3);
  ASSERT_GT(slow, 0);
  ASSERT_EQ(::kill(slow, SIGSTOP), 0);
  std::thread resume([slow] {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    ::kill(slow, SIGCONT);
  });
  s.runner.end_session();
  resume.join();
  const std::string world = read_all(d + "/w0/world.log");
  EXPECT_NE(world.find("session ends"), std::string::npos) << world;
  EXPECT_EQ(world.find("no BYE"), std::string::npos) << world;
  for (int r = 0; r < 4; ++r) {
    const std::string log = read_all(d + "/w0/" + dds::agent_process_name(r) + ".log");
    EXPECT_NE(log.find("quit: exit 0"), std::string::npos) << "agent " << r << " did not exit on its own:\n" << log;
    EXPECT_EQ(log.find("no FIN"), std::string::npos) << "agent " << r << ":\n" << log;
  }
  EXPECT_TRUE(dds::find_testbed_processes(s.sid).empty());
}

// Consecutive trials through one session give the in-process tables, across switches of allocator
// and channel too (a trial's settings travel in its description, read at every trial); a switch of
// what the processes are spawned with (the testbed section) starts a new session and leaves no
// process of the old one behind.
TEST(DdsSession, ConsecutiveTrialsAndConfigSwitchesEqualInproc) {
  dds::DdsRunner runner(opts());
  uint64_t sid = 0;
  int k = 0, in_session = 0;
  auto trials = [&](const RunConfig& cfg, const std::string& d, const std::string& what) {
    auto scs = load_selected_scenarios(cfg);
    for (int t : {0, 1, 2}) {
      SCOPED_TRACE(what + " trial " + std::to_string(t));
      TrialSpec spec = make_trial_spec(cfg, scs[size_t(t)]);
      TrialOutcome ref = run_trial_inproc(spec);
      const std::string w = d + "/trial_" + std::to_string(t);
      TrialOutcome got = runner.run(cfg, spec, w);
      ASSERT_NE(got.status, TrialStatus::Error) << got.error;
      std::string why;
      EXPECT_TRUE(dds::outcomes_equal(ref, got, &why)) << why;
      EXPECT_EQ(tables_text(spec, ref), tables_text(spec, got));
      const auto& st = runner.last_stats();
      EXPECT_EQ(st.session_trial, ++in_session);
      EXPECT_EQ(st.reused, in_session > 1);
      // No transport loss on loopback: copies never begin (a spurious retry's copy arrives after its original).
      EXPECT_EQ(st.copies_from_event, -1);
      if (in_session == 1) sid = st.session_id;
      EXPECT_EQ(st.session_id, sid);
      EXPECT_NE(st.run_id, sid);  // a fresh run id per trial
      EXPECT_EQ(dds::find_testbed_processes(dds::run_id_hex(sid)).size(), 5u);
      for (auto f : {"world.log", "agent_00.log", "agent_03.log", "processes.yaml", "outcome.yaml", "cyclonedds.xml"})
        EXPECT_TRUE(fs::exists(w + "/" + f)) << f;
      EXPECT_NE(read_all(w + "/world.log").find(dds::run_id_hex(st.run_id)), std::string::npos);
      EXPECT_NE(read_all(w + "/agent_03.log").find(dds::run_id_hex(st.run_id)), std::string::npos);
      EXPECT_NE(read_all(w + "/processes.yaml").find("state: alive"), std::string::npos);
    }
  };
  for (std::string alloc : {"acbba", "pi", "hipc"}) {
    if (!has_allocator(alloc)) continue;
    for (std::string channel : {"{model: ideal}", "{model: bernoulli, p: 0.25}"}) {
      std::string d = tmpdir("sess-" + alloc + std::to_string(k++));
      RunConfig cfg = config(d, 4, alloc, channel);
      ASSERT_TRUE(cfg.testbed.reuse_processes);  // the default
      trials(cfg, d, alloc + " " + channel);
    }
  }
  ASSERT_GT(in_session, 3) << "one session across the allocator and channel switches";
  const uint64_t first = sid;
  in_session = 0;
  const std::string d = tmpdir("sess-testbed");
  trials(test::dds_test_config(d, 4, "acbba", "{model: ideal}", ", realtime_scale: 2.0"), d, "another testbed section");
  EXPECT_NE(sid, first);
  EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(first)).empty());
  const uint64_t last = runner.session_id();
  EXPECT_EQ(last, sid);
  runner.end_session();
  EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(last)).empty());
}

// A crash in the middle of a session fails only that trial (reason recorded), tears the session down,
// and the next trial succeeds in a fresh session.
TEST(DdsSession, CrashMidSessionFailsOnlyThatTrial) {
  std::string d = tmpdir("sess-crash");
  RunConfig cfg = config(d, 3, "nearest", "{model: ideal}");
  auto scs = load_selected_scenarios(cfg);
  dds::DdsRunner runner(opts());
  auto ok_trial = [&](int t, const std::string& w) {
    TrialSpec spec = make_trial_spec(cfg, scs[size_t(t)]);
    TrialOutcome got = runner.run(cfg, spec, w);
    ASSERT_EQ(got.status, run_trial_inproc(spec).status) << got.error;
    EXPECT_EQ(tables_text(spec, run_trial_inproc(spec)), tables_text(spec, got));
  };
  ok_trial(1, d + "/a");
  ok_trial(2, d + "/b");
  const uint64_t sid = runner.session_id();
  ASSERT_NE(sid, 0u);
  runner.options().crash_agent = 1;
  runner.options().crash_at_event = 5;
  TrialSpec spec = make_trial_spec(cfg, scs[0]);
  TrialOutcome out = runner.run(cfg, spec, d + "/c");
  EXPECT_EQ(out.status, TrialStatus::Error);
  EXPECT_NE(out.error.find("agent 01 exited with signal 6"), std::string::npos) << out.error;
  EXPECT_EQ(runner.last_stats().session_trial, 3);
  EXPECT_FALSE(runner.has_session());
  EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(sid)).empty());
  const std::string py = read_all(d + "/c/processes.yaml");
  EXPECT_NE(py.find("signal: 6"), std::string::npos) << py;
  // Every other process ended: on its own, once the world had ended the trial over the dead agent, or
  // stopped by the orchestrator's teardown; which one depends on timing (a loaded machine gives the
  // former), so either is accepted, and each is recorded.
  std::size_t ended = 0;
  for (std::size_t at = py.find("  - name: "); at != std::string::npos;) {
    const std::size_t next = py.find("  - name: ", at + 1);
    const std::string entry = py.substr(at, next == std::string::npos ? std::string::npos : next - at);
    if (entry.find("name: agent_01") == std::string::npos) {
      EXPECT_TRUE(entry.find("exit_status: 0") != std::string::npos ||
                  entry.find("terminated_by_orchestrator: true") != std::string::npos)
          << entry;
      ++ended;
    }
    at = next;
  }
  EXPECT_EQ(ended, 3u) << py;  // the world and agents 00 and 02
  EXPECT_NE(read_all(d + "/c/agent_01.log").find("test hook: crash at event 5: aborting"), std::string::npos);
  // The hook reached the agent in its trial's description (not in the control protocol).
  EXPECT_NE(read_all(d + "/c/trial.yaml").find("test_hooks:\n  crash: {robot: 1, at_event: 5}"), std::string::npos)
      << read_all(d + "/c/trial.yaml");
  EXPECT_FALSE(tables_text(spec, out).empty());
  runner.options().crash_agent = -1;
  ok_trial(0, d + "/d");
  EXPECT_EQ(read_all(d + "/d/trial.yaml").find("test_hooks"), std::string::npos) << "written only when set";
  EXPECT_EQ(runner.last_stats().session_trial, 1);
  EXPECT_NE(runner.session_id(), sid);
}

// No process of a session outlives its runner; reuse_processes: false keeps the one-run-per-trial mode.
TEST(DdsSession, NoOrphansAfterTheRunnerIsDestroyed) {
  std::string d = tmpdir("sess-orphans");
  RunConfig cfg = config(d, 2, "acbba", "{model: bernoulli, p: 0.25}");
  auto scs = load_selected_scenarios(cfg);
  uint64_t sid = 0;
  {
    dds::DdsRunner runner(opts());
    for (int t : {0, 1})
      EXPECT_NE(runner.run(cfg, make_trial_spec(cfg, scs[size_t(t)]), d + "/w" + std::to_string(t)).status,
                TrialStatus::Error);
    sid = runner.session_id();
    EXPECT_EQ(dds::find_testbed_processes(dds::run_id_hex(sid)).size(), 3u);
  }
  EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(sid)).empty());
  RunConfig single = config(d, 2, "acbba", "{model: bernoulli, p: 0.25}", "");
  single.testbed.reuse_processes = false;
  dds::DdsRunner runner(opts());
  TrialSpec spec = make_trial_spec(single, scs[3]);
  TrialOutcome got = runner.run(single, spec, d + "/single");
  EXPECT_EQ(tables_text(spec, run_trial_inproc(spec)), tables_text(spec, got));
  EXPECT_FALSE(runner.has_session());
  EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(runner.last_stats().session_id)).empty());
}

TEST(DdsSession, ReuseProcessesIsParsedStrictly) {
  std::string d = tmpdir("sess-cfg");
  EXPECT_FALSE(config(d, 2, "acbba", "{model: ideal}", "").testbed.reuse_processes == false);
  std::string p = d + "/x.yaml";
  std::ofstream(p) << "mission: {grid_size: 19, robots: 2, scenario_file: " << scenarios_for(d, 2) << "}\n"
                   << "testbed: {reuse_processes: false}\n";
  RunConfig c = load_run_config(p);
  EXPECT_FALSE(c.testbed.reuse_processes);
  EXPECT_NE(dump_run_config(c).find("reuse_processes: false"), std::string::npos);
  std::ofstream(p) << "mission: {grid_size: 19, robots: 2, scenario_file: " << scenarios_for(d, 2) << "}\n"
                   << "testbed: {reuse_processes: maybe}\n";
  EXPECT_THROW(load_run_config(p), InputError);
}

// Every shipped loss model runs end to end from its YAML over DDS, with the in-process runner's outcome.
TEST(DdsLossModels, EveryShippedLossConfigRunsOverDdsLikeInproc) {
  const fs::path dir = fs::path(MRTB_SOURCE_DIR) / "configs/loss";
  int files = 0;
  dds::DdsRunner runner(opts());
  for (auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".yaml") continue;
    ++files;
    RunConfig cfg = load_run_config(e.path().string());
    auto scs = load_selected_scenarios(cfg);
    ASSERT_FALSE(scs.empty()) << e.path();
    TrialSpec spec = make_trial_spec(cfg, scs[0]);
    TrialOutcome ref = run_trial_inproc(spec);
    ASSERT_EQ(ref.status, TrialStatus::Completed) << e.path() << ": " << ref.error;
    std::string d = tmpdir("loss-" + e.path().stem().string());
    TrialOutcome got = runner.run(cfg, spec, d + "/w");
    ASSERT_EQ(got.status, TrialStatus::Completed) << e.path() << ": " << got.error;
    std::string why;
    EXPECT_TRUE(dds::outcomes_equal(ref, got, &why)) << e.path() << ": first difference: " << why;
    EXPECT_EQ(tables_text(spec, ref), tables_text(spec, got)) << e.path();
  }
  EXPECT_GE(files, 9);
  const uint64_t sid = runner.last_stats().session_id;
  runner.end_session();
  EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(sid)).empty());
}

// Trials 0 and 1 of `alloc` over DDS with Cyclone dropping `permille` of its own packets (10 % unless
// told; Internal/Test/XmitLossiness through testbed.cyclonedds_xml): each outcome must equal the
// in-process one, table for table; `check(trial, work dir, runner)` then asserts what the test is about.
void lossy_transport_trials(const std::string& name, const std::string& alloc,
                            const std::function<void(int, const std::string&, dds::DdsRunner&)>& check,
                            int permille = 100) {
  std::string d = tmpdir(name);
  RunConfig cfg = config(d, 4, alloc, "{model: bernoulli, p: 0.25}");
  cfg.testbed.cyclonedds_xml =
      "<Internal><Test><XmitLossiness>" + std::to_string(permille) + "</XmitLossiness></Test></Internal>";
  auto scs = load_selected_scenarios(cfg);
  dds::DdsRunner runner(opts());
  for (int t : {0, 1}) {
    TrialSpec spec = make_trial_spec(cfg, scs[size_t(t)]);
    const std::string wd = d + "/trial_" + std::to_string(t);
    TrialOutcome got = runner.run(cfg, spec, wd);
    ASSERT_NE(got.status, TrialStatus::Error) << "trial " << t << ": " << got.error;
    TrialOutcome ref = run_trial_inproc(spec);
    std::string why;
    EXPECT_TRUE(dds::outcomes_equal(ref, got, &why)) << "trial " << t << ": first difference: " << why;
    EXPECT_EQ(tables_text(spec, ref), tables_text(spec, got)) << "trial " << t;
    check(t, wd, runner);
  }
  runner.end_session();
}

// Reliable DDS retransmits what the transport lost, so the outcomes are the in-process ones; the
// processes' retransmissions show in processes.yaml.
TEST(DdsTransportLoss, LossyTransportGivesInprocOutcomes) {
  long rexmit = 0;
  lossy_transport_trials("xmitloss", "acbba", [&](int, const std::string& wd, dds::DdsRunner& runner) {
    EXPECT_NE(read_all(wd + "/cyclonedds.xml").find("<XmitLossiness>100</XmitLossiness>"), std::string::npos);
    for (auto& p : runner.last_stats().procs) {
      EXPECT_GE(p.rexmit_bytes, 0) << p.name << " reported no transport statistics";
      rexmit += std::max(0L, p.rexmit_bytes);
    }
    const std::string procs = read_all(wd + "/processes.yaml");
    for (const char* k : {"rexmit_bytes:", "blocked_writes:", "blocked_write_max_ms:"})
      EXPECT_NE(procs.find(k), std::string::npos) << k;
  });
  EXPECT_GT(rexmit, 0) << "10 % of the packets were lost: something must have been retransmitted";
}

// The count of served nudges in an agent's per-trial log ("stop: ..., N nudges"); -1 without one.
long nudges_served(const std::string& log) {
  const std::string text = read_all(log);
  const size_t stop = text.rfind("stop: ");
  if (stop == std::string::npos) return -1;
  const size_t end = text.find(" nudges", stop);
  if (end == std::string::npos) return -1;
  size_t b = end;
  while (b > stop && std::isdigit(static_cast<unsigned char>(text[b - 1]))) --b;
  return b == end ? -1 : std::stol(text.substr(b, end - b));
}

// Transport loss is recovered by retry rounds (World::retry), not by waiting for periodic heartbeats:
// at 10 % loss every trial has overdue reports (a lost WAKE or report is recovered by nothing else
// within the 0.5-3 ms before the first round), so the world retries, the agents serve its nudges, and
// the outcomes are still the in-process ones, byte for byte.
TEST(DdsTransportLoss, OverdueReportsAreNudgedAndOutcomesStayInproc) {
  ASSERT_TRUE(has_allocator("hipc"));
  lossy_transport_trials("nudge", "hipc", [](int t, const std::string& wd, dds::DdsRunner& runner) {
    EXPECT_GT(runner.last_stats().retries, 0) << "trial " << t << ": no overdue report was retried";
    EXPECT_NE(read_all(wd + "/timing.yaml").find("retries: "), std::string::npos);
    long served = 0;
    for (int r = 0; r < 4; ++r) {
      const long n = nudges_served(wd + "/" + dds::agent_process_name(r) + ".log");
      EXPECT_GE(n, 0) << "trial " << t << ": agent " << r << " logged no nudge count";
      served += std::max(0L, n);
    }
    EXPECT_GT(served, 0) << "trial " << t << ": no agent served a nudge";
  });
}

// At 30 % loss the retry paths carry the recovery: the world re-sends overdue commands, the agents
// serve its nudges by re-sending reports and data samples as best-effort copies, and every receiver
// drops the second copy of each (the reliable original or the copy, whichever came later), so
// duplicates show up and the outcomes are still the in-process ones, table for table.
TEST(DdsTransportLoss, RetryCopiesAreDeduplicatedAndOutcomesStayInproc) {
  ASSERT_TRUE(has_allocator("hipc"));
  lossy_transport_trials(
      "retry30", "hipc",
      [](int t, const std::string& wd, dds::DdsRunner& runner) {
        const auto& st = runner.last_stats();
        EXPECT_GT(st.retries, 0) << "trial " << t << ": no retry round at 30 % loss";
        EXPECT_GT(st.agent_retries_served, 0) << "trial " << t << ": no agent served a retry request";
        EXPECT_GT(st.duplicate_reports + st.agent_duplicates, 0)
            << "trial " << t << ": no second copy was dropped (the retry copies never arrived?)";
        const std::string timing = read_all(wd + "/timing.yaml");
        for (const char* k : {"retries: ", "duplicate_reports: ", "agent_retries_served: ", "agent_duplicates: "})
          EXPECT_NE(timing.find(k), std::string::npos) << k;
      },
      300);
}

// Once reports come only through their retry copies (their reliable originals lost), the world turns
// on copies for the session: every command, report and data sample also goes out at once on the
// retry paths. At 30 % loss that happens within the first trial, and the next trial of the session
// has copies from its start; outcomes stay the in-process ones.
TEST(DdsTransportLoss, CopiesBeginWhenLossIsSeenAndStayForTheSession) {
  ASSERT_TRUE(has_allocator("acbba"));
  lossy_transport_trials(
      "copies30", "acbba",
      [](int t, const std::string& wd, dds::DdsRunner& runner) {
        const auto& st = runner.last_stats();
        if (t == 0) {
          EXPECT_GE(st.copies_from_event, 0) << "copies never began at 30 % loss";
        } else {
          EXPECT_EQ(st.copies_from_event, 0) << "copies did not stay on for the session's next trial";
        }
        EXPECT_GT(st.agent_duplicates, 0) << "trial " << t << ": no copy was dropped as a second copy";
        EXPECT_NE(read_all(wd + "/timing.yaml").find("copies_from_event: "), std::string::npos);
      },
      300);
}

// The session's end is a handshake (World::quit_agents: QUIT, every BYE with retry rounds, FIN): a lost
// QUIT does not leave its agent to the orchestrator's grace period and SIGTERM. Four sessions at 30 %
// transport loss (enough that a QUIT and its copy are both lost for some agent in some session) and one
// loss-free: every agent exits on its own ("quit: exit 0" in its last trial's log); loss-free, at FIN.
TEST(DdsTransportLoss, SessionEndIsAHandshakeThatSurvivesLoss) {
  for (int permille : {300, 300, 300, 300, 0}) {
    std::string d = tmpdir("bye" + std::to_string(permille));
    RunConfig cfg = config(d, 4, "acbba", "{model: bernoulli, p: 0.25}");
    if (permille > 0)
      cfg.testbed.cyclonedds_xml =
          "<Internal><Test><XmitLossiness>" + std::to_string(permille) + "</XmitLossiness></Test></Internal>";
    auto scs = load_selected_scenarios(cfg);
    dds::DdsRunner runner(opts());
    TrialSpec spec = make_trial_spec(cfg, scs[0]);
    const std::string wd = d + "/trial_0";
    TrialOutcome got = runner.run(cfg, spec, wd);
    ASSERT_NE(got.status, TrialStatus::Error) << got.error;
    runner.end_session();
    EXPECT_NE(read_all(wd + "/world.log").find("session ends"), std::string::npos);
    EXPECT_EQ(read_all(wd + "/world.log").find("no BYE"), std::string::npos) << read_all(wd + "/world.log");
    for (int r = 0; r < 4; ++r) {
      const std::string log = read_all(wd + "/" + dds::agent_process_name(r) + ".log");
      EXPECT_NE(log.find("quit: exit 0"), std::string::npos)
          << "loss " << permille << " per mille, agent " << r << " did not exit on its own:\n"
          << log;
      if (permille == 0) {
        EXPECT_EQ(log.find("no FIN"), std::string::npos) << log;
      }
    }
  }
}

// One trial in-process (DIR/inproc) and over DDS (DIR/dds), the event log on: they must end alike, with
// byte-identical tables and event logs. `runs` gets both outcomes and the in-process log.
namespace {
struct BothRuns {
  TrialOutcome ref, got;
  std::string events;
};
void run_both(InprocRunner& inproc, dds::DdsRunner& runner, const RunConfig& cfg, const TrialSpec& spec,
              const std::string& d, const std::string& what, BothRuns& runs) {
  runs.ref = inproc.run(cfg, spec, d + "/inproc");
  runs.got = runner.run(cfg, spec, d + "/dds");
  ASSERT_EQ(runs.got.status, runs.ref.status) << what << ": " << runs.got.error;
  EXPECT_EQ(tables_text(spec, runs.ref), tables_text(spec, runs.got)) << what;
  runs.events = read_all(d + "/inproc/events.csv");
  const std::string b = read_all(d + "/dds/events.csv");
  EXPECT_TRUE(runs.events == b) << what << ": the DDS event log differs from the in-process one ("
                                << runs.events.size() << " vs " << b.size() << " bytes)";
}
}  // namespace

// The event log (docs/observing.md): the DDS world in virtual time writes the same log, byte for byte,
// as the in-process runner for the same trial (every shipped loss model, and a blackout), and
// recording it changes no outcome.
TEST(DdsEventLog, EqualsTheInprocLogByteForByte) {
  const fs::path dir = fs::path(MRTB_SOURCE_DIR) / "configs/loss";
  std::vector<std::pair<std::string, RunConfig>> cfgs;
  for (auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".yaml")
      cfgs.emplace_back(e.path().stem().string(), load_run_config(e.path().string()));
  {
    std::string d = tmpdir("evlog-blackout");
    cfgs.emplace_back("blackout", config(d, 4, "acbba",
                                         "{model: schedule, base: {model: bernoulli, p: 0.1}, events: [{at: 5.0, "
                                         "action: blackout, robot: 1, until: 30.0}]}"));
  }
  dds::DdsRunner runner(opts());
  InprocRunner inproc;
  for (auto& [name, cfg] : cfgs) {
    cfg.event_log = EventLogMode::On;
    auto scs = load_selected_scenarios(cfg);
    TrialSpec spec = make_trial_spec(cfg, scs[0]);
    BothRuns runs;
    ASSERT_NO_FATAL_FAILURE(run_both(inproc, runner, cfg, spec, tmpdir("evlog-" + name), name, runs));
    EXPECT_EQ(tables_text(spec, run_trial_inproc(spec)), tables_text(spec, runs.got)) << name;
    EXPECT_GT(runs.events.size(), 1000u) << name;
  }
  const uint64_t sid = runner.last_stats().session_id;
  runner.end_session();
  EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(sid)).empty());
}

// Collisions in virtual time over DDS: the DDS world runs the engine's occupancy rule (CollisionWatch)
// on the moves the agents report, as the in-process runner does on its shells' moves. Trials 83-85 of
// configs/loss/ideal.yaml (84: robot 01 enters (12, 5) while robot 00 is there) and 19-21 of
// bernoulli.yaml (20 collides): the count, the tables and the event log with its C record are the
// in-process runner's, byte for byte.
TEST(DdsEventLog, VirtualTimeCollisionsEqualTheInprocOnesWithTheirRecord) {
  const fs::path dir = fs::path(MRTB_SOURCE_DIR) / "configs/loss";
  dds::DdsRunner runner(opts());
  InprocRunner inproc;
  long seen = 0;
  for (auto [name, first, colliding] : {std::tuple{"ideal", 83, 84}, std::tuple{"bernoulli", 19, 20}}) {
    RunConfig cfg = load_run_config((dir / (std::string(name) + ".yaml")).string());
    cfg.event_log = EventLogMode::On;
    cfg.mission.first_trial = first;
    cfg.mission.num_trials = 3;
    for (const Scenario& sc : load_selected_scenarios(cfg)) {
      const std::string what = std::string(name) + " trial " + std::to_string(sc.trial_id);
      TrialSpec spec = make_trial_spec(cfg, sc);
      BothRuns runs;
      ASSERT_NO_FATAL_FAILURE(run_both(inproc, runner, cfg, spec,
                                       tmpdir("coll-" + std::string(name) + "-" + std::to_string(sc.trial_id)), what,
                                       runs));
      EXPECT_EQ(runs.got.collisions, runs.ref.collisions) << what;
      EXPECT_EQ(runs.ref.collisions, sc.trial_id == colliding ? 1 : 0) << what;
      const std::string& a = runs.events;
      long records = 0;
      for (size_t at = a.find("\nC,"); at != std::string::npos; at = a.find("\nC,", at + 1)) ++records;
      EXPECT_EQ(records, runs.ref.collisions) << what;
      seen += runs.got.collisions;
    }
  }
  EXPECT_EQ(seen, 2);
  const uint64_t sid = runner.last_stats().session_id;
  runner.end_session();
  EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(sid)).empty());
}

// The loops on either thread (docs/testbed.md "Dispatch"): the world's event loop and the agents'
// command loops on Cyclone's receive thread (the default), only the world's (MRTB_DDS_DISPATCH=world),
// or both on their main threads (=waitset) give the in-process runner's tables and event log, byte for
// byte, on trials with a collision and a backoff (a DRAW mid-step: the agent's step suspended in its
// fiber until the reply) and Bernoulli loss; the world's and the agents' logs say which loop ran.
TEST(DdsDispatch, EveryPlaceOfTheLoopsEqualsTheInprocRunner) {
  const fs::path dir = fs::path(MRTB_SOURCE_DIR) / "configs/loss";
  for (const std::string mode : {"receive", "world", "waitset"}) {
    ::setenv("MRTB_DDS_DISPATCH", mode.c_str(), 1);  // read by the processes the session spawns
    RunConfig cfg = load_run_config((dir / "bernoulli.yaml").string());
    cfg.event_log = EventLogMode::On;
    cfg.mission.first_trial = 19;
    cfg.mission.num_trials = 3;
    dds::DdsRunner runner(opts());
    InprocRunner inproc;
    long collisions = 0, backoffs = 0;
    for (const Scenario& sc : load_selected_scenarios(cfg)) {
      const std::string what = mode + " trial " + std::to_string(sc.trial_id);
      TrialSpec spec = make_trial_spec(cfg, sc);
      const std::string d = tmpdir("dispatch-" + mode + "-" + std::to_string(sc.trial_id));
      BothRuns runs;
      ASSERT_NO_FATAL_FAILURE(run_both(inproc, runner, cfg, spec, d, what, runs));
      const std::string log = read_all(d + "/dds/world.log");
      const std::string says = std::string("event loop on the ") + (mode == "waitset" ? "main" : "receive");
      EXPECT_NE(log.find(says), std::string::npos) << what << ":\n" << log;
      for (int r = 0; r < spec.robots; ++r) {
        const std::string a = read_all(d + "/dds/" + dds::agent_process_name(r) + ".log");
        const std::string loop =
            mode == "receive" ? "command loop in a fiber on the receive thread" : "command loop on the main thread";
        EXPECT_NE(a.find(loop), std::string::npos) << what << " agent " << r << ":\n" << a;
      }
      collisions += runs.got.collisions;
      const std::string events = read_all(d + "/dds/events.csv");
      for (size_t at = events.find("blocked_goal_backoff"); at != std::string::npos;
           at = events.find("blocked_goal_backoff", at + 1))
        ++backoffs;
    }
    EXPECT_EQ(collisions, 1) << mode;
    EXPECT_GT(backoffs, 0) << mode << ": no backoff (a DRAW mid-step) in these trials";
    const uint64_t sid = runner.last_stats().session_id;
    runner.end_session();
    EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(sid)).empty());
  }
  ::unsetenv("MRTB_DDS_DISPATCH");
}

// `mrtb dds-ps` names each live testbed process's parent and owner, and by default lists only this
// user's: a session's world and agents, kept alive between trials, are this test's own children.
TEST(DdsPs, ListsParentAndOwnerOfASessionsProcesses) {
  const std::string d = tmpdir("dds-ps");
  RunConfig cfg = config(d, 2, "hipc", "{model: ideal}");
  ASSERT_TRUE(cfg.testbed.reuse_processes);
  auto scs = load_selected_scenarios(cfg);
  dds::DdsRunner runner(opts());
  TrialOutcome got = runner.run(cfg, make_trial_spec(cfg, scs[0]), d + "/trial_0");
  ASSERT_NE(got.status, TrialStatus::Error) << got.error;
  const std::string rid = dds::run_id_hex(runner.last_stats().session_id);
  auto ps = [&](const std::string& extra) {
    std::string out;
    FILE* p = ::popen((test::mrtb_tool() + " dds-ps --run-id " + rid + extra + " 2>&1").c_str(), "r");
    char b[4096];
    for (size_t n; p && (n = std::fread(b, 1, sizeof b, p)) > 0;) out.append(b, n);
    if (p) ::pclose(p);
    return out;
  };
  const std::string me = std::to_string(::getpid());
  const passwd* pw = ::getpwuid(::getuid());
  ASSERT_NE(pw, nullptr);
  for (const std::string extra : {"", " --all-users"}) {
    const std::string out = ps(extra);
    EXPECT_EQ(out.rfind("PID PPID USER PROGRAM ARGS\n", 0), 0u) << out;
    std::istringstream lines(out.substr(out.find('\n') + 1));
    int world = 0, agents = 0;
    for (std::string l; std::getline(lines, l);) {
      std::istringstream f(l);
      std::string pid, ppid, user, prog;
      f >> pid >> ppid >> user >> prog;
      EXPECT_EQ(ppid, me) << l;
      EXPECT_EQ(user, pw->pw_name) << l;
      world += prog == "mrtb-world";
      agents += prog == "mrtb-agent";
    }
    EXPECT_EQ(world, 1) << out;
    EXPECT_EQ(agents, 2) << out;
  }
  runner.end_session();
  const std::string after = ps("");
  EXPECT_EQ(after, "PID PPID USER PROGRAM ARGS\n") << "the session's processes are gone";
}
