// Campaigns: matrix expansion, journal/resume, retries, shards and merge, bad input.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "mrtb/campaign/campaign.hpp"
#include "mrtb/campaign/execute.hpp"
#include "mrtb/campaign/journal.hpp"
#include "mrtb/core/errors.hpp"
#include "mrtb/description/channel_yaml.hpp"
#include "mrtb/orchestrator/runner.hpp"
#include "mrtb/robot/allocator.hpp"
#include "mrtb/sim/event_log.hpp"
#include "mrtb/sim/tables.hpp"

#include "support/campaign_util.hpp"
#include "support/test_util.hpp"

namespace fs = std::filesystem;
using namespace mrtb;
using namespace mrtb::campaign;
using namespace mrtb::test;

namespace {

// Fails (status error, no truth) the first `times` attempts of the runs whose id matches.
class FlakyRunner final : public TrialRunner {
 public:
  FlakyRunner(const Campaign& c, std::set<std::string> ids, int times, std::shared_ptr<std::atomic<int>> fails)
      : c_(c), ids_(std::move(ids)), times_(times), fails_(std::move(fails)) {}
  std::string transport() const override { return "inproc"; }
  TrialOutcome run(const RunConfig& cfg, const TrialSpec& spec, const std::string& w) override {
    for (auto& r : c_.runs) {
      const RunConfig& rc = run_config(c_, r);
      if (rc.allocator.name == cfg.allocator.name && rc.allocator.bundle_length == cfg.allocator.bundle_length &&
          channel_eq(rc, cfg) && c_.sets[r.set].scenarios[r.scenario].trial_id == spec.scenario.trial_id &&
          ids_.count(r.id)) {
        int& n = seen_[r.id];
        if (n++ < times_) {
          fails_->fetch_add(1);
          TrialOutcome o;
          o.status = TrialStatus::Error;
          o.error = "injected agent crash (agent_01 exited with signal 6)";
          return o;
        }
      }
    }
    return inner_.run(cfg, spec, w);
  }

 private:
  static bool channel_eq(const RunConfig& a, const RunConfig& b) {
    return netem::model_name(a.channel.loss) == netem::model_name(b.channel.loss) &&
           netem::level_label(a.channel.loss) == netem::level_label(b.channel.loss);
  }
  const Campaign& c_;
  std::set<std::string> ids_;
  int times_;
  std::shared_ptr<std::atomic<int>> fails_;
  std::map<std::string, int> seen_;  // per runner (one per worker thread): no shared mutable state
  InprocRunner inner_;
};

}  // namespace

TEST(CampaignMatrix, ExpansionOrderAndStableIds) {
  std::string y = campaign_yaml(3, "  seeds: [0, 7]\n");
  // plus a generated set
  y.replace(y.find("  allocators"), 0,
            "    - {name: t5, generate: {grid: 19, robots: 4, targets: 5, count: 2, seed: 5}}\n");
  Campaign c = parse_text(y);
  const size_t na = c.allocators.size();
  ASSERT_EQ(c.sets.size(), 2u);
  EXPECT_EQ(c.sets[1].scenarios.size(), 2u);
  EXPECT_EQ(c.sets[1].scenarios[0].targets.size(), 5u);
  EXPECT_EQ(c.size(), (3u + 2u) * 2 * na * 2 * 2);
  // Trial fastest, then channel, B, allocator, seed, set.
  EXPECT_EQ(c.runs[0].id, "t10/" + c.allocators[0] + "/B1/ideal/s0/trial0000");
  EXPECT_EQ(c.runs[1].id, "t10/" + c.allocators[0] + "/B1/ideal/s0/trial0001");
  EXPECT_EQ(c.runs[3].id, "t10/" + c.allocators[0] + "/B1/bernoulli_0.25/s0/trial0000");
  EXPECT_EQ(c.runs[6].id, "t10/" + c.allocators[0] + "/B3/ideal/s0/trial0000");
  EXPECT_EQ(c.runs[3 * 2 * 2 * na].id, "t10/" + c.allocators[0] + "/B1/ideal/s7/trial0000");
  EXPECT_EQ(c.runs.back().id, "t5/" + c.allocators.back() + "/B3/bernoulli_0.25/s7/trial0001");
  std::set<std::string> ids;
  for (size_t i = 0; i < c.size(); ++i) {
    EXPECT_EQ(c.runs[i].index, i);
    ids.insert(c.runs[i].id);
  }
  EXPECT_EQ(ids.size(), c.size());
  // The run's config and spec.
  const mrtb::campaign::Run& r = c.runs[3 * 2 * 2 * na + 3 + 6 + 2];  // s7, B3, bernoulli, trial 2
  EXPECT_EQ(r.id, "t10/" + c.allocators[0] + "/B3/bernoulli_0.25/s7/trial0002");
  TrialSpec s = run_spec(c, r);
  EXPECT_EQ(s.seed, 7u + 2u);
  EXPECT_EQ(s.allocator.bundle_length, 3);
  EXPECT_EQ(channel_label(s.channel), "bernoulli_0.25");
  RunMeta m = run_meta_for(c, r);
  std::map<std::string, std::string> extra(m.extra.begin(), m.extra.end());
  EXPECT_EQ(extra["scenario_set"], "t10");
  EXPECT_EQ(extra["channel"], "bernoulli_0.25");
  EXPECT_EQ(extra["run_id"], r.id);
  EXPECT_EQ(extra["campaign"], "test-small");
  // Parsing twice gives the same fingerprint; transport/jobs/retries/output do not change it.
  EXPECT_EQ(parse_text(y).fingerprint, c.fingerprint);
  std::string y2 = y;
  y2.replace(y2.find("retries: 2"), 10, "retries: 5\njobs: 3\noutput: {dir: elsewhere}");
  y2.replace(y2.find("transport: inproc"), 17, "transport: dds");
  EXPECT_EQ(parse_text(y2).fingerprint, c.fingerprint);
  std::string y3 = y;
  y3.replace(y3.find("[1, 3]"), 6, "[1, 2]");
  EXPECT_NE(parse_text(y3).fingerprint, c.fingerprint);
}

