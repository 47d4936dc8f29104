// The DDS testbed against the in-process runner: identical tables for the same config and seed, and
// its failure handling: a crashed, hung or stopped agent fails the run with a reason, leaving no
// process behind; a foreign participant or a machine standing still fails no trial. Sessions, loss
// and the event log are in test_integration_session.cpp.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <chrono>

#include <filesystem>
#include <fstream>
#include <future>
#include <sstream>
#include <thread>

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
using test::tables_text;
using test::tmpdir;
namespace fs = std::filesystem;

namespace {

void expect_equivalent(int robots, const std::string& alloc, const std::string& channel, std::vector<int> trials) {
  ASSERT_TRUE(has_allocator(alloc)) << alloc << " not in this build";
  std::string d = tmpdir(alloc + std::to_string(robots) + (channel.find("bern") != std::string::npos ? "b" : "i"));
  RunConfig cfg = config(d, robots, alloc, channel);
  auto scs = load_selected_scenarios(cfg);
  dds::DdsRunner runner(opts());
  for (int t : trials) {
    TrialSpec spec = make_trial_spec(cfg, scs[size_t(t)]);
    TrialOutcome ref = run_trial_inproc(spec);
    TrialOutcome got = runner.run(cfg, spec, d + "/trial_" + std::to_string(t));
    ASSERT_NE(got.status, TrialStatus::Error) << "trial " << t << ": " << got.error;
    std::string why;
    EXPECT_TRUE(dds::outcomes_equal(ref, got, &why)) << alloc << " trial " << t << ": first difference: " << why;
    EXPECT_EQ(tables_text(spec, ref), tables_text(spec, got)) << alloc << " trial " << t;
    for (auto f : {"world.log", "agent_00.log", "processes.yaml", "outcome.yaml", "cyclonedds.xml"})
      EXPECT_TRUE(fs::exists(d + "/trial_" + std::to_string(t) + "/" + f)) << f;
  }
  // The processes (of the session, or of the last trial without reuse) are gone once the runner ends.
  const uint64_t sid = runner.last_stats().session_id;
  ASSERT_NE(sid, 0u);
  runner.end_session();
  EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(sid)).empty());
}

}  // namespace

TEST(DdsEquivalence, AcbbaIdeal) { expect_equivalent(4, "acbba", "{model: ideal}", {0, 1}); }
TEST(DdsEquivalence, AcbbaBernoulli) { expect_equivalent(4, "acbba", "{model: bernoulli, p: 0.25}", {0, 2}); }
TEST(DdsEquivalence, PiIdeal) { expect_equivalent(4, "pi", "{model: ideal}", {0}); }
TEST(DdsEquivalence, PiBernoulli) { expect_equivalent(4, "pi", "{model: bernoulli, p: 0.25}", {1, 3}); }
TEST(DdsEquivalence, HipcIdeal) { expect_equivalent(4, "hipc", "{model: ideal}", {0}); }
TEST(DdsEquivalence, HipcBernoulli) { expect_equivalent(4, "hipc", "{model: bernoulli, p: 0.25}", {2, 4}); }
TEST(DdsEquivalence, ChannelTraceTravels) {
  expect_equivalent(4, "acbba", "{model: bernoulli, p: 0.25, trace: true}", {7});
}
TEST(DdsEquivalence, TwoAndThreeRobots) {
  expect_equivalent(2, "acbba", "{model: bernoulli, p: 0.25}", {5});
  expect_equivalent(3, "hipc", "{model: bernoulli, p: 0.25}", {6});
}

