// Merged folders are first-class: a merged folder has its own journal, so it can be merged
// again (partial merges of some shards, then of the results) and resumed by `mrtb campaign --out`.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "mrtb/campaign/campaign.hpp"
#include "mrtb/campaign/execute.hpp"
#include "mrtb/campaign/journal.hpp"
#include "mrtb/core/errors.hpp"
#include "mrtb/netem/channel.hpp"
#include "mrtb/orchestrator/runner.hpp"
#include "mrtb/robot/allocator.hpp"

namespace fs = std::filesystem;
using namespace mrtb;
using namespace mrtb::campaign;

namespace {

struct Tmp {
  fs::path p;
  Tmp() {
    // A new private folder under TMPDIR (mkdtemp: never one another user planted).
    std::string t = (fs::temp_directory_path() / "mrtb-merge-again-XXXXXX").string();
    p = ::mkdtemp(t.data());
  }
  ~Tmp() {
    std::error_code ec;
    fs::remove_all(p, ec);
  }
  std::string operator/(const std::string& s) const { return (p / s).string(); }
};

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

std::map<std::string, std::string> tables(const std::string& dir) {
  std::map<std::string, std::string> m;
  for (auto* f : kTableFiles) m[f] = slurp((fs::path(dir) / f).string());
  return m;
}

// 2 trials x (up to) 3 allocators x B {1, 3} x 2 channels, in-process, retries 1.
Campaign small_campaign() {
  std::string allocs = "[";
  int n = 0;
  for (auto& a : allocator_names())
    if (a != "nearest" && n < 3) allocs += (n++ ? ", " : "") + a;
  if (n == 0) allocs += "nearest";
  allocs += "]";
  std::ostringstream y;
  y << "campaign: merge-again\n"
    << "base:\n  mission: {grid_size: 19, robots: 4}\n  shell: {blocked_goal_rule: legacy}\n"
    << "  caps: {max_events: 20000, max_stagnant_events: 2000}\n  seed: {base: 0, mode: per_trial}\n"
    << "factors:\n  scenario_sets:\n    - {name: t10, file: " << MRTB_SOURCE_DIR
    << "/configs/scenarios/known_visit_10target_300.csv, num_trials: 4}\n"  // four scenarios: every shard of 4 holds one
    << "  allocators: " << allocs << "\n  bundle_lengths: [1, 3]\n"
    << "  channels:\n    - {name: ideal, model: ideal}\n    - {name: bernoulli_0.25, model: bernoulli, p: 0.25}\n"
    << "retries: 1\ntransport: inproc\n";
  return parse_campaign(YAML::Load(y.str()), "merge-again.yaml", ".");
}

// In-process, except that every attempt of run `dead_index` fails (an exhausted run: 2 attempts).
class OneDeadRun final : public TrialRunner {
 public:
  OneDeadRun(const Campaign& c, size_t dead_index) : c_(c), dead_(c.runs[dead_index]) {}
  std::string transport() const override { return "inproc"; }
  TrialOutcome run(const RunConfig& cfg, const TrialSpec& spec, const std::string& w) override {
    const RunConfig& dc = run_config(c_, dead_);
    if (cfg.allocator.name == dc.allocator.name && cfg.allocator.bundle_length == dc.allocator.bundle_length &&
        netem::level_label(cfg.channel.loss) == netem::level_label(dc.channel.loss) &&
        spec.scenario.trial_id == c_.sets[dead_.set].scenarios[dead_.scenario].trial_id) {
      TrialOutcome o;
      o.status = TrialStatus::Error;
      o.error = "injected failure";
      return o;
    }
    return inner_.run(cfg, spec, w);
  }

 private:
  const Campaign& c_;
  const Run& dead_;
  InprocRunner inner_;
};

Options opts(const std::string& out, const Campaign& c, size_t dead, int shard_i = 1, int shard_n = 1) {
  Options o;
  o.out_dir = out;
  o.jobs = 1;
  o.progress = ProgressMode::None;
  o.transport = "inproc";
  o.shard_i = shard_i;
  o.shard_n = shard_n;
  o.runner_factory = [&c, dead] { return std::make_unique<OneDeadRun>(c, dead); };
  return o;
}

std::map<size_t, int> attempts_per_run(const std::string& dir) {
  std::map<size_t, int> n;
  for (auto& r : read_journal((fs::path(dir) / kJournalFile).string()).records) ++n[r.index];
  return n;
}

}  // namespace

