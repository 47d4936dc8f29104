// Campaign files: matrix expansion and stable ids, the resolved definition and its fingerprint, and
// bad input (one line naming the file, key and reason, before anything runs).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <filesystem>
#include <map>
#include <set>
#include <string>

#include "mrtb/campaign/campaign.hpp"
#include "mrtb/core/errors.hpp"
#include "mrtb/description/channel_yaml.hpp"
#include "mrtb/robot/allocator.hpp"

#include "support/campaign_util.hpp"
#include "support/test_util.hpp"

namespace fs = std::filesystem;
using namespace mrtb;
using namespace mrtb::campaign;
using namespace mrtb::test;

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
  Campaign vr20 = load_campaign(dir + "virtual-vs-realtime-20.yaml");
  EXPECT_EQ(vr20.size(), 20u * 3 * 3 * 2 * 2);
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

// A generated set's `generate:` is read through its field list: each bound names the key and the value
// written; grid and robots left to the base's mission are checked by the same bounds (no line: the
// value is not written in the set).
TEST(CampaignBadInput, GeneratedSetBoundsNameKeyAndValue) {
  auto gen = [](const std::string& spec, const std::string& mission = "{grid_size: 19, robots: 4}") {
    std::string y = campaign_yaml(1);
    const std::string from = "    - {name: t10, file: " + scen_file() + ", num_trials: 1}\n";
    y.replace(y.find(from), from.size(), "    - {name: g, generate: " + spec + "}\n");
    const std::string m = "  mission: {grid_size: 19, robots: 4}\n";
    y.replace(y.find(m), m.size(), "  mission: " + mission + "\n");
    return y;
  };
  auto expect_err = [&](const std::string& text, const std::string& needle) {
    try {
      parse_text(text);
      ADD_FAILURE() << "no error for: " << needle;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  const std::string k = "c.yaml:9: key 'factors.scenario_sets[0].generate.";
  expect_err(gen("{grid: 1, targets: 5, count: 1, seed: 1}"), k + "grid': must be >= 2 (got 1)");
  expect_err(gen("{grid: x, targets: 5, count: 1, seed: 1}"), k + "grid': must be an integer (got 'x')");
  expect_err(gen("{robots: 0, targets: 5, count: 1, seed: 1}"), k + "robots': must be >= 1 (got 0)");
  expect_err(gen("{robots: 30, targets: 5, count: 1, seed: 1}"), k + "robots': must be in [1, grid]");
  expect_err(gen("{grid: 200, robots: 120, targets: 5, count: 1, seed: 1}"), k + "robots': must be <= 99 (got 120)");
  expect_err(gen("{targets: 0, count: 1, seed: 1}"), k + "targets': must be >= 1 (got 0)");
  expect_err(gen("{targets: 20000, count: 1, seed: 1}"), k + "targets': must be <= 10000 (got 20000)");
  expect_err(gen("{targets: 400, count: 1, seed: 1}"), k + "targets': more targets than free cells");
  expect_err(gen("{targets: 5, count: 0, seed: 1}"), k + "count': must be >= 1 (got 0)");
  expect_err(gen("{targets: 5, count: 2000000, seed: 1}"), k + "count': must be <= 1000000 (got 2000000)");
  expect_err(gen("{targets: 5, count: 1, seed: -1}"), k + "seed': must be >= 0 (got -1)");
  expect_err(gen("{targets: 5, count: 1}"), k + "seed': is required");
  expect_err(gen("{targets: 5, count: 1, seed: 1, sed: 2}"),
             k + "sed': unknown key (allowed here: count, grid, robots, seed, targets)");
  expect_err(gen("{targets: 5, count: 1, seed: 1}", "{grid_size: 1, robots: 4}"),
             "c.yaml: key 'factors.scenario_sets[0].generate.grid': must be >= 2 (got 1)");
  expect_err(gen("{targets: 5, count: 1, seed: 1}", "{grid_size: 19, robots: 200}"),
             "c.yaml: key 'factors.scenario_sets[0].generate.robots': must be <= 99 (got 200)");
  const Campaign c = parse_text(gen("{targets: 5, count: 2, seed: 3}", "{grid_size: 12, robots: 3}"));
  EXPECT_EQ(c.sets[0].source, "generate(grid=12 robots=3 targets=5 count=2 seed=3)");
  EXPECT_EQ(c.sets[0].scenarios.size(), 2u);
  // Without a base at all the generator's own defaults apply.
  std::string bare = gen("{targets: 5, count: 1, seed: 1}");
  bare.erase(bare.find("base:\n"), bare.find("factors:\n") - bare.find("base:\n"));
  EXPECT_EQ(parse_text(bare).sets[0].source, "generate(grid=19 robots=4 targets=5 count=1 seed=1)");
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