TEST(DdsFailure, CrashedAgentFailsTheRunWithoutOrphans) {
  std::string d = tmpdir("crash");
  RunConfig cfg = config(d, 3, "nearest", "{model: ideal}");
  auto scs = load_selected_scenarios(cfg);
  auto o = opts();
  o.crash_agent = 1;
  o.crash_at_event = 5;
  dds::DdsRunner runner(o);
  TrialSpec spec = make_trial_spec(cfg, scs[0]);
  TrialOutcome out = runner.run(cfg, spec, d + "/w");
  EXPECT_EQ(out.status, TrialStatus::Error);
  EXPECT_NE(out.error.find("agent 01 exited with signal 6"), std::string::npos) << out.error;
  ASSERT_TRUE(out.truth.has_value());
  // What happened up to the crash is the world's record, as after a fault the world notices itself (a
  // stopped or hung agent): the events it served before agent 01 died, not an empty trial.
  EXPECT_NE(out.error.find("(the world: agent 01 (process agent_01) is silent"), std::string::npos) << out.error;
  EXPECT_GE(out.events, 4) << out.error;  // agent 01 aborts as event 5 comes
  EXPECT_GT(out.clock, 0.0) << out.error;
  EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(runner.last_stats().session_id)).empty());
  std::ifstream f(d + "/w/processes.yaml");
  std::stringstream ss;
  ss << f.rdbuf();
  EXPECT_NE(ss.str().find("name: agent_01"), std::string::npos);
  EXPECT_NE(ss.str().find("signal: 6"), std::string::npos);
  // the tables can still be written for a failed trial
  EXPECT_FALSE(tables_text(spec, out).empty());
}

// A hung agent (its main thread stops; its DDS threads still run) is noticed by the world's per-event
// progress timeout, well before the wall-clock limit, and named.
TEST(DdsFailure, HungAgentIsNoticedByTheProgressTimeoutAndNamed) {
  std::string d = tmpdir("hang");
  RunConfig cfg = config(d, 2, "nearest", "{model: ideal}");
  cfg.testbed.wall_clock_limit_s = 120;
  cfg.testbed.teardown_grace_s = 0.3;
  auto scs = load_selected_scenarios(cfg);
  auto o = opts();
  o.hang_agent = 0;
  o.hang_at_event = 3;
  dds::DdsRunner runner(o);
  TrialOutcome out = runner.run(cfg, make_trial_spec(cfg, scs[0]), d + "/w");
  EXPECT_EQ(out.status, TrialStatus::Error);
  EXPECT_NE(out.error.find("agent 00 (process agent_00) is silent: no report for event 3"), std::string::npos)
      << out.error;
  std::cout << "hung agent noticed after " << runner.last_stats().total_ms << " ms: " << out.error << "\n";
  EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(runner.last_stats().session_id)).empty());
}

// The wall-clock limit still ends a trial that takes too long (here shorter than the progress timeout).
TEST(DdsFailure, HungAgentHitsTheWallClockLimitWithoutOrphans) {
  std::string d = tmpdir("hang-wall");
  RunConfig cfg = config(d, 2, "nearest", "{model: ideal}");
  cfg.testbed.wall_clock_limit_s = 1;
  cfg.testbed.teardown_grace_s = 0.3;
  auto scs = load_selected_scenarios(cfg);
  auto o = opts();
  o.hang_agent = 0;
  o.hang_at_event = 3;
  dds::DdsRunner runner(o);
  TrialOutcome out = runner.run(cfg, make_trial_spec(cfg, scs[0]), d + "/w");
  EXPECT_EQ(out.status, TrialStatus::Error);
  EXPECT_EQ(out.error, "wall-clock limit 1 s reached");
  EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(runner.last_stats().session_id)).empty());
}

// SIGSTOP of one agent of a session (every thread stopped: no reports, no DDS liveliness): the next
// trial fails within seconds, not at the wall-clock limit, with a reason naming the agent; no orphans.
TEST(DdsFailure, StoppedAgentFailsTheTrialWithinSecondsNamingIt) {
  std::string d = tmpdir("sigstop");
  RunConfig cfg = config(d, 3, "nearest", "{model: ideal}");
  cfg.testbed.wall_clock_limit_s = 120;
  cfg.testbed.teardown_grace_s = 0.5;
  ASSERT_TRUE(cfg.testbed.reuse_processes);
  auto scs = load_selected_scenarios(cfg);
  dds::DdsRunner runner(opts());
  TrialOutcome first = runner.run(cfg, make_trial_spec(cfg, scs[0]), d + "/w0");
  ASSERT_EQ(first.status, TrialStatus::Completed) << first.error;
  const std::string sid = dds::run_id_hex(runner.session_id());
  const pid_t victim = agent_pid(sid, 1);
  ASSERT_GT(victim, 0) << "agent_01 of session " << sid << " not found";
  ASSERT_EQ(::kill(victim, SIGSTOP), 0);
  const auto t0 = std::chrono::steady_clock::now();
  TrialOutcome out = runner.run(cfg, make_trial_spec(cfg, scs[1]), d + "/w1");
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ::kill(victim, SIGCONT);  // harmless if it is gone (it should be)
  EXPECT_EQ(out.status, TrialStatus::Error);
  EXPECT_NE(out.error.find("agent 01 (process agent_01) is silent"), std::string::npos) << out.error;
  EXPECT_LT(secs, 60.0) << out.error;  // generous: detection takes about 2 s, the wall-clock limit is 120 s
  std::cout << "stopped agent noticed after " << secs << " s: " << out.error << "\n";
  EXPECT_TRUE(dds::find_testbed_processes(sid).empty());
}