// Shards 1+2 and 3+4 of 4 merged partially, the two partial merges merged again: the unsharded tables,
// and a journal with every attempt (the dead run's two) of every run.
TEST(MergeAgain, PartialMergesMergeToTheUnshardedTables) {
  Tmp d;
  Campaign c = small_campaign();
  const size_t dead = 5;
  ASSERT_TRUE(run_campaign(c, opts(d / "all", c, dead)).complete);
  std::vector<std::string> sh;
  for (int i = 1; i <= 4; ++i) {
    sh.push_back(d / ("shard" + std::to_string(i)));
    ASSERT_TRUE(run_campaign(c, opts(sh.back(), c, dead, i, 4)).complete);
  }
  // Without --partial, two of four shards are refused as before.
  EXPECT_THROW(merge_shards({sh[0], sh[1]}, d / "a"), InputError);
  std::string summary;
  merge_shards({sh[0], sh[1]}, d / "a", &summary, true);
  EXPECT_NE(summary.find("partial"), std::string::npos) << summary;
  merge_shards({sh[2], sh[3]}, d / "b", nullptr, true);
  YAML::Node ma = YAML::LoadFile(d / "a/manifest.yaml");
  EXPECT_FALSE(ma["complete"].as<bool>());
  EXPECT_TRUE(ma["partial"].as<bool>());
  EXPECT_EQ(ma["counts"]["runs"].as<size_t>() + ma["missing_runs"].as<size_t>(), c.size());
  ASSERT_TRUE(fs::exists(d / "a/journal.mrtbj"));

  merge_shards({d / "a", d / "b"}, d / "merged");
  EXPECT_EQ(tables(d / "merged"), tables(d / "all"));
  YAML::Node m = YAML::LoadFile(d / "merged/manifest.yaml");
  EXPECT_TRUE(m["complete"].as<bool>());
  EXPECT_FALSE(m["partial"]);
  EXPECT_EQ(m["shards"].size(), 4u);  // provenance: the four shards behind the two inputs
  EXPECT_EQ(m["failures"].size(), 1u);
  EXPECT_EQ(m["failures"][0]["attempts"].as<int>(), 2);
  JournalContents jc = read_journal(d / "merged/journal.mrtbj");
  EXPECT_EQ(jc.header.fingerprint, c.fingerprint);
  EXPECT_EQ(jc.header.shard_n, 1);
  EXPECT_EQ(jc.valid_end, jc.file_size);
  EXPECT_EQ(attempts_per_run(d / "merged"), attempts_per_run(d / "all"));
  EXPECT_EQ(m["counts"]["attempts"].as<size_t>(), c.size() + 1);

  // A merged folder merges on its own again (same tables), and a merge run twice into the same folder works.
  merge_shards({d / "merged"}, d / "again");
  EXPECT_EQ(tables(d / "again"), tables(d / "all"));
  merge_shards({d / "a", d / "b"}, d / "merged");
  EXPECT_EQ(tables(d / "merged"), tables(d / "all"));
  // Overlap between a merged folder and one of its shards is still refused.
  try {
    merge_shards({d / "merged", sh[2]}, d / "bad");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("overlapping"), std::string::npos) << e.what();
  }
}

// `mrtb campaign CAMPAIGN --out MERGED` resumes a merged folder: nothing already done runs again (not
// even the exhausted run), and a partial merge runs exactly its missing runs.
TEST(MergeAgain, MergedFoldersResume) {
  Tmp d;
  Campaign c = small_campaign();
  const size_t dead = 2;
  ASSERT_TRUE(run_campaign(c, opts(d / "all", c, dead)).complete);
  std::vector<std::string> sh;
  for (int i = 1; i <= 3; ++i) {
    sh.push_back(d / ("shard" + std::to_string(i)));
    ASSERT_TRUE(run_campaign(c, opts(sh.back(), c, dead, i, 3)).complete);
  }
  merge_shards(sh, d / "merged");
  const std::string journal_before = slurp(d / "merged/journal.mrtbj");
  Result r = run_campaign(c, opts(d / "merged", c, dead));
  ASSERT_TRUE(r.complete);
  EXPECT_EQ(r.ran, 0u);
  EXPECT_EQ(r.attempts, 0u);
  EXPECT_EQ(r.done_before, c.size());
  EXPECT_EQ(r.failed, 1u);
  EXPECT_EQ(slurp(d / "merged/journal.mrtbj"), journal_before);
  EXPECT_EQ(tables(d / "merged"), tables(d / "all"));

  // Partial: shard 2 of 3 only; resuming runs the other two shards' runs, each once.
  merge_shards({sh[1]}, d / "part", nullptr, true);
  const size_t have = attempts_per_run(d / "part").size();
  Result p = run_campaign(c, opts(d / "part", c, dead));
  ASSERT_TRUE(p.complete);
  EXPECT_EQ(p.done_before, have);
  EXPECT_EQ(p.ran, c.size() - have);
  EXPECT_EQ(tables(d / "part"), tables(d / "all"));
  EXPECT_EQ(attempts_per_run(d / "part"), attempts_per_run(d / "all"));
  // The resumed folder is a finished campaign folder: it merges again.
  merge_shards({d / "part"}, d / "part-merged");
  EXPECT_EQ(tables(d / "part-merged"), tables(d / "all"));
}

