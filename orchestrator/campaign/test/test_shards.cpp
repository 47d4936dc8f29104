// Shards hold whole scenarios: every run of one (scenario set, trial) in one shard, so that a shard is
// analysable alone; the shards merge to the unsharded tables; empty shards say so; striped journals of
// an older mrtb are not resumed as if they were the new kind.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "mrtb/campaign/campaign.hpp"
#include "mrtb/campaign/execute.hpp"
#include "mrtb/campaign/journal.hpp"
#include "mrtb/core/errors.hpp"

#include "support/campaign_util.hpp"

namespace fs = std::filesystem;
using namespace mrtb;
using namespace mrtb::campaign;
using namespace mrtb::test;

namespace {

// Three t10 scenarios and a generated set of two, two seeds: 5 scenarios of 2 x allocators x 2 B x 2
// channels runs each.
std::string two_set_yaml() {
  std::string y = campaign_yaml(3, "  seeds: [0, 7]\n");
  y.replace(y.find("  allocators"), 0,
            "    - {name: t5, generate: {grid: 19, robots: 4, targets: 5, count: 2, seed: 5}}\n");
  return y;
}

// "set/trial" of a run id "set/alloc/B/channel/sS/trialNNNN".
std::string scenario_of(const std::string& id) { return id.substr(0, id.find('/')) + id.substr(id.rfind('/')); }

int run_cmd(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

}  // namespace

TEST(CampaignShards, EveryScenarioIsInOneShardWithAllItsRuns) {
  Campaign c = parse_text(two_set_yaml());
  ASSERT_EQ(scenario_count(c), 5u);
  EXPECT_EQ(set_sizes(c), (std::vector<size_t>{3, 2}));
  const size_t per_scenario = c.size() / 5;
  for (int n : {1, 2, 3, 5, 8}) {
    std::map<std::string, std::set<int>> shards_of;  // scenario -> the shards holding one of its runs
    std::map<int, size_t> runs_in;
    for (const campaign::Run& r : c.runs)
      for (int i = 1; i <= n; ++i)
        if (in_shard(c, r.index, i, n)) {
          shards_of[scenario_of(r.id)].insert(i);
          ++runs_in[i];
          // The journal's way (from the set sizes alone) names the same shard.
          EXPECT_EQ(shard_of(r.index, c.size(), set_sizes(c), n), i) << r.id;
        }
    ASSERT_EQ(shards_of.size(), 5u) << n;
    for (auto& [sc, shards] : shards_of) EXPECT_EQ(shards.size(), 1u) << sc << " split over shards, N = " << n;
    size_t total = 0;
    for (auto& [i, k] : runs_in) {
      EXPECT_EQ(k % per_scenario, 0u) << "shard " << i << "/" << n << " holds part of a scenario";
      total += k;
    }
    EXPECT_EQ(total, c.size()) << n;
  }
  // Ordinal order: t10's trials 0..2, then t5's 0..1; scenario k in shard k mod N + 1.
  EXPECT_EQ(scenario_ordinal(0, c.size(), set_sizes(c)), 0u);
  EXPECT_EQ(scenario_ordinal(c.size() - 1, c.size(), set_sizes(c)), 4u);
  for (const campaign::Run& r : c.runs)
    EXPECT_EQ(scenario_ordinal(r.index, c.size(), set_sizes(c)), (r.set == 0 ? 0u : 3u) + r.scenario) << r.id;
}

TEST(CampaignShards, ShardsMergeToTheUnshardedTablesAndEmptyShardsFinish) {
  TempDir d;
  Campaign c = parse_text(two_set_yaml());
  run_campaign(c, quiet(d / "all"));
  const size_t per_scenario = c.size() / 5;
  std::vector<std::string> dirs;
  for (int i = 1; i <= 7; ++i) {  // shards 6 and 7 hold no scenario
    Options o = quiet(d / ("shard" + std::to_string(i)), 1);
    o.shard_i = i, o.shard_n = 7;
    Result r = run_campaign(c, o);
    ASSERT_TRUE(r.complete) << i;
    EXPECT_EQ(r.total, i <= 5 ? per_scenario : 0u) << i;
    EXPECT_EQ(r.failed, 0u);
    dirs.push_back(o.out_dir);
    // The header names what the shard was cut by.
    const std::string head = read(d / ("shard" + std::to_string(i) + "/journal.mrtbj")).substr(0, 200);
    EXPECT_NE(head.find(" shard=" + std::to_string(i) + "/7 shard_sets=3,2 "), std::string::npos) << head;
  }
  merge_shards(dirs, d / "merged");
  EXPECT_EQ(tables_of(d / "merged"), tables_of(d / "all"));
  // A missing shard is named by the shard that holds its runs.
  try {
    merge_shards({dirs[0], dirs[1], dirs[3], dirs[4], dirs[5], dirs[6]}, d / "bad");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("[shard 3/7]"), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find("[shard 1/7]"), std::string::npos) << e.what();
  }
}

