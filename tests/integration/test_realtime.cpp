// The real-time clock (testbed.clock realtime; docs/testbed.md "Real time"): robots on their own
// clocks over DDS, the world advancing the grid in wall time. Label realtime (the two-robot run also
// smoke). Scales are chosen so the tests hold on a loaded 2-core machine; every wait is generous.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <future>
#include <sstream>
#include <thread>

#include <yaml-cpp/yaml.h>

#include "mrtb/core/errors.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/sim/tables.hpp"
#include "mrtb/testbed/runner.hpp"

#include "realtime_test_util.hpp"
#include "support/test_util.hpp"

using namespace mrtb;
using namespace mrtb::rt_test;
namespace fs = std::filesystem;

// `mrtb run` with two robots in real time: every target visited in every trial, the realtime columns in
// the tables, and no process left behind.
TEST(RealtimeSmoke, TwoRobotsFinishEveryTargetWithoutOrphans) {
  const std::string d = tmpdir("smoke");
  const std::string cfg =
      write_config(d, 2, "acbba", 3, "{model: bernoulli, p: 0.25}",
                   "{clock: realtime, realtime_scale: 0.05, wall_clock_limit_s: 120, teardown_grace_s: 1}", 0, 2);
  const std::string out = d + "/out";
  ASSERT_EQ(sh(std::string(MRTB_BIN_DIR) + "/mrtb run " + cfg + " > " + d + "/run.txt 2>&1"), 0) << slurp(d + "/run.txt");
  EXPECT_NE(slurp(d + "/run.txt").find("2 ok, 0 failed"), std::string::npos) << slurp(d + "/run.txt");
  Table ts = Table::read_csv(out + "/trial_summary.csv");
  ASSERT_EQ(ts.size(), 2u);
  for (size_t i = 0; i < ts.size(); ++i) {
    EXPECT_EQ(ts.get(i, "status"), "ok");
    EXPECT_EQ(ts.get(i, "all_targets_visited"), "True");
    EXPECT_EQ(ts.get(i, "clock"), "realtime");
    EXPECT_EQ(ts.get(i, "realtime_scale"), "0.05");
    EXPECT_FALSE(ts.get(i, "timer_lateness_p99").empty());
    EXPECT_FALSE(ts.get(i, "dds_latency_ms_p50").empty());
  }
  EXPECT_NE(slurp(out + "/config_used.yaml").find("clock: realtime"), std::string::npos);
  EXPECT_NE(slurp(out + "/config_used.yaml").find("decisions: local"), std::string::npos);
  for (auto& p : dds::find_testbed_processes()) EXPECT_EQ(p.find(d), std::string::npos) << "left behind: " << p;
}

// Bad real-time configs: one line naming the file, the key and the reason; exit 2; nothing runs.
TEST(RealtimeConfig, BadConfigsAreOneLineErrorsExit2) {
  const std::string d = tmpdir("bad");
  struct Case {
    std::string channel, testbed, flags, key;
  };
  const std::vector<Case> cases{
      {"{model: ideal}", "{clock: realtime, realtime_scale: 0}", "", "testbed.realtime_scale"},
      {"{model: ideal}", "{clock: realtime, realtime_scale: -0.5}", "", "testbed.realtime_scale"},
      {"{model: ideal, decisions: sequenced}", "{clock: realtime, realtime_scale: 0.05}", "", "channel.decisions"},
      {"{model: rayleigh_style}", "{clock: realtime, realtime_scale: 0.05}", "", "channel.model"},
      {"{model: ideal, rate: {bytes_per_s: 100}}", "{clock: realtime, realtime_scale: 0.05}", "", "channel.rate"},
      {"{model: ideal}", "{clock: realtime, realtime_scale: 0.05, transport: inproc}", "", "testbed.transport"},
      {"{model: ideal}", "{clock: realtime, realtime_scale: 0.05}", " --transport inproc", "--transport"},
      {"{model: ideal}", "{clock: wallclock}", "", "testbed.clock"},
      {"{model: ideal}", "{clock: realtime, realtime_scale: 0.05, realtime_policy: sometimes}", "",
       "testbed.realtime_policy"},
  };
  for (auto& c : cases) {
    const std::string cfg = write_config(d, 2, "acbba", 3, c.channel, c.testbed);
    const int rc = sh(std::string(MRTB_BIN_DIR) + "/mrtb run " + cfg + c.flags + " > " + d + "/o.txt 2>&1");
    const std::string o = slurp(d + "/o.txt");
    EXPECT_EQ(rc, 2) << c.key << ": " << o;
    EXPECT_EQ(std::count(o.begin(), o.end(), '\n'), 1) << c.key << ": " << o;
    EXPECT_NE(o.find(c.key), std::string::npos) << o;
    if (c.key != "testbed.clock" && c.key != "testbed.realtime_scale") {  // the reason names real time
      EXPECT_NE(o.find("realtime"), std::string::npos) << o;
    }
    if (c.key != "--transport") {
      EXPECT_NE(o.find(cfg), std::string::npos) << o;
    }
    EXPECT_FALSE(fs::exists(d + "/out")) << c.key;
  }
}