// A finished folder whose journal grew after its manifest was written (resumed, not finished again)
// is refused; so is a merge that would replace another campaign's journal.
TEST(MergeAgain, StaleManifestAndForeignOutputJournalAreRefused) {
  Tmp d;
  Campaign c = small_campaign();
  std::vector<std::string> sh;
  for (int i = 1; i <= 2; ++i) {
    sh.push_back(d / ("shard" + std::to_string(i)));
    ASSERT_TRUE(run_campaign(c, opts(sh.back(), c, 0, i, 2)).complete);
  }
  merge_shards(sh, d / "merged");
  // The exhausted run 0 (shard 1) got another attempt that is not final: the journal has one more record.
  {
    JournalContents jc = read_journal(sh[0] + "/journal.mrtbj");
    RunRecord extra = jc.records.front();
    extra.attempt = 3;
    JournalContents existing;
    JournalWriter w(sh[0] + "/journal.mrtbj", jc.header, existing);
    w.append_sync(encode_run(extra));
  }
  try {
    merge_shards(sh, d / "m2");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("resumed after it finished"), std::string::npos) << e.what();
  }
  // Output folder holding a journal with runs the inputs do not have.
  try {
    merge_shards({sh[1]}, d / "merged", nullptr, true);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("would replace"), std::string::npos) << e.what();
  }
  EXPECT_EQ(read_journal(d / "merged/journal.mrtbj").records.size(), c.size() + 1);
}

// The same through the tool: `mrtb merge --partial`, `mrtb merge merged-a merged-b`, and
// `mrtb campaign FILE --out merged` running nothing.
TEST(MergeAgain, ThroughTheCommandLine) {
  const std::string mrtb = std::string(MRTB_BIN_DIR) + "/mrtb";
  ASSERT_TRUE(fs::exists(mrtb)) << "build the mrtb tool first";
  Tmp d;
  std::ofstream(d / "c.yaml") << "campaign: cli-merge\n"
                              << "base:\n  mission: {grid_size: 19, robots: 4}\n  shell: {blocked_goal_rule: legacy}\n"
                              << "  seed: {base: 0, mode: per_trial}\n"
                              << "factors:\n  scenario_sets:\n    - {name: t10, file: " << MRTB_SOURCE_DIR
                              << "/configs/scenarios/known_visit_10target_300.csv, num_trials: 3}\n"
                              << "  allocators: [nearest]\n  bundle_lengths: [1, 2]\n"
                              << "  channels:\n    - {name: ideal, model: ideal}\n"
                              << "transport: inproc\n";
  auto sh = [&](const std::string& args, const std::string& log) {
    return std::system((mrtb + " " + args + " > " + d / log + " 2>&1").c_str());
  };
  ASSERT_EQ(sh("campaign " + d / "c.yaml" + " --out " + d / "all" + " --progress none", "all.txt"), 0);
  for (int i = 1; i <= 3; ++i) {
    const std::string s = std::to_string(i);
    ASSERT_EQ(sh("campaign " + d / "c.yaml" + " --shard " + s + "/3 --out " + d / ("s" + s) + " --progress none",
                 "s" + s + ".txt"),
              0);
  }
  EXPECT_NE(sh("merge " + d / "s1" + " --out " + d / "a", "a0.txt"), 0);  // two shards missing
  EXPECT_NE(slurp(d / "a0.txt").find("--partial"), std::string::npos) << slurp(d / "a0.txt");
  ASSERT_EQ(sh("merge " + d / "s1" + " --out " + d / "a --partial", "a.txt"), 0) << slurp(d / "a.txt");
  ASSERT_EQ(sh("merge " + d / "s2 " + d / "s3" + " --out " + d / "b --partial", "b.txt"), 0) << slurp(d / "b.txt");
  ASSERT_EQ(sh("merge " + d / "a " + d / "b" + " --out " + d / "merged", "m.txt"), 0) << slurp(d / "m.txt");
  EXPECT_EQ(tables(d / "merged"), tables(d / "all"));
  ASSERT_EQ(sh("campaign " + d / "c.yaml" + " --out " + d / "merged" + " --progress none", "r.txt"), 0)
      << slurp(d / "r.txt");
  EXPECT_NE(slurp(d / "r.txt").find("(6 ok, 0 failed; 6 from earlier sessions, 0 run now"), std::string::npos)
      << slurp(d / "r.txt");
  EXPECT_EQ(tables(d / "merged"), tables(d / "all"));
}