// The clocks factor (docs/campaigns.md): innermost before the trial, a clock part in run ids, real-time
// levels with local decisions and their own channel label; without it nothing changes.
TEST(CampaignMatrix, ClocksFactorExpandsAndLabelsRows) {
  const std::string y = campaign_yaml(2, "  clocks: [virtual, {clock: realtime, scale: 0.05}]\n");
  Campaign c = parse_text(y);
  const size_t na = c.allocators.size();
  EXPECT_EQ(c.size(), 2u * na * 2 * 2 * 2);
  const std::string a0 = c.allocators[0];
  EXPECT_EQ(c.runs[0].id, "t10/" + a0 + "/B1/ideal/virtual/s0/trial0000");
  EXPECT_EQ(c.runs[2].id, "t10/" + a0 + "/B1/ideal/realtime_x0.05/s0/trial0000");
  EXPECT_EQ(c.runs[4].id, "t10/" + a0 + "/B1/bernoulli_0.25/virtual/s0/trial0000");
  const RunConfig& v = run_config(c, c.runs[0]);
  const RunConfig& r = run_config(c, c.runs[2]);
  EXPECT_EQ(v.testbed.clock, ClockMode::Virtual);
  EXPECT_EQ(v.channel.decisions, netem::DecisionSource::Sequenced);
  EXPECT_EQ(r.testbed.clock, ClockMode::Realtime);
  EXPECT_EQ(r.testbed.realtime_scale, 0.05);
  EXPECT_EQ(r.channel.decisions, netem::DecisionSource::Local);
  std::map<std::string, std::string> ev, er;
  for (auto& kv : run_meta_for(c, c.runs[0]).extra) ev[kv.first] = kv.second;
  for (auto& kv : run_meta_for(c, c.runs[2]).extra) er[kv.first] = kv.second;
  EXPECT_EQ(ev["clock"], "virtual");
  EXPECT_EQ(ev["channel"], "ideal");
  EXPECT_EQ(er.count("clock"), 0u) << "a real-time row's clock comes from the run (append_trial)";
  EXPECT_EQ(er["channel"], "ideal@realtime_x0.05");
  // Without the factor: the ids and the fingerprint of before.
  Campaign plain = parse_text(campaign_yaml(2));
  EXPECT_EQ(plain.runs[2].id, "t10/" + a0 + "/B1/bernoulli_0.25/s0/trial0000");
  EXPECT_NE(plain.fingerprint, c.fingerprint);
  // What real time cannot honour is an error before anything runs.
  std::string bad = y;
  const std::string lossy = "{name: bernoulli_0.25, model: bernoulli, p: 0.25}";
  bad.replace(bad.find(lossy), lossy.size(), "{name: ray, model: rayleigh_style}");
  try {
    parse_text(bad);
    ADD_FAILURE() << "no error for a rayleigh channel in real time";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("factors.clocks"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("rayleigh_style"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_text(campaign_yaml(2, "  clocks: [{clock: realtime, scale: 0}]\n")), InputError);
  EXPECT_THROW(parse_text(campaign_yaml(2, "  clocks: [virtual, virtual]\n")), InputError);
}

TEST(CampaignMatrix, ShippedCampaignFilesLoad) {
  const std::string dir = std::string(MRTB_SOURCE_DIR) + "/configs/campaigns/";
  ASSERT_EQ(allocator_names().size(), 4u) << "ACBBA, PI, HIPC and the baseline are all built";
  Campaign study = load_campaign(dir + "bundle-length-study.yaml");
  EXPECT_EQ(study.size(), 10800u + 1800u);
  EXPECT_EQ(study.runs[0].id, "t10/acbba/B1/ideal/s0/trial0000");
  EXPECT_EQ(study.conditions[0].caps.max_events, 20000);
  EXPECT_EQ(study.conditions[0].caps.max_stagnant_events, 2000);
  EXPECT_EQ(study.conditions[0].shell.blocked_goal_rule, BlockedGoalRule::Legacy);
  EXPECT_EQ(study.sets[1].name, "t5");
  EXPECT_EQ(study.sets[2].name, "t20");
  EXPECT_EQ(study.sets[2].scenarios[0].targets.size(), 20u);
  Campaign ci = load_campaign(dir + "ci-small.yaml");
  EXPECT_LE(ci.size(), 100u);
  Campaign q = load_campaign(dir + "quick-slice.yaml");
  EXPECT_EQ(q.size(), 10u * 3 * 3 * 2);
  Campaign vr = load_campaign(dir + "virtual-vs-realtime.yaml");
  EXPECT_EQ(vr.size(), 50u * 3 * 3 * 2 * 2);
}

TEST(CampaignBadInput, ClearErrorsBeforeAnyRun) {
  const std::string good = campaign_yaml(2);
  auto expect_err = [&](std::string text, const std::string& needle) {
    try {
      parse_text(text);
      ADD_FAILURE() << "no error for: " << needle;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  auto sub = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    auto p = t.find(from);
    EXPECT_NE(p, std::string::npos) << from;
    t.replace(p, from.size(), to);
    return t;
  };
  expect_err(sub("  bundle_lengths:", "  robots_count: [4]\n  bundle_lengths:"), "unknown factor");
  expect_err(sub("retries: 2", "retries: 2\nbogus: 1"), "unknown key");
  expect_err(
      sub("base:\n  mission: {grid_size: 19, robots: 4}", "base:\n  mission: {grid_size: 19, robots: 4, colour: red}"),
      "unknown key");
  expect_err(sub("[1, 3]", "[]"), "must not be empty");
  expect_err(sub("[1, 3]", "[1, 3, 3]"), "duplicate level");
  expect_err(sub("  allocators: " + alloc_list(), "  allocators: [nearest, nearest]"), "duplicate level");
  expect_err(sub("  allocators: " + alloc_list(), "  allocators: [auction9]"), "unknown allocator");
  expect_err(sub("    - {name: ideal, model: ideal}\n",
                 "    - {name: ideal, model: ideal}\n    - {name: ideal2, model: ideal}\n"),
             "duplicate level");
  expect_err(sub("model: bernoulli, p: 0.25", "model: gilbert, p: 0.25"), "unknown loss model");
  expect_err(sub(scen_file(), "/nonexistent/scenarios.csv"),
             "key 'factors.scenario_sets[0].file': cannot open '/nonexistent/scenarios.csv'");
  expect_err(sub("retries: 2", "retries: -1"), "retries");
  expect_err(sub("  shell:", "  allocator: {name: pi}\n  shell:"), "campaign factor");
  expect_err(
      sub("  scenario_sets:\n    - {name: t10, file: " + scen_file() + ", num_trials: 2}\n", "  scenario_sets: []\n"),
      "must not be empty");
  // A scenario file with a bad row names the file and line.
  TempDir d;
  write(d / "bad.csv", read(scen_file()).substr(0, 200) + "\n7,notanumber\n");
  expect_err(sub(scen_file(), d / "bad.csv"), "does not load");
  // Through the tool: exit status 2 and no output folder.
  ASSERT_TRUE(fs::exists(mrtb_bin())) << "build the mrtb tool first";
  {
    write(d / "bad.yaml", sub("[1, 3]", "[1, 1]") + "output: {dir: " + (d / "out") + "}\n");
    pid_t pid = spawn({mrtb_bin(), "campaign", d / "bad.yaml"}, d / "log.txt");
    EXPECT_EQ(wait_exit(pid), 2);
    EXPECT_NE(read(d / "log.txt").find("duplicate level"), std::string::npos) << read(d / "log.txt");
    EXPECT_FALSE(fs::exists(d / "out"));
  }
}

TEST(CampaignRun, TablesEqualDirectAppendAndContract) {
  TempDir d;
  Campaign c = parse_text(campaign_yaml(3));
  Result r = run_campaign(c, quiet(d / "out"));
  ASSERT_TRUE(r.complete);
  EXPECT_EQ(r.ok, c.size());
  EXPECT_EQ(r.exit_code(), 0);
  // Same bytes as appending every run's trial to one TrialTables in matrix order.
  TrialTables direct;
  InprocRunner ir;
  for (auto& run : c.runs) {
    TrialSpec s = run_spec(c, run);
    append_trial(direct, s, ir.run(run_config(c, run), s, ""), run_meta_for(c, run));
  }
  write_tables(direct, d / "direct");
  EXPECT_EQ(tables_of(d / "out"), tables_of(d / "direct"));
  // The analysis contract.
  Table sp = Table::read_csv(d / "out/system_performance.csv");
  for (const char* col :
       {"scenario_set", "algorithm", "bundle_length", "channel", "trial_id", "total_team_steps", "max_robot_steps",
        "workload_gini_targets_found", "workload_gini_steps", "status", "run_id", "campaign"})
    EXPECT_NE(std::find(sp.columns().begin(), sp.columns().end(), col), sp.columns().end()) << col;
  ASSERT_EQ(sp.size(), c.size());
  EXPECT_EQ(sp.get(0, "scenario_set"), "t10");
  EXPECT_EQ(sp.get(0, "channel"), "ideal");
  EXPECT_EQ(sp.get(3, "channel"), "bernoulli_0.25");
  EXPECT_EQ(sp.get(0, "status"), "ok");
  EXPECT_EQ(sp.get(5, "run_id"), c.runs[5].id);
  // Manifest.
  YAML::Node m = YAML::LoadFile(d / "out/manifest.yaml");
  EXPECT_EQ(m["fingerprint"].as<std::string>(), c.fingerprint);
  EXPECT_EQ(m["counts"]["runs"].as<size_t>(), c.size());
  EXPECT_TRUE(m["git_commit"] && m["cyclonedds_version"] && m["host"] && m["started"] && m["finished"]);
  // Running again repeats nothing.
  Result again = run_campaign(c, quiet(d / "out"));
  EXPECT_EQ(again.ran, 0u);
  EXPECT_EQ(again.done_before, c.size());
  EXPECT_EQ(tables_of(d / "out"), tables_of(d / "direct"));
}

// Every table of TrialTables (link_performance, and drop_trace when the channel traces) comes through.
TEST(CampaignRun, AllTablesIncludingLinkAndDropTrace) {
  TempDir d;
  std::string y = campaign_yaml(2, "", "[2]");
  y.replace(y.find("model: bernoulli, p: 0.25}"), 26, "model: bernoulli, p: 0.25, trace: true}");
  Campaign c = parse_text(y);
  Result r = run_campaign(c, quiet(d / "out"));
  ASSERT_TRUE(r.complete);
  TrialTables direct;
  InprocRunner ir;
  for (auto& run : c.runs) {
    TrialSpec s = run_spec(c, run);
    append_trial(direct, s, ir.run(run_config(c, run), s, ""), run_meta_for(c, run));
  }
  write_tables(direct, d / "direct");
  EXPECT_TRUE(fs::exists(d / "out/link_performance.csv"));
  EXPECT_EQ(fs::exists(d / "out/drop_trace.csv"), fs::exists(d / "direct/drop_trace.csv"));
  EXPECT_EQ(tables_of(d / "out"), tables_of(d / "direct"));
}

TEST(CampaignRun, JournalOfAnotherCampaignIsRefused) {
  TempDir d;
  Campaign a = parse_text(campaign_yaml(2));
  run_campaign(a, quiet(d / "out"));
  Campaign b = parse_text(campaign_yaml(2, "", "[1, 2]"));
  try {
    run_campaign(b, quiet(d / "out"));
    FAIL() << "mixed two campaigns";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("different campaign"), std::string::npos) << e.what();
  }
  // A shard's folder is not the unsharded campaign's.
  Options o = quiet(d / "out");
  o.shard_i = 1, o.shard_n = 2;
  EXPECT_THROW(run_campaign(a, o), InputError);
}

TEST(CampaignRun, InjectedCrashIsRecordedAndRetried) {
  TempDir d;
  Campaign c = parse_text(campaign_yaml(3));
  run_campaign(c, quiet(d / "ref"));
  const std::string flaky = c.runs[4].id, dead = c.runs[7].id;
  auto fails = std::make_shared<std::atomic<int>>(0);
  Options o = quiet(d / "out");
  // run 4 crashes once (retried, then ok); run 7 crashes every time (3 attempts, listed as failed).
  std::map<std::string, int> times{{flaky, 1}, {dead, 99}};
  o.runner_factory = [&]() -> std::unique_ptr<TrialRunner> {
    struct Two final : TrialRunner {
      FlakyRunner a, b;
      Two(const Campaign& c, const std::string& f, const std::string& x, std::shared_ptr<std::atomic<int>> n)
          : a(c, {f}, 1, n), b(c, {x}, 99, n) {}
      std::string transport() const override { return "inproc"; }
      TrialOutcome run(const RunConfig& cfg, const TrialSpec& s, const std::string& w) override {
        TrialOutcome o = a.run(cfg, s, w);
        if (o.status != TrialStatus::Completed) return o;
        return b.run(cfg, s, w);
      }
    };
    return std::make_unique<Two>(c, flaky, dead, fails);
  };
  Result r = run_campaign(c, o);
  ASSERT_TRUE(r.complete);
  EXPECT_EQ(r.failed, 1u);
  EXPECT_EQ(r.exit_code(), 3);
  ASSERT_EQ(r.failures.size(), 1u);
  EXPECT_EQ(r.failures[0].run_id, dead);
  EXPECT_EQ(r.failures[0].attempts, 3);
  EXPECT_NE(r.failures[0].error.find("injected agent crash"), std::string::npos);
  EXPECT_EQ(fails->load(), 1 + 3);
  JournalContents jc = read_journal(d / "out/journal.mrtbj");
  std::map<size_t, std::vector<std::string>> by;
  for (auto& rec : jc.records) by[rec.index].push_back(rec.status);
  EXPECT_EQ(by[4], (std::vector<std::string>{"error", "ok"}));
  EXPECT_EQ(by[7], (std::vector<std::string>{"error", "error", "error"}));
  // Every other row equals the reference; the dead run's row says error.
  Table sp = Table::read_csv(d / "out/system_performance.csv"), ref = Table::read_csv(d / "ref/system_performance.csv");
  ASSERT_EQ(sp.size(), ref.size());
  for (size_t i = 0; i < sp.size(); ++i) {
    if (i == 7) {
      EXPECT_EQ(sp.get(i, "status"), "error");
      EXPECT_EQ(sp.get(i, "run_id"), dead);
      continue;
    }
    EXPECT_EQ(sp.rows()[i], ref.rows()[i]) << i;
  }
  YAML::Node m = YAML::LoadFile(d / "out/manifest.yaml");
  ASSERT_EQ(m["failures"].size(), 1u);
  EXPECT_EQ(m["failures"][0]["run_id"].as<std::string>(), dead);
  // Raising retries on resume gives the dead run more attempts (and they fail again, recorded).
  o.retries = 3;
  Result r2 = run_campaign(c, o);
  EXPECT_EQ(r2.ran, 1u);
}

TEST(CampaignRun, TornJournalTailIsIgnored) {
  TempDir d;
  Campaign c = parse_text(campaign_yaml(2));
  run_campaign(c, quiet(d / "ref"));
  // Half a campaign, then a torn record at the end.
  Options o = quiet(d / "out", 1);
  fs::create_directories(d / "out");
  std::string full = read(d / "ref/journal.mrtbj");
  // Keep the header and roughly half the records, cut one in the middle.
  size_t cut = full.size() / 2;
  write(d / "out/journal.mrtbj", full.substr(0, cut));
  JournalContents part = read_journal(d / "out/journal.mrtbj");
  EXPECT_LT(part.valid_end, cut);
  EXPECT_GT(part.records.size(), 0u);
  Result r = run_campaign(c, o);
  ASSERT_TRUE(r.complete);
  EXPECT_EQ(r.done_before + r.ran, c.size());
  EXPECT_EQ(r.done_before, part.records.size());
  EXPECT_EQ(tables_of(d / "out"), tables_of(d / "ref"));
  JournalContents jc = read_journal(d / "out/journal.mrtbj");
  EXPECT_EQ(jc.records.size(), c.size());
  EXPECT_EQ(jc.valid_end, jc.file_size);
}

// A torn tail is cut, and the cut is said (byte count and offset), not silent.
TEST(CampaignRun, TornJournalTailIsCutWithAWarning) {
  TempDir d;
  Campaign c = parse_text(campaign_yaml(2));
  run_campaign(c, quiet(d / "out"));
  const std::string whole = read(d / "out/journal.mrtbj");
  const std::string garbage = "#4711 0123456789abcdef\npartial record";
  write(d / "out/journal.mrtbj", whole + garbage);
  testing::internal::CaptureStderr();
  Result r = run_campaign(c, quiet(d / "out"));
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.ran, 0u);
  EXPECT_EQ(r.journal_cut_bytes, garbage.size());
  EXPECT_NE(err.find("warning: " + (d / "out/journal.mrtbj") + ": cut " + std::to_string(garbage.size()) +
                     " byte(s) of a torn last record at byte offset " + std::to_string(whole.size())),
            std::string::npos)
      << err;
  EXPECT_EQ(read(d / "out/journal.mrtbj"), whole);
  // A sound journal: no warning.
  testing::internal::CaptureStderr();
  r = run_campaign(c, quiet(d / "out"));
  EXPECT_EQ(testing::internal::GetCapturedStderr().find("warning"), std::string::npos);
  EXPECT_EQ(r.journal_cut_bytes, 0u);
}

// jobs and retries have bounds, in the file and on the command line: one line naming the file and
// key (or the option), exit 2, nothing run.
TEST(CampaignBadInput, JobsAndRetriesAreBounded) {
  const std::string good = campaign_yaml(1);
  auto with = [&](const std::string& top) {
    std::string t = good;
    t.replace(t.find("retries: 2\n"), 11, top);
    return t;
  };
  auto expect_err = [&](const std::string& text, const std::string& needle) {
    try {
      parse_text(text);
      ADD_FAILURE() << "no error for: " << needle;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_err(with("retries: 101\n"), "c.yaml:15: key 'retries': must be in [0, 100] (got 101)");
  expect_err(with("retries: -1\n"), "c.yaml:15: key 'retries': must be in [0, 100] (got -1)");
  expect_err(with("jobs: 129\n"), "c.yaml:15: key 'jobs': must be in [0, 128] (0 = number of cores; got 129)");
  expect_err(with("jobs: -2\n"), "c.yaml:15: key 'jobs': must be in [0, 128]");
  EXPECT_EQ(parse_text(with("jobs: 128\nretries: 100\n")).jobs, 128);
  ASSERT_TRUE(fs::exists(mrtb_bin())) << "build the mrtb tool first";
  TempDir d;
  write(d / "c.yaml", good);
  for (auto [opt, needle] : {std::pair<std::string, std::string>{"--jobs 500", "--jobs: must be in [0, 128]"},
                             {"--jobs -1", "--jobs: must be in [0, 128]"},
                             {"--retries 101", "--retries: must be in [0, 100] (got 101)"},
                             {"--retries -3", "--retries: must be in [0, 100] (got -3)"}}) {
    const std::string cmd = mrtb_bin() + " campaign " + (d / "c.yaml") + " --out " + (d / "out") +
                            " --transport inproc --progress none " + opt + " >/dev/null 2>" + (d / "err.txt");
    const int rc = std::system(cmd.c_str());
    ASSERT_TRUE(WIFEXITED(rc));
    EXPECT_EQ(WEXITSTATUS(rc), 2) << opt << ": " << read(d / "err.txt");
    std::string err = read(d / "err.txt");
    EXPECT_NE(err.find(needle), std::string::npos) << opt << ": " << err;
    while (!err.empty() && err.back() == '\n') err.pop_back();
    EXPECT_EQ(err.find('\n'), std::string::npos) << opt << ": " << err;
    EXPECT_FALSE(fs::exists(d / "out")) << opt;
  }
}

TEST(CampaignShards, ThreeShardsMergeToTheUnshardedTables) {
  TempDir d;
  Campaign c = parse_text(campaign_yaml(4));
  run_campaign(c, quiet(d / "all"));
  std::vector<std::string> dirs;
  for (int i = 1; i <= 3; ++i) {
    Options o = quiet(d / ("shard" + std::to_string(i)), 1);
    o.shard_i = i, o.shard_n = 3;
    Result r = run_campaign(c, o);
    ASSERT_TRUE(r.complete);
    // Whole scenarios: the four scenarios' ordinals 0 and 3 in shard 1, 1 in shard 2, 2 in shard 3.
    EXPECT_EQ(r.total, (i == 1 ? 2 : 1) * c.size() / 4);
    dirs.push_back(o.out_dir);
  }
  merge_shards(dirs, d / "merged");
  EXPECT_EQ(tables_of(d / "merged"), tables_of(d / "all"));
  EXPECT_TRUE(fs::exists(d / "merged/manifest.yaml"));
  // Missing shard.
  try {
    merge_shards({dirs[0], dirs[2]}, d / "bad");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("in none of the given shards"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("[shard 2/3]"), std::string::npos) << e.what();
  }
  // Overlap (the unsharded folder plus a shard).
  try {
    merge_shards({d / "all", dirs[1]}, d / "bad");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("overlapping"), std::string::npos) << e.what();
  }
  EXPECT_THROW(merge_shards({dirs[0], dirs[0]}, d / "bad"), InputError);
  // A shard of another campaign.
  Campaign other = parse_text(campaign_yaml(4, "", "[1, 3]", "other"));
  Options o = quiet(d / "other", 1);
  o.shard_i = 2, o.shard_n = 3;
  run_campaign(other, o);
  try {
    merge_shards({dirs[0], d / "other", dirs[2]}, d / "bad");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("different campaign"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(d / "bad/system_performance.csv"));
}

// SIGKILL the tool mid-campaign, restart it: every run exactly once, same tables as uninterrupted.
TEST(CampaignKill, SigkillMidwayThenResume) {
  ASSERT_TRUE(fs::exists(mrtb_bin())) << "build the mrtb tool first";
  TempDir d;
  const std::string y = campaign_yaml(150);
  write(d / "c.yaml", y);
  Campaign c = load_campaign(d / "c.yaml");
  run_campaign(c, quiet(d / "ref"));
  const std::string journal = d / "out/journal.mrtbj";
  int kills = 0;
  for (int round = 0; round < 3; ++round) {
    pid_t pid = spawn({mrtb_bin(), "campaign", d / "c.yaml", "--out", d / "out", "--jobs", "2", "--progress", "lines"},
                      d / ("log" + std::to_string(round) + ".txt"));
    // Wait until some records are durable (and more than in the previous round), then kill.
    const size_t before = fs::exists(journal) ? fs::file_size(journal) : 0;
    if (!wait_for_journal(pid, journal, before + 20000)) break;  // finished on its own
    ::kill(pid, SIGKILL);
    EXPECT_EQ(wait_exit(pid), 128 + SIGKILL);
    ++kills;
  }
  EXPECT_GE(kills, 1) << "the campaign finished before it could be killed";
  JournalContents mid = read_journal(journal);
  EXPECT_LT(mid.records.size(), c.size());
  pid_t pid = spawn({mrtb_bin(), "campaign", d / "c.yaml", "--out", d / "out", "--progress", "lines"}, d / "final.txt");
  ASSERT_EQ(wait_exit(pid), 0) << read(d / "final.txt");
  EXPECT_NE(read(d / "final.txt").find("from earlier sessions"), std::string::npos);
  EXPECT_EQ(tables_of(d / "out"), tables_of(d / "ref"));
  JournalContents jc = read_journal(journal);
  std::map<size_t, int> n;
  for (auto& r : jc.records) ++n[r.index];
  EXPECT_EQ(n.size(), c.size());
  for (auto& [i, k] : n) EXPECT_EQ(k, 1) << "run " << i << " recorded " << k << " times";
  Table sp = Table::read_csv(d / "out/system_performance.csv");
  std::set<std::string> ids;
  for (size_t i = 0; i < sp.size(); ++i) ids.insert(sp.get(i, "run_id"));
  EXPECT_EQ(ids.size(), c.size());
  EXPECT_EQ(sp.size(), c.size());
}

// SIGINT: stops cleanly (non-zero exit, journal synced), a restart resumes.
TEST(CampaignKill, SigintStopsCleanlyAndResumes) {
  ASSERT_TRUE(fs::exists(mrtb_bin())) << "build the mrtb tool first";
  TempDir d;
  write(d / "c.yaml", campaign_yaml(150));
  Campaign c = load_campaign(d / "c.yaml");
  const std::string journal = d / "out/journal.mrtbj";
  pid_t pid = spawn({mrtb_bin(), "campaign", d / "c.yaml", "--out", d / "out", "--jobs", "2", "--progress", "lines"},
                    d / "log.txt");
  ASSERT_TRUE(wait_for_journal(pid, journal, 20000)) << "the campaign finished before the signal could be sent";
  ::kill(pid, SIGINT);
  EXPECT_EQ(wait_exit(pid), 130) << read(d / "log.txt");
  EXPECT_NE(read(d / "log.txt").find("resume"), std::string::npos) << read(d / "log.txt");
  JournalContents mid = read_journal(journal);
  EXPECT_EQ(mid.valid_end, mid.file_size);  // clean stop: nothing torn
  EXPECT_FALSE(fs::exists(d / "out/system_performance.csv"));
  Options o = quiet(d / "out");
  Result r = run_campaign(c, o);
  ASSERT_TRUE(r.complete);
  EXPECT_EQ(r.done_before, mid.records.size());
  EXPECT_EQ(r.done_before + r.ran, c.size());
}

// Operational testbed settings may change between a campaign and its resumption; what changes results
// may not.
TEST(CampaignMatrix, FingerprintIgnoresOperationalSettingsOnly) {
  const std::string dir = std::string(MRTB_SOURCE_DIR) + "/configs/campaigns/";
  YAML::Node root = YAML::LoadFile(dir + "ci-small.yaml");
  const std::string fp = parse_campaign(root, "ci-small.yaml", dir).fingerprint;
  YAML::Node ops = YAML::Clone(root);
  ops["base"]["testbed"]["wall_clock_limit_s"] = 33;
  ops["base"]["testbed"]["reuse_processes"] = false;
  ops["base"]["testbed"]["teardown_grace_s"] = 1;
  ops["jobs"] = 1;
  ops["transport"] = "inproc";
  EXPECT_EQ(parse_campaign(ops, "ci-small.yaml", dir).fingerprint, fp);
  YAML::Node caps = YAML::Clone(root);
  caps["base"]["caps"]["max_events"] = 1234;
  EXPECT_NE(parse_campaign(caps, "ci-small.yaml", dir).fingerprint, fp);
  YAML::Node clock = YAML::Clone(root);
  clock["base"]["timing"]["turn_quarter_s"] = 0.31;
  EXPECT_NE(parse_campaign(clock, "ci-small.yaml", dir).fingerprint, fp);
}

// ---- Journal damage is reported, never silent. ----
namespace {
// Offsets of every frame start ('#' at the beginning of a line after the header).
std::vector<size_t> frame_starts(const std::string& j) {
  std::vector<size_t> v;
  for (size_t i = j.find('\n') + 1; i < j.size(); i = j.find('\n', i) + 1) {
    if (j[i] == '#') v.push_back(i);
    if (j.find('\n', i) == std::string::npos) break;
  }
  return v;
}
std::string error_of_run(const Campaign& c, const Options& o) {
  try {
    run_campaign(c, o);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(CampaignJournal, CorruptRecordMidJournalIsReportedAndRepairKeepsEveryLaterRecord) {
  TempDir d;
  Campaign c = parse_text(campaign_yaml(2));
  run_campaign(c, quiet(d / "ref"));
  std::string j = read(d / "ref/journal.mrtbj");
  // A run record in the middle: flip one byte of its payload.
  auto starts = frame_starts(j);
  size_t victim = 0;
  for (size_t s : starts)
    if (s > j.size() / 2 && j.compare(j.find('\n', s) + 1, 3, "1:R") == 0) {
      victim = s;
      break;
    }
  ASSERT_GT(victim, 0u);
  const size_t later = size_t(std::count_if(starts.begin(), starts.end(), [&](size_t s) { return s > victim; }));
  ASSERT_GT(later, 2u);
  j[j.find('\n', victim) + 30] ^= 0x20;
  fs::create_directories(d / "out");
  write(d / "out/journal.mrtbj", j);
  // Refused, with the offset and what is kept; nothing run, nothing written.
  std::string e = error_of_run(c, quiet(d / "out"));
  EXPECT_NE(e.find("damaged journal: bad record at byte offset " + std::to_string(victim) + " (checksum mismatch)"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find(std::to_string(later) + " later record(s) verify and are kept"), std::string::npos) << e;
  EXPECT_NE(e.find("--repair"), std::string::npos) << e;
  EXPECT_EQ(read(d / "out/journal.mrtbj"), j);
  EXPECT_FALSE(fs::exists(d / "out/system_performance.csv"));
  // --status says so too.
  EXPECT_NE(journal_status(d / "out").damage.find("byte offset " + std::to_string(victim)), std::string::npos);
  // --repair: only the damaged run runs again.
  Options o = quiet(d / "out");
  o.repair_journal = true;
  Result r = run_campaign(c, o);
  ASSERT_TRUE(r.complete);
  EXPECT_EQ(r.ran, 1u);
  EXPECT_EQ(r.done_before, c.size() - 1);
  EXPECT_EQ(tables_of(d / "out"), tables_of(d / "ref"));
  EXPECT_EQ(read(d / "out/journal.mrtbj.damaged"), j);
  JournalContents jc = read_journal(d / "out/journal.mrtbj");
  EXPECT_TRUE(jc.damage.empty());
  EXPECT_EQ(jc.records.size(), c.size());
}

TEST(CampaignJournal, DamagedFrameTerminatorLosesOnlyThatRecord) {
  TempDir d;
  Campaign c = parse_text(campaign_yaml(2));
  run_campaign(c, quiet(d / "ref"));
  std::string j = read(d / "ref/journal.mrtbj");
  auto starts = frame_starts(j);
  const size_t k = starts.size() / 2;
  j[starts[k + 1] - 1] = 'x';  // the newline that ends frame k
  fs::create_directories(d / "out");
  write(d / "out/journal.mrtbj", j);
  JournalContents jc = read_journal(d / "out/journal.mrtbj");
  ASSERT_EQ(jc.damage.size(), 1u);
  EXPECT_EQ(jc.damage[0].offset, starts[k]);
  EXPECT_EQ(jc.damage[0].length, starts[k + 1] - starts[k]);
  EXPECT_EQ(jc.frames.size(), starts.size() - 1);
}

TEST(CampaignJournal, UnknownSchemaIdIsAnErrorNotASilentRerun) {
  TempDir d;
  Campaign c = parse_text(campaign_yaml(2));
  run_campaign(c, quiet(d / "ref"));
  const std::string j = read(d / "ref/journal.mrtbj");
  JournalContents jc = read_journal(d / "ref/journal.mrtbj");
  // Same records, but the schema records carry other ids than the runs refer to.
  std::string bad = j.substr(0, j.find('\n') + 1);
  for (auto& [k, line] : jc.schemas) bad += encode_schema(k.first, k.second + 7, line);
  for (auto& rec : jc.records) bad += encode_run(rec);
  fs::create_directories(d / "out");
  write(d / "out/journal.mrtbj", bad);
  std::string e = error_of_run(c, quiet(d / "out"));
  EXPECT_NE(e.find("refers to schema id 0 of trial_summary.csv, which no earlier schema record defines"),
            std::string::npos)
      << e;
  EXPECT_EQ(read(d / "out/journal.mrtbj"), bad);
}

TEST(CampaignJournal, HandEditedHeaderSaysWhatIsWrong) {
  TempDir d;
  Campaign c = parse_text(campaign_yaml(2));
  run_campaign(c, quiet(d / "ref"));
  const std::string j = read(d / "ref/journal.mrtbj");
  const std::string total = "total=" + std::to_string(c.size());
  ASSERT_NE(j.find(total), std::string::npos);
  struct Case {
    std::string from, to, error;
  };
  const std::vector<Case> cases = {
      {total, "total=" + std::to_string(c.size() + 1),
       "the journal header says total=" + std::to_string(c.size() + 1) + " runs, but this campaign's matrix has " +
           std::to_string(c.size())},
      {"shard=1/1", "shard=x/1", "bad header line: header field shard='x/1' is not I/N"},
      {"shard=1/1", "shard=3/2", "bad header line: header field shard='3/2' needs 1 <= I <= N"},
      {total, "totl=3", "bad header line: unknown header field 'totl'"},
      {"campaign=test-small", "campaign=other", "the journal header says campaign=other"},
  };
  for (auto& k : cases) {
    std::string e2 = j;
    e2.replace(e2.find(k.from), k.from.size(), k.to);
    fs::remove_all(d / "out");
    fs::create_directories(d / "out");
    write(d / "out/journal.mrtbj", e2);
    std::string e = error_of_run(c, quiet(d / "out"));
    EXPECT_NE(e.find(k.error), std::string::npos) << k.to << ": " << e;
    EXPECT_EQ(e.find("not shard 1/1"), std::string::npos) << e;
  }
}

TEST(CampaignJournal, JournalPathThatIsAFolderExitsTwo) {
  ASSERT_TRUE(fs::exists(mrtb_bin())) << "build the mrtb tool first";
  TempDir d;
  write(d / "c.yaml", campaign_yaml(1));
  fs::create_directories(d / "out/journal.mrtbj");
  for (std::string extra : {"", " --status"}) {
    std::string cmd = mrtb_bin() + " campaign " + (d / "c.yaml") + " --out " + (d / "out") +
                      " --transport inproc --progress none" + extra + " >/dev/null 2>" + (d / "err.txt");
    int rc = std::system(cmd.c_str());
    ASSERT_TRUE(WIFEXITED(rc));
    EXPECT_EQ(WEXITSTATUS(rc), 2) << extra << read(d / "err.txt");
    EXPECT_NE(read(d / "err.txt").find("journal.mrtbj: is a folder, not a campaign journal file"), std::string::npos)
        << read(d / "err.txt");
  }
}

// Campaigns and merges: a foreign folder or a file is never written into.
TEST(CampaignOutput, ForeignFolderOrFileIsRefusedUntouched) {
  TempDir d;
  Campaign c = parse_text(campaign_yaml(1));
  fs::create_directories(d / "foreign");
  write(d / "foreign/trial_summary.csv", "mine\n");
  std::string e = error_of_run(c, quiet(d / "foreign"));
  EXPECT_NE(e.find("campaign output folder " + (d / "foreign") +
                   ": it is a folder that is not empty and not "
                   "a campaign output folder (no journal.mrtbj)"),
            std::string::npos)
      << e;
  EXPECT_EQ(read(d / "foreign/trial_summary.csv"), "mine\n");
  EXPECT_EQ(std::distance(fs::directory_iterator(d / "foreign"), fs::directory_iterator{}), 1);
  write(d / "file", "mine\n");
  e = error_of_run(c, quiet(d / "file"));
  EXPECT_NE(e.find("it is a file, not a folder"), std::string::npos) << e;
  EXPECT_EQ(read(d / "file"), "mine\n");
  // An empty folder and the campaign's own folder are fine.
  fs::create_directories(d / "empty");
  EXPECT_TRUE(run_campaign(c, quiet(d / "empty")).complete);
  EXPECT_TRUE(run_campaign(c, quiet(d / "empty")).complete);
  // merge: not into a foreign folder, nor into a shard's own folder.
  try {
    merge_shards({d / "empty"}, d / "foreign");
    FAIL() << "merged into a foreign folder";
  } catch (const InputError& x) {
    EXPECT_NE(std::string(x.what()).find("merge output folder"), std::string::npos) << x.what();
  }
  EXPECT_EQ(read(d / "foreign/trial_summary.csv"), "mine\n");
  try {
    merge_shards({d / "empty"}, d / "empty");
    FAIL() << "merged into a shard folder";
  } catch (const InputError& x) {
    EXPECT_NE(std::string(x.what()).find("it is an input of this command"), std::string::npos) << x.what();
  }
  merge_shards({d / "empty"}, d / "merged");
  merge_shards({d / "empty"}, d / "merged");  // again into its own merge folder
  EXPECT_EQ(read(d / "merged/system_performance.csv"), read(d / "empty/system_performance.csv"));
}

// Campaign files: a repeated key and a missing scenario file name file and key.
TEST(CampaignBadInput, DuplicateKeyAndMissingScenarioFileNameTheKey) {
  TempDir d;
  std::string y = campaign_yaml(1);
  y.replace(y.find("retries: 2\n"), 11, "retries: 2\nretries: 5\n");
  write(d / "dup.yaml", y);
  try {
    load_campaign(d / "dup.yaml");
    FAIL() << "accepted a repeated key";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("dup.yaml:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("key 'retries' appears twice"), std::string::npos) << e.what();
  }
  std::string y2 = campaign_yaml(1);
  y2.replace(y2.find(scen_file()), scen_file().size(), "does_not_exist.csv");
  write(d / "miss.yaml", y2);
  try {
    load_campaign(d / "miss.yaml");
    FAIL() << "accepted a missing scenario file";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("miss.yaml:9: key 'factors.scenario_sets[0].file': cannot open "
                                         "'does_not_exist.csv'"),
              std::string::npos)
        << e.what();
  }
}

TEST(CampaignBadInput, SizeBoundsAreEnforced) {
  std::string y = campaign_yaml(1, "", "[1, 5000]");
  try {
    parse_text(y);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("key 'factors.bundle_lengths': must be <= 1000 (got 5000)"), std::string::npos)
        << e.what();
  }
  std::string y2 = campaign_yaml(1);
  y2.replace(y2.find("  allocators"), 0,
             "    - {name: big, generate: {grid: 50000, robots: 4, targets: 5, count: 2, seed: 5}}\n");
  try {
    parse_text(y2);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("generate.grid': must be <= 1000 (got 50000)"), std::string::npos) << e.what();
  }
}

// Channels that share a label (e.g. two delays of the ideal model) are told apart by their names: the
// tables' channel column is the level's name (which defaults to the label).
TEST(CampaignDefinition, ChannelColumnIsTheLevelName) {
  std::string text = campaign_yaml(1);
  const std::string from = "    - {name: bernoulli_0.25, model: bernoulli, p: 0.25}\n";
  text.replace(
      text.find(from), from.size(),
      "    - {name: slow, model: ideal, delay: {kind: fixed, mean_s: 1.0}}\n    - {model: bernoulli, p: 0.25}\n");
  const Campaign c = parse_text(text);
  std::set<std::string> seen;
  for (const auto& r : c.runs) {
    RunMeta m = run_meta_for(c, r);
    std::map<std::string, std::string> extra(m.extra.begin(), m.extra.end());
    seen.insert(extra["channel"]);
  }
  EXPECT_EQ(seen, (std::set<std::string>{"ideal", "slow", "bernoulli_0.25"}));
}

// output.event_log in a campaign (docs/observing.md): off by default, `true` keeps every run's log as
// event_logs/<run id>.csv, and the tables do not change.
TEST(CampaignRun, EventLogsAreKeptOnlyWhenTheCampaignSaysSo) {
  TempDir d;
  Campaign plain = parse_text(campaign_yaml(2));
  EXPECT_EQ(plain.event_log, EventLogMode::Off);
  Result r0 = run_campaign(plain, quiet(d / "plain"));
  ASSERT_TRUE(r0.complete);
  EXPECT_FALSE(fs::exists(fs::path(d / "plain") / "event_logs"));
  Campaign logged = parse_text(campaign_yaml(2) + "output: {event_log: true}\n");
  EXPECT_EQ(logged.event_log, EventLogMode::On);
  Result r1 = run_campaign(logged, quiet(d / "logged"));
  ASSERT_TRUE(r1.complete);
  EXPECT_EQ(tables_of(d / "plain"), tables_of(d / "logged"));
  for (auto& run : logged.runs) {
    const fs::path p = fs::path(d / "logged") / "event_logs" / (run.id + ".csv");
    ASSERT_TRUE(fs::exists(p)) << p;
    EventLog log = read_event_log(p.string());
    EXPECT_EQ(log.header.trial_id, run_spec(logged, run).scenario.trial_id);
  }
  EXPECT_FALSE(fs::exists(fs::path(d / "logged") / "work"));
  EXPECT_THROW(parse_text(campaign_yaml(2) + "output: {event_log: maybe}\n"), InputError);
}

// output.plots in a campaign: each run's trajectory picture as plots/<run id>.png (a PNG drawn from
// the run's event log, which is recorded for it and then not kept), the tables unchanged, and the key
// outside the campaign's identity (a resumption may switch it on).
TEST(CampaignRun, PlotsDrawEveryRunsPictureWhenTheCampaignSaysSo) {
  if (::access("/usr/bin/gnuplot", X_OK) != 0) GTEST_SKIP() << "gnuplot not installed";
  TempDir d;
  Campaign plain = parse_text(campaign_yaml(2));
  EXPECT_FALSE(plain.plots);
  Result r0 = run_campaign(plain, quiet(d / "plain"));
  ASSERT_TRUE(r0.complete);
  EXPECT_FALSE(fs::exists(fs::path(d / "plain") / "plots"));
  Campaign drawn = parse_text(campaign_yaml(2) + "output: {plots: true}\n");
  EXPECT_TRUE(drawn.plots);
  EXPECT_EQ(drawn.fingerprint, plain.fingerprint);
  Result r1 = run_campaign(drawn, quiet(d / "drawn"));
  ASSERT_TRUE(r1.complete);
  EXPECT_EQ(tables_of(d / "plain"), tables_of(d / "drawn"));
  for (auto& run : drawn.runs) {
    const fs::path p = fs::path(d / "drawn") / "plots" / (run.id + ".png");
    ASSERT_TRUE(fs::exists(p)) << p;
    std::ifstream f(p, std::ios::binary);
    char sig[8] = {};
    f.read(sig, 8);
    EXPECT_EQ(std::string(sig, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << p;
    EXPECT_GT(fs::file_size(p), 1000u) << p;
  }
  EXPECT_FALSE(fs::exists(fs::path(d / "drawn") / "event_logs"));
  EXPECT_THROW(parse_text(campaign_yaml(2) + "output: {plots: maybe}\n"), InputError);
}