// The channel in real time: each agent's shim decides every (sender, receiver, message) on arrival
// (local decisions). With nothing protected, the dropped fraction of every link is p within a binomial
// bound (4.5 standard deviations: a false alarm about once in 10^5 links); with collision intents and
// states protected, none of them is dropped (the world fails a trial on a protected drop) while the
// rest still lose p.
TEST(RealtimeLoss, DropFractionPerLinkMatchesPAndProtectedNeverDropped) {
  const double p = 0.25;
  for (bool with_protection : {false, true}) {
    const std::string d = tmpdir(with_protection ? "loss-prot" : "loss");
    const std::string prot = with_protection ? "[collision_intent, state]" : "[]";
    RunConfig cfg = load_run_config(write_config(d, 4, "hipc", 3, "{model: bernoulli, p: 0.25, protected: " + prot + "}",
                                                 "{clock: realtime, realtime_scale: 0.05, wall_clock_limit_s: 120}", 0, 6));
    auto scs = load_selected_scenarios(cfg);
    dds::DdsRunner runner(opts());
    std::vector<long> del(16), drop(16);
    long prot_sent = 0, prot_del = 0, unprot_del = 0, dropped = 0;
    for (auto& sc : scs) {
      TrialOutcome o = runner.run(cfg, make_trial_spec(cfg, sc), d + "/t" + std::to_string(sc.trial_id));
      ASSERT_EQ(o.status, TrialStatus::Completed) << o.error;
      for (size_t l = 0; l < 16; ++l) {
        del[l] += o.bus.link_delivered[l];
        drop[l] += o.bus.link_dropped[l];
      }
      prot_sent += o.bus.protected_sent;
      prot_del += o.bus.protected_delivered;
      unprot_del += o.bus.unprotected_delivered;
      dropped += o.bus.dropped_total;
    }
    if (!with_protection) {
      for (int s = 0; s < 4; ++s)
        for (int r = 0; r < 4; ++r) {
          if (s == r) continue;
          const size_t l = size_t(s * 4 + r);
          const double n = double(del[l] + drop[l]);
          ASSERT_GT(n, 150) << "link " << s << "->" << r;
          const double frac = double(drop[l]) / n, bound = 4.5 * std::sqrt(p * (1 - p) / n);
          EXPECT_LE(std::fabs(frac - p), bound) << "link " << s << "->" << r << ": " << drop[l] << " of " << n;
        }
    } else {
      ASSERT_GT(prot_sent, 0);
      // Every protected sample offered to the 3 receivers is delivered, but for those still held at the
      // STOP (at most a few per link: the trial ends within one step of the last publish).
      EXPECT_LE(prot_del, 3 * prot_sent);
      EXPECT_GE(prot_del, 3 * prot_sent - 12 * 4);
      const double n = double(unprot_del + dropped), frac = double(dropped) / n;
      EXPECT_LE(std::fabs(frac - p), 4.5 * std::sqrt(p * (1 - p) / n)) << dropped << " of " << n;
    }
    runner.end_session();
  }
}