namespace {
// A participant that is not the testbed's, on a running session's domain with the session's Cyclone
// file (so with its discovery tag): it creates a reliable writer on mrtb_report, waits until the world's
// report reader has matched it, and leaves, in an orderly way (`vanish` false: writer and participant
// deleted) or by exiting at once (`vanish`: the world's Cyclone sees its lease expire). Exit status 0
// once the world's reader matched it.
pid_t foreign_report_writer(const std::string& xml, int domain, uint64_t session, bool vanish) {
  const pid_t pid = ::fork();
  if (pid != 0) return pid;
  ::setenv("CYCLONEDDS_URI", ("file://" + xml).c_str(), 1);
  const dds_entity_t pp = dds_create_participant(dds_domainid_t(domain), nullptr, nullptr);
  if (pp < 0) ::_exit(2);
  const dds_entity_t tp = dds_create_topic(pp, &mrtb_dds_Report_desc, dds::kReportTopic, nullptr, nullptr);
  dds_qos_t* q = dds::control_qos("not-an-agent");
  const dds_entity_t w = dds_create_writer(pp, tp, q, nullptr);
  dds_delete_qos(q);
  const std::string world = dds::endpoint_tag(session, "world");
  bool matched = false;
  for (int i = 0; i < 3000 && !matched; ++i) {
    matched = w > 0 && dds::matched_tags_of_writer(w).count(world) > 0;
    if (!matched) ::usleep(10000);
  }
  if (!vanish) dds_delete(pp);
  ::_exit(matched ? 0 : 1);
}
}  // namespace

// Liveliness counts for the agents' own report writers only (matched by their USER_DATA identity): a
// foreign participant with the session's discovery tag that creates a reliable writer on mrtb_report
// and leaves, orderly or by vanishing, fails no trial and blames no agent. Trials run while it joins,
// while it leaves and for 3 s after (its lease is 2 s); each ends ok with the in-process tables, and the
// session goes on.
TEST(DdsFailure, AForeignReportWriterThatComesAndGoesFailsNoTrial) {
  for (bool vanish : {false, true}) {
    std::string d = tmpdir(vanish ? "foreign-vanish" : "foreign-leave");
    RunConfig cfg = config(d, 4, "acbba", "{model: bernoulli, p: 0.25}");
    ASSERT_TRUE(cfg.testbed.reuse_processes);
    auto scs = load_selected_scenarios(cfg);
    dds::DdsRunner runner(opts());
    size_t t = 0;
    auto run_one = [&] {
      TrialSpec spec = make_trial_spec(cfg, scs[t % scs.size()]);
      TrialOutcome got = runner.run(cfg, spec, d + "/t" + std::to_string(t));
      ++t;
      EXPECT_EQ(got.status, TrialStatus::Completed)
          << (vanish ? "vanish" : "leave") << ", trial " << t - 1 << ": " << got.error;
      if (got.status != TrialStatus::Completed) return false;
      EXPECT_EQ(tables_text(spec, run_trial_inproc(spec)), tables_text(spec, got)) << "trial " << t - 1;
      return true;
    };
    ASSERT_TRUE(run_one());
    const uint64_t sid = runner.session_id();
    const pid_t intruder = foreign_report_writer(d + "/t0/cyclonedds.xml", runner.last_stats().domain, sid, vanish);
    ASSERT_GT(intruder, 0);
    int st = 0;
    bool left = false;
    auto left_at = std::chrono::steady_clock::now();
    while (t < 2000) {
      if (!run_one()) break;
      if (!left && ::waitpid(intruder, &st, WNOHANG) == intruder) {
        left = true;
        left_at = std::chrono::steady_clock::now();
      }
      if (left && std::chrono::steady_clock::now() - left_at > std::chrono::seconds(3)) break;
    }
    if (!left) {
      ::kill(intruder, SIGKILL);
      ::waitpid(intruder, &st, 0);
    }
    EXPECT_TRUE(left && WIFEXITED(st) && WEXITSTATUS(st) == 0)
        << "the foreign writer did not join and leave (the world's report reader never matched it?)";
    EXPECT_EQ(runner.session_id(), sid) << "the session ended: a trial failed";
    runner.end_session();
    EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(sid)).empty());
  }
}

