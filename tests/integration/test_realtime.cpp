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

#include "support/test_util.hpp"

using namespace mrtb;
namespace fs = std::filesystem;

namespace {

std::string tmpdir(const std::string& name) { return test::scratch_dir("mrtb-rt", name); }
std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}
int sh(const std::string& cmd) {
  int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}
const std::string kStudy = std::string(MRTB_SOURCE_DIR) + "/configs/scenarios/known_visit_10target_300.csv";

// A run config of the study mission (19x19, `robots` robots, the study's scenario file).
std::string write_config(const std::string& dir, int robots, const std::string& alloc, int b, const std::string& channel,
                         const std::string& testbed, int first = 0, int num = 1) {
  const std::string path = dir + "/cfg.yaml";
  std::ofstream(path) << "mission: {grid_size: 19, robots: " << robots << ", scenario_file: " << kStudy
                      << ", first_trial: " << first << ", num_trials: " << num << "}\n"
                      << "allocator: {name: " << alloc << ", bundle_length: " << b << "}\n"
                      << "channel: " << channel << "\n"
                      << "testbed: " << testbed << "\n"
                      << "output: {dir: " << dir << "/out}\n";
  return path;
}

dds::DdsRunnerOptions opts() {
  dds::DdsRunnerOptions o;
  o.bin_dir = MRTB_BIN_DIR;
  return o;
}

long jsum(const TrialOutcome& o) {
  long s = 0;
  for (auto& c : o.truth->credit()) s += c.steps_total;
  return s;
}

}  // namespace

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