// Delivery per link (docs/testbed.md "Real time", "Delivery per link"): every directed link of a
// real-time run has its delivery figures in link_performance.csv, consistent with each other and with
// the trial's late_samples, and the run names its worst link. Structure and sanity only (no timing
// bound: a loaded machine makes samples late, which the figures must then say, not hide). The same
// config in virtual time has none of these columns.
TEST(RealtimeDelivery, EveryLinkReportsItsAchievedDelayAgainstTheEmulatedOne) {
  const std::string d = tmpdir("delivery");
  const std::string cfg = write_config(d, 4, "hipc", 3, "{model: ideal, delay: {kind: uniform, mean_s: 0.04, jitter_s: 0.01}}",
                                       "{clock: realtime, realtime_scale: 0.1, wall_clock_limit_s: 120}");
  const std::string out = d + "/out";
  ASSERT_EQ(sh(std::string(MRTB_BIN_DIR) + "/mrtb run " + cfg + " > " + d + "/run.txt 2>&1"), 0) << slurp(d + "/run.txt");
  const std::string o = slurp(d + "/run.txt");
  EXPECT_NE(o.find("realtime: delivery: "), std::string::npos) << o;
  EXPECT_NE(o.find(" samples late (past due + tolerance); worst link "), std::string::npos) << o;
  Table ts = Table::read_csv(out + "/trial_summary.csv");
  ASSERT_EQ(ts.size(), 1u);
  ASSERT_EQ(ts.get(0, "status"), "ok") << ts.get(0, "error");
  const double scale = 0.1, tol_ms = std::stod(ts.get(0, "late_tolerance_ms"));
  EXPECT_NEAR(tol_ms, 0.10 * 0.1 * scale * 1e3, 1e-12) << "10 % of the 0.1 s shortest interval at the scale";
  EXPECT_FALSE(ts.get(0, "delivery_lateness_ms_p99").empty());
  Table lp = Table::read_csv(out + "/link_performance.csv");
  ASSERT_EQ(lp.size(), 12u) << "every directed link of 4 robots";
  long late = 0;
  for (size_t i = 0; i < lp.size(); ++i) {
    const std::string link = lp.get(i, "sender_id") + " -> " + lp.get(i, "receiver_id");
    auto num = [&](const char* c) {
      const std::string v = lp.get(i, c);
      EXPECT_FALSE(v.empty()) << link << ": " << c;
      return v.empty() ? 0.0 : std::stod(v);
    };
    const double n = num("link_delivery_samples"), n_late = num("link_late_samples");
    const double handed = num("messages_delivered"), sent = num("messages_sent");
    const double p50 = num("link_lateness_ms_p50"), p99 = num("link_lateness_ms_p99"), mx = num("link_lateness_ms_max");
    const double emu = num("link_emulated_delay_s_mean"), got = num("link_achieved_delay_s_mean"),
                 got_max = num("link_achieved_delay_s_max");
    // Every sample handed to the shell was delivered by the channel; none was delivered unsent.
    EXPECT_GT(n, 0) << link;
    EXPECT_GE(n, handed) << link;
    EXPECT_LE(n, sent) << link;
    EXPECT_LE(n_late, n) << link;
    EXPECT_LE(p50, p99) << link;
    EXPECT_LE(p99, mx) << link;
    if (mx <= tol_ms) {
      EXPECT_EQ(n_late, 0) << link;  // late only past the tolerance
    }
    // The emulated delay is the configured one; the achieved delay is never shorter (a sample that
    // came early is held until due) and exceeds it by no more than the latest arrival past due.
    EXPECT_GE(emu, 0.03 - 1e-9) << link;
    EXPECT_LE(emu, 0.05 + 1e-9) << link;
    EXPECT_GE(got, emu - tol_ms / (scale * 1e3)) << link;
    EXPECT_GE(got, emu - 1e-12) << link;
    EXPECT_LE(got - emu, std::max(0.0, mx) / (scale * 1e3) + 1e-9) << link;
    EXPECT_GE(got_max, got - 1e-12) << link;
    late += long(n_late);
  }
  EXPECT_EQ(std::to_string(late), ts.get(0, "late_samples")) << "the trial's late samples are its links'";
  // Virtual time: the link table has none of the real-time columns.
  const std::string vcfg = write_config(d, 4, "hipc", 3, "{model: ideal}", "{transport: inproc}");
  ASSERT_EQ(sh(std::string(MRTB_BIN_DIR) + "/mrtb run " + vcfg + " --force > " + d + "/v.txt 2>&1"), 0) << slurp(d + "/v.txt");
  Table vl = Table::read_csv(out + "/link_performance.csv");
  ASSERT_EQ(vl.size(), 12u);
  for (auto& c : vl.columns()) EXPECT_NE(c.rfind("link_", 0), 0u) << c;
  EXPECT_EQ(slurp(d + "/v.txt").find("realtime: delivery"), std::string::npos);
  for (auto& p : dds::find_testbed_processes()) EXPECT_EQ(p.find(d), std::string::npos) << "left behind: " << p;
}