// A run whose processes all stand still for seconds (SIGSTOP of the world and every agent, SIGCONT 3 s
// later), as a paused or overloaded machine stops them: Cyclone's leases expire on every side, but no
// agent is to blame, so no trial fails. Stopped between two trials and during one (while the world
// waits for a step), the session's trials end ok with the in-process tables.
TEST(DdsFailure, ARunThatStandsStillForSecondsFailsNoTrial) {
  std::string d = tmpdir("standstill");
  RunConfig cfg = config(d, 4, "acbba", "{model: bernoulli, p: 0.25}");
  ASSERT_TRUE(cfg.testbed.reuse_processes);
  auto scs = load_selected_scenarios(cfg);
  auto o = opts();
  dds::DdsRunner runner(o);
  auto check = [&](size_t t, const TrialOutcome& got) {
    TrialSpec spec = make_trial_spec(cfg, scs[t]);
    EXPECT_EQ(got.status, TrialStatus::Completed) << "trial " << t << ": " << got.error;
    if (got.status == TrialStatus::Completed) {
      EXPECT_EQ(tables_text(spec, run_trial_inproc(spec)), tables_text(spec, got)) << "trial " << t;
    }
  };
  check(0, runner.run(cfg, make_trial_spec(cfg, scs[0]), d + "/w0"));
  const std::string sid = dds::run_id_hex(runner.session_id());
  std::vector<pid_t> run;
  for (auto& p : dds::find_testbed_processes(sid)) run.push_back(pid_t(std::stol(p)));
  ASSERT_EQ(run.size(), 5u);
  auto stand_still = [&] {
    for (pid_t p : run) ::kill(p, SIGSTOP);
    std::this_thread::sleep_for(std::chrono::seconds(3));
    for (pid_t p : run) ::kill(p, SIGCONT);
  };
  stand_still();  // between trials 0 and 1
  check(1, runner.run(cfg, make_trial_spec(cfg, scs[1]), d + "/w1"));
  // During trial 2: once its world has begun it.
  auto fut = std::async(std::launch::async, [&] { return runner.run(cfg, make_trial_spec(cfg, scs[2]), d + "/w2"); });
  for (int i = 0; i < 2000 && read_all(d + "/w2/world.log").find("trial #3") == std::string::npos; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  stand_still();
  check(2, fut.get());
  check(3, runner.run(cfg, make_trial_spec(cfg, scs[3]), d + "/w3"));
  EXPECT_EQ(dds::run_id_hex(runner.session_id()), sid) << "the session ended: a trial failed";
  runner.end_session();
  EXPECT_TRUE(dds::find_testbed_processes(sid).empty());
}

// A config real time cannot honour that did not come through the loader (here: sequenced decisions)
// is refused by the runner too, before any process starts.
TEST(DdsFailure, RealtimeClockWithSequencedDecisionsIsRejectedBeforeAnyProcessStarts) {
  std::string d = tmpdir("rt");
  RunConfig cfg = config(d, 2, "nearest", "{model: ideal}");
  cfg.testbed.clock = ClockMode::Realtime;
  auto scs = load_selected_scenarios(cfg);
  dds::DdsRunner runner(opts());
  try {
    runner.run(cfg, make_trial_spec(cfg, scs[0]), d + "/w");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("channel.decisions"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(d + "/w/world.log"));
}

TEST(DdsFailure, BadInputIsAnErrorBeforeAnyProcess) {
  std::string d = tmpdir("bad");
  EXPECT_THROW(config(d, 2, "nosuch", "{model: ideal}"), InputError);
  EXPECT_THROW(config(d, 2, "acbba", "{model: nosuch}"), InputError);
  EXPECT_THROW(config(d, 20, "acbba", "{model: ideal}"), InputError);
}

TEST(DdsRunner, RegisteredAsTransport) {
  dds::register_dds_runner();
  auto r = make_runner("dds");
  EXPECT_EQ(r->transport(), "dds");
}
