// A campaign's journal and output folder: journal damage is reported, never silent, and a foreign
// folder or a file is never written into.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <filesystem>
#include <string>
#include <vector>

#include "mrtb/campaign/campaign.hpp"
#include "mrtb/campaign/execute.hpp"
#include "mrtb/campaign/journal.hpp"
#include "mrtb/core/errors.hpp"

#include "support/campaign_util.hpp"
#include "support/test_util.hpp"

namespace fs = std::filesystem;
using namespace mrtb;
using namespace mrtb::campaign;
using namespace mrtb::test;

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