// kill -9 of an agent, then of the world, in the middle of a real-time trial: that trial fails with a
// reason naming the process, and no process of the session is left.
TEST(RealtimeFaults, KillMinus9OfAnAgentOrTheWorldFailsTheTrialWithoutOrphans) {
  for (std::string victim : {"mrtb-agent", "mrtb-world"}) {
    const std::string d = tmpdir("kill-" + victim);
    RunConfig cfg = load_run_config(write_config(d, 4, "hipc", 3, "{model: ideal}",
                                                 "{clock: realtime, realtime_scale: 0.5, wall_clock_limit_s: 120, "
                                                 "teardown_grace_s: 1}"));
    auto scs = load_selected_scenarios(cfg);
    dds::DdsRunner runner(opts());
    std::atomic<pid_t> killed{0};
    auto fut = std::async(std::launch::async, [&] {
      return runner.run(cfg, make_trial_spec(cfg, scs[0]), d + "/w");
    });
    // Wait for the trial to be under way (its world log says the trial began), then kill -9.
    const auto t0 = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60)) {
      if (slurp(d + "/w/world.log").find("trial #1") != std::string::npos) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    std::this_thread::sleep_for(std::chrono::seconds(3));  // a few simulated seconds into the mission
    for (auto& p : dds::find_testbed_processes())
      if (p.find(d) != std::string::npos && p.find(" " + victim + " ") != std::string::npos &&
          (victim == "mrtb-world" || p.find("--robot 1 ") != std::string::npos))
        killed = pid_t(std::stol(p));
    ASSERT_GT(killed.load(), 0) << victim << " not found";
    ASSERT_EQ(::kill(killed, SIGKILL), 0);
    TrialOutcome o = fut.get();
    EXPECT_EQ(o.status, TrialStatus::Error);
    const std::string want = victim == "mrtb-world" ? "world exited with signal 9" : "agent 01 exited with signal 9";
    EXPECT_NE(o.error.find(want), std::string::npos) << o.error;
    runner.end_session();
    for (auto& p : dds::find_testbed_processes()) EXPECT_EQ(p.find(d), std::string::npos) << "left behind: " << p;
  }
}

// Statistical agreement of the two clocks on the first 50 study scenarios: real time at scale 0.05
// against virtual time (the in-process runner, equal to virtual DDS by construction), paired by
// scenario. Every real-time trial completes, and the paired mean difference of J_sum lies within
// t(0.999, 49) x s_d / sqrt(50) = 3.50 x the standard error of the paired differences: if real time
// only replaces the random streams (its own jitter and loss draws) and adds timing noise, the mean
// difference is 0 and this fails in about 1 run in 1000; a systematic change of the behaviour larger
// than ~3.5 standard errors fails it. The three conditions run at once (one session each).
namespace {
struct Agreement {
  int failed = 0;
  double mean = 0, sd = 0, tol = 0, mean_virtual = 0;
  std::string first_error;
};
Agreement agreement(const std::string& name, const std::string& alloc, int b, const std::string& channel) {
  const std::string d = tmpdir("agree-" + name);
  RunConfig rt = load_run_config(write_config(d, 4, alloc, b, channel,
                                              "{clock: realtime, realtime_scale: 0.05, wall_clock_limit_s: 120}", 0, 50));
  RunConfig vt = rt;
  vt.testbed.clock = ClockMode::Virtual;
  vt.channel.decisions = netem::DecisionSource::Sequenced;  // the study's (reference) decisions
  auto scs = load_selected_scenarios(rt);
  dds::DdsRunner runner(opts());
  std::vector<double> diff;
  Agreement a;
  for (auto& sc : scs) {
    TrialOutcome v = run_trial_inproc(make_trial_spec(vt, sc));
    TrialOutcome r = runner.run(rt, make_trial_spec(rt, sc), d + "/t" + std::to_string(sc.trial_id));
    if (r.status != TrialStatus::Completed) {
      if (a.failed++ == 0) a.first_error = "trial " + std::to_string(sc.trial_id) + ": " + r.error;
      continue;
    }
    diff.push_back(double(jsum(r) - jsum(v)));
    a.mean_virtual += double(jsum(v));
  }
  runner.end_session();
  fs::remove_all(d);
  const double n = double(diff.size());
  for (double x : diff) a.mean += x / n;
  for (double x : diff) a.sd += (x - a.mean) * (x - a.mean) / (n - 1);
  a.sd = std::sqrt(a.sd);
  a.tol = 3.50 * a.sd / std::sqrt(n);
  a.mean_virtual /= n;
  return a;
}
}  // namespace

