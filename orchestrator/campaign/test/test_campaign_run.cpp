// Campaigns that run: the tables against direct runs, retries of a crashed run, a torn journal tail,
// shards and their merge, a killed or interrupted campaign resumed, event logs and plots kept.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <map>
#include <memory>
#include <set>
#include <string>

#include "mrtb/campaign/campaign.hpp"
#include "mrtb/campaign/execute.hpp"
#include "mrtb/campaign/journal.hpp"
#include "mrtb/core/errors.hpp"
#include "mrtb/description/channel_yaml.hpp"
#include "mrtb/orchestrator/runner.hpp"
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
