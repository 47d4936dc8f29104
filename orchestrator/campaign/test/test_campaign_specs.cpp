// Allocator levels as named specs (docs/campaigns.md "Allocator levels"): two parameter sets of one
// plugin compared in one campaign, a bound-free level run once per scenario and reported by `mrtb
// analyze` as a baseline, bad specs refused in one line, and bare-name campaigns as before specs.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>

#include "mrtb/campaign/campaign.hpp"
#include "mrtb/campaign/execute.hpp"
#include "mrtb/core/csv.hpp"
#include "mrtb/core/errors.hpp"
#include "mrtb/core/sha256.hpp"

#include "support/campaign_util.hpp"
#include "support/test_util.hpp"

namespace fs = std::filesystem;
using namespace mrtb;
using namespace mrtb::campaign;
using namespace mrtb::test;

namespace {

// A campaign of two generated scenarios, B {1, 3}, two channels, with `allocators` as written.
std::string spec_yaml(const std::string& allocators, const std::string& name = "specs") {
  return "campaign: " + name +
         "\n"
         "base:\n  mission: {grid_size: 19, robots: 4}\n"
         "  caps: {max_events: 20000, max_stagnant_events: 2000}\n"
         "factors:\n"
         "  scenario_sets:\n    - {name: t10, generate: {targets: 10, count: 3, seed: 5}}\n"
         "  allocators: " +
         allocators +
         "\n"
         "  bundle_lengths: [1, 3]\n"
         "  channels:\n    - {name: ideal, model: ideal}\n    - {name: bernoulli_0.25, model: bernoulli, p: 0.25}\n"
         "retries: 0\ntransport: inproc\n";
}

const std::string kTwoGreedy = std::string("[acbba, {label: greedy-30, name: plugin, plugin: ") + GREEDY_PLUGIN +
                               ", params: {claim_timeout_s: 30}}, {label: greedy-90, name: plugin, plugin: " +
                               GREEDY_PLUGIN + ", params: {claim_timeout_s: 90, tie_break: random}}]";

// The error `text` (file c.yaml) loads with; "" when it loads.
std::string error_of(const std::string& text) {
  try {
    parse_text(text);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// The values of column `col` in the CSV `text`, one per data row.
std::vector<std::string> column(const std::string& text, const std::string& col) {
  std::istringstream in(text);
  std::vector<std::string> fields, out;
  size_t line = 0;
  if (!read_csv_record(in, fields, line)) return out;
  size_t k = std::find(fields.begin(), fields.end(), col) - fields.begin();
  if (k == fields.size()) return out;
  while (read_csv_record(in, fields, line))
    if (fields.size() > k) out.push_back(fields[k]);
  return out;
}

// FNV-1a of the run ids, one a line (what `mrtb campaign --list` prints after the indices).
std::string ids_hash(const Campaign& c) {
  std::string all;
  for (const auto& r : c.runs) all += r.id + "\n";
  return hex16(campaign::fnv1a64(all.data(), all.size()));
}

}  // namespace

// The shipped study and CI campaigns (bare names only) keep their fingerprints and run ids: the values
// are those of the release before allocator specs (journal headers and `mrtb campaign --list`).
TEST(CampaignSpecs, BareNameCampaignsAreUnchanged) {
  const std::string dir = std::string(MRTB_SOURCE_DIR) + "/configs/campaigns/";
  Campaign study = load_campaign(dir + "bundle-length-study.yaml");
  EXPECT_FALSE(study.allocator_specs);
  EXPECT_EQ(study.fingerprint, "bbaa30cfd0d8a0da");
  ASSERT_EQ(study.size(), 12600u);
  EXPECT_EQ(study.runs.back().id, "t20/hipc/B12/bernoulli_0.25/s0/trial0024");
  EXPECT_EQ(ids_hash(study), "0c6a3a46ea101d75");
  Campaign ci = load_campaign(dir + "ci-small.yaml");
  EXPECT_EQ(ci.fingerprint, "055f60386ab1c63e");
  EXPECT_EQ(ids_hash(ci), "88e3bb63838d3611");
  // no spec, no label columns
  for (const auto& [k, v] : run_meta_for(ci, ci.runs.front()).extra) {
    EXPECT_NE(k, "allocator_label");
    EXPECT_NE(k, "bundle");
  }
  EXPECT_NE(ci.resolved.find("allocators: [acbba, pi, hipc]"), std::string::npos) << ci.resolved;
}

TEST(CampaignSpecs, SpecsAreInTheFingerprint) {
  Campaign c = parse_text(spec_yaml(kTwoGreedy));
  ASSERT_TRUE(c.allocator_specs);
  ASSERT_EQ(c.allocators, (std::vector<std::string>{"acbba", "greedy-30", "greedy-90"}));
  EXPECT_EQ(c.allocator_levels[1].cfg.name, "plugin");
  EXPECT_EQ(c.allocator_levels[1].cfg.params.at("claim_timeout_s"), "30");
  EXPECT_EQ(c.allocator_levels[2].cfg.params.at("tie_break"), "random");
  EXPECT_EQ(c.allocator_levels[2].cfg.params.at("protect_claims"), "false");  // the plugin's default, resolved
  EXPECT_NE(c.resolved.find("label: greedy-30"), std::string::npos) << c.resolved;
  EXPECT_NE(c.resolved.find("plugin_sha256: " + c.allocator_levels[1].cfg.plugin_sha256), std::string::npos);
  EXPECT_EQ(c.resolved.find(fs::path(GREEDY_PLUGIN).parent_path().string()), std::string::npos)
      << "no absolute plugin path in the definition";
  // one param changed: another campaign; the same text: the same one
  std::string other = kTwoGreedy;
  other.replace(other.find("claim_timeout_s: 90"), 19, "claim_timeout_s: 91");
  EXPECT_NE(parse_text(spec_yaml(other)).fingerprint, c.fingerprint);
  EXPECT_EQ(parse_text(spec_yaml(kTwoGreedy)).fingerprint, c.fingerprint);
  // a label renamed: another campaign
  std::string renamed = kTwoGreedy;
  renamed.replace(renamed.find("greedy-90"), 9, "greedy-91");
  EXPECT_NE(parse_text(spec_yaml(renamed)).fingerprint, c.fingerprint);
  // the run ids carry the label, the condition its section
  EXPECT_EQ(c.runs[2 * 2 * 3].id, "t10/greedy-30/B1/ideal/s0/trial0000");
  EXPECT_EQ(run_config(c, c.runs[2 * 2 * 3]).allocator.params.at("claim_timeout_s"), "30");
  EXPECT_EQ(run_config(c, c.runs[2 * 2 * 3]).allocator.bundle_length, 1);
}

// Two parameter sets of one plugin side by side, in-process: both in every table under their labels.
TEST(CampaignSpecs, TwoParameterSetsOfOnePluginRunInOneCampaign) {
  TempDir d;
  Campaign c = parse_text(spec_yaml(kTwoGreedy));
  ASSERT_EQ(c.size(), 3u * 2 * 2 * 3);  // allocators x B x channels x scenarios
  Result r = run_campaign(c, quiet(d / "out"));
  ASSERT_TRUE(r.complete);
  EXPECT_EQ(r.ok, c.size());
  for (auto* t : kTableFiles) {
    const std::string text = read(d / ("out/" + std::string(t)));
    if (text.empty()) continue;  // a table without rows (no drop trace)
    const auto labels = column(text, "allocator_label");
    ASSERT_FALSE(labels.empty()) << t;
    const std::set<std::string> seen(labels.begin(), labels.end());
    EXPECT_EQ(seen, (std::set<std::string>{"acbba", "greedy-30", "greedy-90"})) << t;
  }
  const std::string sys = read(d / "out/system_performance.csv");
  const auto labels = column(sys, "allocator_label"), algs = column(sys, "algorithm"),
             conds = column(sys, "condition_id");
  ASSERT_EQ(labels.size(), c.size());
  for (size_t i = 0; i < labels.size(); ++i) {
    EXPECT_EQ(algs[i], labels[i] == "acbba" ? "ACBBA" : "GREEDY") << i;
    EXPECT_EQ(conds[i].rfind(labels[i] + "_h", 0), 0u) << conds[i];
  }
  for (const auto& b : column(sys, "bundle")) EXPECT_EQ(b, "bound");
}

// A spec's plugin rebuilt between two sessions (its file's bytes changed: trailing bytes, so that it
// still loads): the resume is refused naming the level, its file and both hashes, and not the other
// spec whose plugin is unchanged; a merge of shards run with the two builds names them likewise. The
// sessions after the rebuild are `mrtb` processes (a process loads a plugin file once).
TEST(CampaignSpecs, ARebuiltSpecPluginIsNamedByResumeAndMerge) {
  TempDir d;
  const std::string lib = d / "libgreedy-a.so", kept = d / "libgreedy-b.so";
  fs::copy_file(GREEDY_PLUGIN, lib);
  fs::copy_file(GREEDY_PLUGIN, kept);
  const std::string allocs = "[{label: greedy-30, name: plugin, plugin: " + lib +
                             ", params: {claim_timeout_s: 30}}, {label: greedy-90, name: plugin, plugin: " + kept +
                             ", params: {claim_timeout_s: 90}}]";
  write(d / "c.yaml", spec_yaml(allocs));
  const Campaign before = parse_text(spec_yaml(allocs));
  const std::string was = before.allocator_levels[0].cfg.plugin_sha256;
  ASSERT_EQ(was, sha256_hex(read(lib)));
  Options s1 = quiet(d / "s1");
  s1.shard_n = 2;
  ASSERT_TRUE(run_campaign(before, s1).complete);
  EXPECT_NE(read(d / "s1/journal.mrtbj").find("spec_plugins=greedy-30:" + was + ",greedy-90:"), std::string::npos);
  std::ofstream(lib, std::ios::binary | std::ios::app) << "rebuilt";
  const std::string now = sha256_hex(read(lib));
  ASSERT_NE(now, was);
  auto camp = [&](const std::string& shard, const std::string& out) {
    return run_command({mrtb_bin(), "campaign", d / "c.yaml", "--shard", shard, "--out", d / out, "--progress", "none"},
                       d / "campaign.out", d / "campaign.err");
  };
  ASSERT_EQ(camp("1/2", "s1"), 2) << read(d / "campaign.err");
  const std::string msg = read(d / "campaign.err");
  EXPECT_NE(msg.find("'greedy-30' (" + lib + "): sha256 " + was + " in the journal, " + now + " loaded now"),
            std::string::npos)
      << msg;
  EXPECT_EQ(msg.find("greedy-90"), std::string::npos) << msg;
  // the other shard runs with the new build; merging the two is refused, naming the level and both builds
  ASSERT_EQ(camp("2/2", "s2"), 0) << read(d / "campaign.err");
  ASSERT_EQ(run_command({mrtb_bin(), "merge", d / "s1", d / "s2", "--out", d / "merged"}, d / "merge.out",
                        d / "merge.err"),
            2)
      << read(d / "merge.err");
  EXPECT_NE(read(d / "merge.err").find("'greedy-30': sha256 " + was + " in " + d / "s1" + ", " + now + " in " + d / "s2"),
            std::string::npos)
      << read(d / "merge.err");
  EXPECT_FALSE(fs::exists(d / "merged"));
}

// bundle: none runs once per scenario, channel and seed; `mrtb analyze` reports it as a baseline.
TEST(CampaignSpecs, BoundFreeLevelRunsOncePerScenarioAndIsABaseline) {
  TempDir d;
  const std::string allocs = std::string("[acbba, {label: greedy, name: plugin, plugin: ") + GREEDY_PLUGIN +
                             ", bundle: none}, {label: near, name: nearest, bundle: none}]";
  Campaign c = parse_text(spec_yaml(allocs));
  // acbba: 2 B x 2 channels x 3 scenarios; each bound-free level: 2 channels x 3 scenarios
  ASSERT_EQ(c.size(), 12u + 6 + 6);
  std::map<std::string, int> runs;
  for (const auto& r : c.runs) {
    ++runs[c.allocators[r.alloc]];
    if (c.allocator_levels[r.alloc].bound_free) {
      EXPECT_EQ(run_config(c, r).allocator.bundle_length, kBoundFreeB) << r.id;
      EXPECT_NE(r.id.find("/B1/"), std::string::npos) << r.id;
    }
  }
  EXPECT_EQ(runs["acbba"], 12);
  EXPECT_EQ(runs["greedy"], 6);
  EXPECT_EQ(runs["near"], 6);
  EXPECT_NE(c.resolved.find("bundle: none"), std::string::npos);
  // scenario shards still hold whole scenarios
  for (const auto& r : c.runs)
    EXPECT_EQ(scenario_ordinal(r.index, c.size(), set_sizes(c)), r.scenario) << r.id;
  Result res = run_campaign(c, quiet(d / "out"));
  ASSERT_TRUE(res.complete);
  EXPECT_EQ(res.ok, c.size());
  const std::string sys = read(d / "out/system_performance.csv");
  const auto labels = column(sys, "allocator_label"), bundle = column(sys, "bundle");
  ASSERT_EQ(labels.size(), c.size());
  for (size_t i = 0; i < labels.size(); ++i) EXPECT_EQ(bundle[i], labels[i] == "acbba" ? "bound" : "none") << i;

  ASSERT_EQ(run_command({mrtb_bin(), "analyze", d / "out", "--resamples", "200", "--reps", "2", "--quiet"},
                        d / "analyze.out", d / "analyze.err"),
            0)
      << read(d / "analyze.err");
  const std::string report = read(d / "out/analysis/report.md");
  EXPECT_NE(report.find("## Baselines: bound-free allocators"), std::string::npos) << report;
  EXPECT_NE(report.find("| t10 | greedy | ideal | 3 |"), std::string::npos) << report;
  EXPECT_NE(report.find("| t10 | near | bernoulli_0.25 | 3 |"), std::string::npos) << report;
  const std::string base = read(d / "out/analysis/baselines.csv");
  EXPECT_EQ(std::count(base.begin(), base.end(), '\n'), 1 + 2 * 2) << base;  // header, 2 levels x 2 channels
  // no Q(B) or reference of a bound-free level
  for (auto* f : {"q_values.csv", "references.csv"}) {
    const auto allocs_seen = column(read(d / ("out/analysis/" + std::string(f))), "allocator");
    ASSERT_FALSE(allocs_seen.empty()) << f;
    for (const auto& a : allocs_seen) EXPECT_EQ(a, "acbba") << f;
  }
  EXPECT_EQ(read(d / "analyze.err").find("empty y range"), std::string::npos) << read(d / "analyze.err");
}

// A bad spec: one line naming the file, the line, the key under factors.allocators[i] and the reason.
TEST(CampaignSpecs, BadSpecsAreOneLineErrorsNamingTheKey) {
  auto expect = [](const std::string& allocs, const std::string& key, const std::string& reason) {
    const std::string e = error_of(spec_yaml(allocs));
    ASSERT_FALSE(e.empty()) << allocs;
    EXPECT_NE(e.find("c.yaml:8: key '" + key + "'"), std::string::npos) << e;
    EXPECT_NE(e.find(reason), std::string::npos) << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  };
  const std::string g = GREEDY_PLUGIN;
  expect("[acbba, {name: nearest}]", "factors.allocators[1].label", "is required");
  expect("[acbba, {label: acbba, name: nearest}]", "factors.allocators[1].label", "duplicate level 'acbba'");
  expect("[{label: a, name: plugin, plugin: " + g + "}, {label: a, name: nearest}]", "factors.allocators[1].label",
         "duplicate level 'a'");
  expect("[acbba, {label: 'x y', name: nearest}]", "factors.allocators[1].label", "must be letters");
  expect("[acbba, {label: n, name: nearest, colour: red}]", "factors.allocators[1].colour", "unknown key");
  expect("[acbba, {label: n, name: auction9}]", "factors.allocators[1].name", "unknown allocator 'auction9'");
  expect("[acbba, {label: g, name: plugin, plugin: " + g + ", params: {claim_timeout_s: -1}}]",
         "factors.allocators[1].params", "claim_timeout_s: must be > 0");
  expect("[acbba, {label: g, name: plugin, plugin: " + g + ", params: {bogus: 1}}]", "factors.allocators[1].params",
         "unknown");
  expect("[acbba, {label: g, name: plugin}]", "factors.allocators[1].plugin", "is required");
  expect("[acbba, {label: g, name: hipc, plugin: " + g + "}]", "factors.allocators[1].name", "must be plugin");
  expect("[acbba, {label: n, name: nearest, bundle: 3}]", "factors.allocators[1].bundle", "must be none");
  expect("[acbba, {label: n, name: nearest, bundle_length: 3}]", "factors.allocators[1].bundle_length",
         "campaign factor");
  // the CLI: exit 2 and the one line
  TempDir d;
  write(d / "bad.yaml", spec_yaml("[acbba, {name: nearest}]"));
  ASSERT_EQ(run_command({mrtb_bin(), "campaign", d / "bad.yaml", "--progress", "none", "--out", d / "out"},
                        d / "o.txt", d / "e.txt"),
            2);
  const std::string err = read(d / "e.txt");
  EXPECT_NE(err.find(d / "bad.yaml:8: key 'factors.allocators[1].label': is required"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_FALSE(fs::exists(d / "out"));
}

// The shipped example of specs: three levels at every B and a bound-free baseline.
TEST(CampaignSpecs, ShippedExampleLoads) {
  Campaign c = load_campaign(std::string(MRTB_SOURCE_DIR) + "/configs/campaigns/allocator-specs.yaml");
  EXPECT_EQ(c.allocators, (std::vector<std::string>{"acbba", "acbba-c3", "hipc", "nearest"}));
  EXPECT_EQ(c.size(), 10u * 3 * 2 * 2 + 10 * 2);
  EXPECT_EQ(run_config(c, c.runs[40]).allocator.max_candidate_cells, 3) << c.runs[40].id;
  EXPECT_EQ(c.runs.back().id, "t10/nearest/B1/bernoulli_0.25/s0/trial0009");
}

// The short form (a `plugin` level from base.allocator) still works beside specs.
TEST(CampaignSpecs, BasePluginLevelBesideSpecs) {
  const std::string y = spec_yaml(std::string("[plugin, {label: greedy-90, name: plugin, plugin: ") + GREEDY_PLUGIN +
                                  ", params: {claim_timeout_s: 90}}]");
  std::string with_base = y;
  with_base.replace(with_base.find("  caps:"), 0,
                    std::string("  allocator: {plugin: ") + GREEDY_PLUGIN + ", params: {claim_timeout_s: 45}}\n");
  Campaign c = parse_text(with_base);
  ASSERT_EQ(c.allocators, (std::vector<std::string>{"plugin", "greedy-90"}));
  EXPECT_EQ(run_config(c, c.runs.front()).allocator.params.at("claim_timeout_s"), "45");
  EXPECT_EQ(run_config(c, c.runs.back()).allocator.params.at("claim_timeout_s"), "90");
  EXPECT_NE(error_of(y).find("needs base.allocator.plugin"), std::string::npos) << error_of(y);
}