namespace {
// The verdict test's run: two hipc trials at scale 0.0001 with a fixed 0.04 s delay, under
// `policy`. The run exits `expect_rc`, names the missed bound, and flags every row of its tables and
// every trial of its run.yaml missed (retry: 3 attempts each). Returns the trial summary and the output.
std::pair<Table, std::string> verdict_run(const std::string& d, const std::string& policy, int expect_rc) {
  const std::string channel = "{model: ideal, delay: {kind: fixed, mean_s: 0.04, jitter_s: 0}}";
  fs::remove_all(d + "/out");
  const std::string cfg =
      write_config(d, 2, "hipc", 3, channel,
                   "{clock: realtime, realtime_scale: 0.0001, wall_clock_limit_s: 300, teardown_grace_s: 1, "
                   "realtime_policy: " + policy + "}",
                   0, 2);
  const int rc = sh(std::string(MRTB_BIN_DIR) + "/mrtb run " + cfg + " > " + d + "/run.txt 2>&1");
  const std::string o = slurp(d + "/run.txt");
  EXPECT_EQ(rc, expect_rc) << policy << ": " << o;
  EXPECT_NE(o.find("realtime: 0 of 2 trials held (policy " + policy + "); missed on: timer lateness p99 2"),
            std::string::npos)
      << o;
  EXPECT_NE(o.find("; worst: trial "), std::string::npos) << o;
  Table ts = Table::read_csv(d + "/out/trial_summary.csv");
  Table sp = Table::read_csv(d + "/out/system_performance.csv");
  EXPECT_EQ(ts.size(), 2u);
  for (const Table* t : {&ts, &sp})
    for (size_t i = 0; i < t->size(); ++i) {
      EXPECT_EQ(t->get(i, "realtime"), "missed") << policy;
      EXPECT_NE(t->get(i, "realtime_reason").find("timer lateness p99 "), std::string::npos) << policy;
      EXPECT_NE(t->get(i, "realtime_reason").find("late samples 100 % > bound 1 %"), std::string::npos)
          << t->get(i, "realtime_reason");
      EXPECT_NE(t->get(i, "realtime_reason").find("DDS latency p99 "), std::string::npos) << policy;
    }
  YAML::Node ry = YAML::LoadFile(d + "/out/run.yaml");
  EXPECT_EQ(ry["machine"]["cpus"].as<int>(), int(std::thread::hardware_concurrency()));
  EXPECT_GE(ry["machine"]["load_1min_start"].as<double>(), 0.0);
  EXPECT_GE(ry["machine"]["load_1min_end"].as<double>(), 0.0);
  EXPECT_EQ(ry["realtime"]["policy"].as<std::string>(), policy);
  EXPECT_EQ(ry["realtime"]["trials"].as<int>(), 2);
  EXPECT_EQ(ry["realtime"]["held"].as<int>(), 0);
  EXPECT_EQ(ry["realtime"]["missed"].as<int>(), 2);
  EXPECT_EQ(ry["trials"].size(), 2u);
  for (auto t : ry["trials"]) {
    EXPECT_EQ(t["realtime"].as<std::string>(), "missed");
    EXPECT_EQ(t["attempts"].as<int>(), policy == "retry" ? 3 : 1);
  }
  EXPECT_EQ(ry["exit_status"].as<int>(), expect_rc);
  return std::make_pair(ts, o);
}

// The verdict test's campaign (DIR/camp.yaml): the same two trials in virtual time and at scale 0.0001,
// under fail with one retry, written to DIR/camp.
std::string write_verdict_campaign(const std::string& d) {
  const std::string camp = d + "/camp.yaml";
  std::ofstream(camp) << "campaign: rtverdict\n"
                      << "base:\n  mission: {grid_size: 19, robots: 2, layout: edge_even}\n"
                      << "  testbed: {wall_clock_limit_s: 300, realtime_policy: fail}\n"
                      << "factors:\n  scenario_sets:\n    - {name: t10, file: " << kStudy << ", num_trials: 2}\n"
                      << "  allocators: [hipc]\n  bundle_lengths: [3]\n"
                      << "  channels:\n    - {name: d40, model: ideal, delay: {kind: fixed, mean_s: 0.04, jitter_s: 0}}\n"
                      << "  clocks: [virtual, {clock: realtime, scale: 0.0001}]\n"
                      << "retries: 1\ntransport: dds\njobs: 1\noutput: {dir: " << d << "/camp}\n";
  return camp;
}

// `mrtb campaign` of `camp` under fail: each real-time run fails twice, the virtual runs are untouched;
// the manifest counts the verdicts and the trial summary flags only the real-time rows.
void expect_campaign_under_fail(const std::string& d, const std::string& camp) {
  const int rc = sh(std::string(MRTB_BIN_DIR) + "/mrtb campaign " + camp + " --progress none > " + d +
                    "/camp.txt 2>&1");
  const std::string o = slurp(d + "/camp.txt");
  EXPECT_EQ(rc, 3) << o;
  EXPECT_NE(o.find("realtime: 0 of 2 trials held (policy fail); missed on: timer lateness p99 2"), std::string::npos)
      << o;
  YAML::Node m = YAML::LoadFile(d + "/camp/manifest.yaml");
  EXPECT_EQ(m["counts"]["ok"].as<int>(), 2);      // the virtual runs
  EXPECT_EQ(m["counts"]["failed"].as<int>(), 2);  // the real-time runs
  EXPECT_EQ(m["counts"]["attempts"].as<int>(), 6);
  EXPECT_EQ(m["realtime"]["policy"].as<std::string>(), "fail");
  EXPECT_EQ(m["realtime"]["trials"].as<int>(), 2);
  EXPECT_EQ(m["realtime"]["held"].as<int>(), 0);
  EXPECT_EQ(m["realtime"]["missed"].as<int>(), 2);
  EXPECT_EQ(m["realtime"]["missed_on"]["timer lateness p99"].as<int>(), 2);
  EXPECT_EQ(m["machine"]["cpus"].as<int>(), int(std::thread::hardware_concurrency()));
  for (auto f : m["failures"])
    EXPECT_EQ(f["error"].as<std::string>().rfind("realtime missed (testbed.realtime_policy: fail): ", 0), 0u);
  Table cts = Table::read_csv(d + "/camp/trial_summary.csv");
  ASSERT_EQ(cts.size(), 4u);
  size_t virt = 0;
  for (size_t i = 0; i < cts.size(); ++i) {
    if (cts.get(i, "clock") == "virtual") {  // virtual rows: no verdict
      ++virt;
      EXPECT_EQ(cts.get(i, "realtime"), "");
      EXPECT_EQ(cts.get(i, "status"), "ok");
    } else {
      EXPECT_EQ(cts.get(i, "realtime"), "missed");
    }
  }
  EXPECT_EQ(virt, 2u);
}

// `camp` switched to retry, written to DIR/camp_retry: each real-time run is attempted twice and its
// last attempt kept, flagged.
void expect_campaign_under_retry(const std::string& d, const std::string& camp) {
  {
    std::string text = slurp(camp);
    text.replace(text.find("realtime_policy: fail"), 21, "realtime_policy: retry");
    text.replace(text.find(d + "/camp}"), d.size() + 6, d + "/camp_retry}");
    std::ofstream(camp) << text;
  }
  const int rc2 = sh(std::string(MRTB_BIN_DIR) + "/mrtb campaign " + camp + " --progress none > " + d +
                     "/camp2.txt 2>&1");
  const std::string o2 = slurp(d + "/camp2.txt");
  EXPECT_EQ(rc2, 0) << o2;
  EXPECT_NE(o2.find("realtime: 0 of 2 trials held (policy retry)"), std::string::npos) << o2;
  YAML::Node m2 = YAML::LoadFile(d + "/camp_retry/manifest.yaml");
  EXPECT_EQ(m2["counts"]["ok"].as<int>(), 4);
  EXPECT_EQ(m2["counts"]["attempts"].as<int>(), 6);
  EXPECT_EQ(m2["realtime"]["missed"].as<int>(), 2);
}

// `mrtb merge` of DIR/camp_retry into DIR/merged counts the verdicts of the runs it merges and keeps
// each shard's machine entry.
void expect_merge_keeps_verdicts(const std::string& d) {
  const int rc3 = sh(std::string(MRTB_BIN_DIR) + "/mrtb merge " + d + "/camp_retry --out " + d + "/merged > " + d +
                     "/merge.txt 2>&1");
  const std::string o3 = slurp(d + "/merge.txt");
  EXPECT_EQ(rc3, 0) << o3;
  EXPECT_NE(o3.find("realtime: 0 of 2 trials held (policy retry)"), std::string::npos) << o3;
  YAML::Node m3 = YAML::LoadFile(d + "/merged/manifest.yaml");
  EXPECT_EQ(m3["realtime"]["trials"].as<int>(), 2);
  EXPECT_EQ(m3["realtime"]["missed"].as<int>(), 2);
  EXPECT_EQ(m3["realtime"]["policy"].as<std::string>(), "retry");
  ASSERT_EQ(m3["shards"].size(), 1u);
  EXPECT_EQ(m3["shards"][0]["machine"]["cpus"].as<int>(), int(std::thread::hardware_concurrency()));
  EXPECT_NE(slurp(d + "/merged/manifest.yaml").find("\ncounts:\n  runs: 4\n"), std::string::npos)  // block style kept
      << slurp(d + "/merged/manifest.yaml");
}
}  // namespace