TEST(RealtimeAgreement, StudyScenariosAgreeWithVirtualTime) {
  struct Cond {
    std::string name, alloc;
    int b;
    std::string channel;
  };
  const std::vector<Cond> conds{{"hipc3-ideal", "hipc", 3, "{model: ideal}"},
                                {"hipc3-bern", "hipc", 3, "{model: bernoulli, p: 0.25}"},
                                {"acbba12-ideal", "acbba", 12, "{model: ideal}"}};
  std::vector<std::future<Agreement>> fs_;
  for (auto& c : conds) fs_.push_back(std::async(std::launch::async, agreement, c.name, c.alloc, c.b, c.channel));
  for (size_t i = 0; i < conds.size(); ++i) {
    Agreement a = fs_[i].get();
    std::cout << conds[i].name << ": mean J_sum virtual " << a.mean_virtual << ", paired mean difference (real - virtual) "
              << a.mean << ", s_d " << a.sd << ", tolerance " << a.tol << ", failed " << a.failed << "\n";
    EXPECT_EQ(a.failed, 0) << conds[i].name << ": " << a.first_error;
    EXPECT_LE(std::fabs(a.mean), a.tol) << conds[i].name;
  }
}

// A robot that stops reporting (SIGSTOP: no reports, no DDS liveliness) fails its real-time trial
// within seconds with a reason naming it, not at the wall-clock limit; no process is left.
TEST(RealtimeFaults, StoppedAgentFailsTheTrialNamingIt) {
  const std::string d = tmpdir("sigstop");
  RunConfig cfg = load_run_config(write_config(d, 4, "hipc", 3, "{model: ideal}",
                                               "{clock: realtime, realtime_scale: 0.5, wall_clock_limit_s: 300, "
                                               "teardown_grace_s: 1}"));
  auto scs = load_selected_scenarios(cfg);
  dds::DdsRunner runner(opts());
  auto fut = std::async(std::launch::async, [&] { return runner.run(cfg, make_trial_spec(cfg, scs[0]), d + "/w"); });
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60)) {
    if (slurp(d + "/w/world.log").find("trial #1") != std::string::npos) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::this_thread::sleep_for(std::chrono::seconds(3));
  pid_t victim = 0;
  for (auto& p : dds::find_testbed_processes())
    if (p.find(d) != std::string::npos && p.find(" mrtb-agent ") != std::string::npos &&
        p.find("--robot 2 ") != std::string::npos)
      victim = pid_t(std::stol(p));
  ASSERT_GT(victim, 0);
  ASSERT_EQ(::kill(victim, SIGSTOP), 0);
  const auto t1 = std::chrono::steady_clock::now();
  TrialOutcome o = fut.get();
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  ::kill(victim, SIGCONT);
  EXPECT_EQ(o.status, TrialStatus::Error);
  EXPECT_NE(o.error.find("agent 02 (process agent_02) is silent"), std::string::npos) << o.error;
  EXPECT_LT(secs, 120.0) << o.error;  // generous: about 2 s; the wall-clock limit is 300 s
  std::cout << "stopped agent noticed after " << secs << " s: " << o.error << "\n";
  runner.end_session();
  for (auto& p : dds::find_testbed_processes()) EXPECT_EQ(p.find(d), std::string::npos) << "left behind: " << p;
}
