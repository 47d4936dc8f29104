// The real-time verdict acted on (docs/testbed.md "Real time"): a scale no machine holds is
// missed, recorded and acted on by the run's and the campaign's policy, and `--find-scale` prints the
// fastest scale that held. Label realtime.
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