TEST(CampaignShards, AShardIsAnalysableAlone) {
  ASSERT_TRUE(fs::exists(mrtb_bin())) << "build the mrtb tool first";
  TempDir d;
  write(d / "c.yaml", campaign_yaml(4));
  const std::string camp = mrtb_bin() + " campaign " + (d / "c.yaml") + " --transport inproc --progress none";
  ASSERT_EQ(run_cmd(camp + " --shard 1/2 --out " + (d / "s1") + " >/dev/null 2>&1"), 0);
  // Every condition of the shard's two scenarios is there: the analysis pairs them, no --drop-unpaired.
  ASSERT_EQ(run_cmd(mrtb_bin() + " analyze " + (d / "s1") + " --no-figures --resamples 200 --folds 2 --quiet 2>" +
                    (d / "err.txt")),
            0)
      << read(d / "err.txt");
  const std::string info = read(d / "s1/analysis/run_info.csv");
  EXPECT_NE(info.find("scenarios_t10,2"), std::string::npos) << info;
  const std::string refs = read(d / "s1/analysis/references.csv");
  EXPECT_EQ(refs.find(",NA,NA"), std::string::npos) << refs;
}

TEST(CampaignShards, AnEmptyShardSaysSoAndListsNothing) {
  ASSERT_TRUE(fs::exists(mrtb_bin())) << "build the mrtb tool first";
  TempDir d;
  write(d / "c.yaml", campaign_yaml(2));
  const std::string camp = mrtb_bin() + " campaign " + (d / "c.yaml") + " --transport inproc --progress none";
  ASSERT_EQ(run_cmd(camp + " --shard 4/5 --list >" + (d / "list.txt") + " 2>" + (d / "err.txt")), 0);
  EXPECT_EQ(read(d / "list.txt"), "");
  const std::string note = "shard 4/5 holds no runs: a shard holds whole scenarios and the campaign has 2 scenario(s), "
                           "so shards 3-5 of 5 are empty (use at most 2 shards)";
  EXPECT_NE(read(d / "err.txt").find(note), std::string::npos) << read(d / "err.txt");
  ASSERT_EQ(run_cmd(camp + " --shard 5/5 --out " + (d / "s5") + " >" + (d / "out.txt") + " 2>" + (d / "err.txt")), 0)
      << read(d / "err.txt");
  EXPECT_NE(read(d / "err.txt").find("shard 5/5 holds no runs"), std::string::npos) << read(d / "err.txt");
  EXPECT_NE(read(d / "out.txt").find(": 0 runs (0 ok, 0 failed;"), std::string::npos) << read(d / "out.txt");
  // A shard that holds runs says nothing of the kind.
  ASSERT_EQ(run_cmd(camp + " --shard 2/5 --list >/dev/null 2>" + (d / "err.txt")), 0);
  EXPECT_EQ(read(d / "err.txt"), "");
}

TEST(CampaignShards, AStripedJournalOfAnOlderMrtbIsNotResumed) {
  TempDir d;
  Campaign c = parse_text(campaign_yaml(3));
  Options o = quiet(d / "s1", 1);
  o.shard_i = 1, o.shard_n = 2;
  run_campaign(c, o);
  // The same journal as an older mrtb wrote it: no shard_sets, its shard striped by run index.
  std::string j = read(d / "s1/journal.mrtbj");
  const auto at = j.find(" shard_sets=3");
  ASSERT_NE(at, std::string::npos);
  j.erase(at, std::string(" shard_sets=3").size());
  JournalHeader h;
  ASSERT_TRUE(JournalHeader::parse(j.substr(0, j.find('\n')), h));
  EXPECT_TRUE(h.shard_sets.empty());
  EXPECT_EQ(h.shard_holding(2), 1);  // striped: index mod N
  EXPECT_EQ(h.shard_holding(3), 2);
  fs::remove(d / "s1/manifest.yaml");
  write(d / "s1/journal.mrtbj", j);
  try {
    run_campaign(c, o);
    FAIL() << "resumed a striped shard as a whole-scenario one";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("written by an mrtb before shards held whole scenarios"), std::string::npos)
        << e.what();
  }
}