// The verdict acted on (docs/testbed.md "Real time: the verdict"). At scale 0.0001 no machine can hold:
// the shortest step interval is 10 us of wall time (timer bound 1 us: one context switch is more), the
// fixed 0.04 s delay is 4 us (latency bound 2 us, and a loopback DDS sample takes longer than 4 us plus
// the 1 us late tolerance, so every sample is late). Under fail every trial is an error trial and the
// run exits 3; under record the trials stay ok, flagged; under retry each is run 3 times; the campaign
// counts them in its manifest.
TEST(RealtimeVerdict, AScaleNoMachineHoldsIsMissedRecordedAndActedOn) {
  const std::string d = tmpdir("verdict");
  {
    auto [ts, o] = verdict_run(d, "fail", 3);
    for (size_t i = 0; i < ts.size(); ++i) {
      EXPECT_EQ(ts.get(i, "status"), "error");
      EXPECT_EQ(ts.get(i, "error").rfind("realtime missed (testbed.realtime_policy: fail): timer lateness p99 ", 0), 0u)
          << ts.get(i, "error");
    }
    EXPECT_NE(o.find("(0 ok, 2 failed)"), std::string::npos) << o;
  }
  {
    auto [ts, o] = verdict_run(d, "record", 0);
    for (size_t i = 0; i < ts.size(); ++i) EXPECT_EQ(ts.get(i, "status"), "ok");
    EXPECT_NE(o.find("(2 ok, 0 failed)"), std::string::npos) << o;
  }
  {
    auto [ts, o] = verdict_run(d, "retry", 0);
    for (size_t i = 0; i < ts.size(); ++i) EXPECT_EQ(ts.get(i, "status"), "ok");  // the last attempt kept, flagged
    EXPECT_NE(o.find("trial 1 missed real time (timer lateness p99 "), std::string::npos) << o;
    EXPECT_NE(o.find("running it again (attempt 3 of 3)"), std::string::npos) << o;
  }
  const std::string camp = write_verdict_campaign(d);
  ASSERT_NO_FATAL_FAILURE(expect_campaign_under_fail(d, camp));
  expect_campaign_under_retry(d, camp);
  ASSERT_NO_FATAL_FAILURE(expect_merge_keeps_verdicts(d));
  for (auto& p : dds::find_testbed_processes()) EXPECT_EQ(p.find(d), std::string::npos) << "left behind: " << p;
}

// `mrtb run --find-scale`: a walk along the ladder from the configured scale, a line per scale, and
// the answer is the fastest scale at which every trial held (the next faster rung, when tried, missed);
// on a machine too loaded for any rung up to --max-scale, every rung tried missed and the exit is 3.
// Writes no run folder and leaves no scratch folder. A virtual-time config is exit 2.
TEST(RealtimeFindScale, PrintsTheFastestScaleThatHeldAndWritesNothing) {
  const std::string d = tmpdir("findscale");
  fs::create_directories(d + "/tmp");
  const std::string cfg = write_config(
      d, 2, "hipc", 3, "{model: bernoulli, p: 0.25}",
      "{clock: realtime, realtime_scale: 0.05, wall_clock_limit_s: 300, teardown_grace_s: 1}", 0, 1);
  const int rc = sh("TMPDIR=" + d + "/tmp " + MRTB_BIN_DIR + "/mrtb run " + cfg + " --find-scale --max-scale 0.2 > " +
                    d + "/out.txt 2>&1");
  const std::string o = slurp(d + "/out.txt");
  std::vector<std::pair<double, bool>> tried;
  double fastest = -1;
  bool none_held = false;
  std::istringstream in(o);
  for (std::string l; std::getline(in, l);) {
    double s = 0;
    long held = 0, n = 0;
    if (std::sscanf(l.c_str(), "scale %lf %ld of %ld trials held", &s, &held, &n) == 3) {
      EXPECT_EQ(n, 1) << l;
      tried.emplace_back(s, held == n);
    } else if (l.rfind("fastest scale that held: ", 0) == 0) {
      fastest = std::atof(l.c_str() + 25);
      EXPECT_NE(l.find("set testbed.realtime_scale: "), std::string::npos) << l;
    } else if (l.rfind("no scale up to 0.2 held real time", 0) == 0) {
      none_held = true;
    }
  }
  ASSERT_FALSE(tried.empty()) << o;
  EXPECT_DOUBLE_EQ(tried.front().first, 0.05) << o;  // the configured scale's rung first
  for (auto& t : tried) EXPECT_LE(t.first, 0.2) << "beyond --max-scale: " << o;
  if (none_held) {
    EXPECT_EQ(rc, 3) << o;
    EXPECT_DOUBLE_EQ(tried.back().first, 0.2) << o;
    for (auto& t : tried) EXPECT_FALSE(t.second) << o;
  } else {
    ASSERT_EQ(rc, 0) << o;
    ASSERT_GT(fastest, 0) << o;
    bool found = false;
    for (auto& t : tried) {
      if (t.first == fastest) {
        found = true;
        EXPECT_TRUE(t.second) << o;
      }
      if (t.first < fastest) {
        EXPECT_FALSE(t.second) << "a faster scale held: " << o;
      }
    }
    EXPECT_TRUE(found) << o;
  }
  EXPECT_FALSE(fs::exists(d + "/out")) << "no run folder";
  EXPECT_TRUE(fs::is_empty(d + "/tmp")) << "the scratch folder is removed";
  // Virtual time has no scale.
  const std::string vcfg = write_config(d, 2, "hipc", 3, "{model: ideal}", "{clock: virtual}", 0, 1);
  const int vrc = sh(std::string(MRTB_BIN_DIR) + "/mrtb run " + vcfg + " --find-scale > " + d + "/v.txt 2>&1");
  EXPECT_EQ(vrc, 2);
  EXPECT_NE(slurp(d + "/v.txt").find("key 'testbed.clock': --find-scale needs clock realtime"), std::string::npos);
}
