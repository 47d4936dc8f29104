// The writers behind the output rule: what they do with a target they may use (a fresh one, an earlier
// one of theirs, one with --force), the atomic scratch writer, and the streamed run tables.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "mrtb/core/errors.hpp"
#include "mrtb/core/output_target.hpp"
#include "mrtb/sim/tables.hpp"

#include "safety/safety_util.hpp"
#include "support/test_util.hpp"

namespace fs = std::filesystem;
using namespace mrtb;

namespace {

using namespace mrtb::test::safety;
using mrtb::test::read_file_or_empty;

struct Ran {
  int rc;
  std::string err;
};
Ran run_mrtb(const fs::path& dir, std::vector<std::string> args) {
  args.insert(args.begin(), test::mrtb_tool());
  const std::string out = (dir / "stdout.txt").string(), err = (dir / "stderr.txt").string();
  const int rc = test::run_command(args, out, err);
  return {rc, read_file_or_empty(err)};
}

// Names in `dir` other than the given ones (what a writer left behind).
std::vector<std::string> others(const fs::path& dir, const std::vector<std::string>& expected) {
  std::vector<std::string> left;
  for (auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (std::find(expected.begin(), expected.end(), n) == expected.end()) left.push_back(n);
  }
  return left;
}

}  // namespace

// A trial's scratch files: a folder that is gone stays gone (an agent's late statistics file must not
// bring back a finished campaign run's work folder).
TEST(AtomicWriter, NeverCreatesAMissingFolderAndLeavesNoTemporaryFile) {
  const fs::path d = test::scratch_dir("mrtb-writers", "atomic");
  write_file_atomic((d / "a.yaml").string(), "one\n", kScratch);
  EXPECT_EQ(read_file_or_empty(d / "a.yaml"), "one\n");
  write_file_atomic((d / "a.yaml").string(), "two\n");
  EXPECT_EQ(read_file_or_empty(d / "a.yaml"), "two\n");
  fs::remove_all(d / "gone");
  EXPECT_THROW(write_file_atomic((d / "gone/agent_01.transport.yaml").string(), "x\n", kScratch), std::runtime_error);
  EXPECT_FALSE(fs::exists(d / "gone"));
  // A folder where the file should go: refused, and its temporary file does not stay.
  fs::create_directories(d / "dir.yaml/inside");
  EXPECT_THROW(write_file_atomic((d / "dir.yaml").string(), "x\n"), std::runtime_error);
  EXPECT_EQ(others(d, {"a.yaml", "dir.yaml"}), std::vector<std::string>{});
  fs::remove_all(d.parent_path());
}

// The run tables written a trial at a time hold what one Table of every row would (a column that first
// appears in a later trial pads the earlier rows; quoting as Table's).
TEST(TableFile, RowsStreamedATrialAtATimeEqualOneTable) {
  const fs::path d = test::scratch_dir("mrtb-writers", "tables");
  std::vector<Table> trials(3);
  trials[0].add_row({{"trial_id", "0"}, {"status", "ok"}});
  trials[0].add_row({{"trial_id", "0"}, {"status", "ok"}, {"note", "a, \"quoted\"\nline"}});
  trials[1].add_row({{"trial_id", "1"}, {"extra", "x"}, {"status", "error"}});
  trials[2].add_row({{"status", "ok"}, {"trial_id", "2"}});
  Table all;
  for (auto& t : trials) all.append(t);
  std::ostringstream want;
  all.write_csv(want);
  {
    TableFile f((d / "t.csv").string());
    for (auto& t : trials) f.append(t);
    f.finish(true);
  }
  EXPECT_EQ(read_file_or_empty(d / "t.csv"), want.str());
  {
    TableFile f((d / "none.csv").string());
    f.finish(true);
  }
  std::ostringstream empty;
  Table().write_csv(empty);
  EXPECT_EQ(read_file_or_empty(d / "none.csv"), empty.str());
  {
    TableFile f((d / "skipped.csv").string());
    f.finish(false);
  }
  EXPECT_FALSE(fs::exists(d / "skipped.csv"));
  EXPECT_EQ(others(d, {"t.csv", "none.csv"}), std::vector<std::string>{});
  fs::remove_all(d.parent_path());
}

// An earlier run folder is replaced; one mrtb did not write whole is not, --force or not (a one-line
// fake run.yaml is not enough for --force to delete the user's data beside it).
TEST(RunFolderMarker, OnlyAFolderMrtbWroteIsReplaced) {
  const fs::path d = test::scratch_dir("mrtb-writers", "marker");
  fs::copy_file(kScenarios, d / "s.csv");
  write(d / "c.yaml",
        "mission: {grid_size: 19, robots: 4, scenario_file: s.csv, num_trials: 1}\n"
        "allocator: {name: nearest, bundle_length: 3}\nchannel: {model: ideal}\ntestbed: {transport: inproc}\n");
  const std::string c = (d / "c.yaml").string(), out = (d / "out").string();
  ASSERT_EQ(run_mrtb(d, {"run", c, "--out", out, "--quiet"}).rc, 0);
  const std::string marker = read_file_or_empty(d / "out" / kFolderMarkerFile);
  EXPECT_EQ(marker.rfind("mrtb-folder 1 kind=run id=", 0), 0u) << marker;
  const std::string id = marker.substr(marker.find("id=") + 3, 32);
  EXPECT_NE(read_file_or_empty(d / "out/run.yaml").find("folder_id: " + id + "\n"), std::string::npos);
  ASSERT_EQ(run_mrtb(d, {"run", c, "--out", out, "--quiet"}).rc, 0) << "an earlier run folder is replaced";
  EXPECT_NE(read_file_or_empty(d / "out" / kFolderMarkerFile), marker) << "a new folder, a new id";
  // The marker copied into a folder of the user's: its run.yaml does not record that id.
  fs::create_directories(d / "mine");
  fs::copy_file(d / "out" / kFolderMarkerFile, d / "mine" / kFolderMarkerFile);
  write(d / "mine/run.yaml", "mrtb_version: 0.1.0\n");
  write(d / "mine/data.txt", "precious\n");
  for (bool force : {false, true}) {
    std::vector<std::string> a{"run", c, "--out", (d / "mine").string(), "--quiet"};
    if (force) a.push_back("--force");
    const Ran r = run_mrtb(d, a);
    EXPECT_EQ(r.rc, 2) << r.err;
    EXPECT_NE(r.err.find("marker does not match"), std::string::npos) << r.err;
    EXPECT_EQ(read_file_or_empty(d / "mine/data.txt"), "precious\n");
  }
  fs::remove_all(d.parent_path());
}

// The analysis folder: replaced when it is an earlier one; one holding a user's file only with --force.
TEST(AnalysisFolder, AnEarlierOneIsReplacedAUsersFileOnlyWithForce) {
  const fs::path d = test::scratch_dir("mrtb-writers", "analysis");
  fs::create_directories(d / "results");
  fs::copy_file(std::string(MRTB_SOURCE_DIR) + "/orchestrator/analysis/test/data/two_channel/system_performance.csv",
                d / "results/system_performance.csv");
  const std::vector<std::string> a{"analyze", (d / "results").string(), "--resamples", "20", "--reps", "1", "--folds",
                                   "2",       "--no-figures",           "--quiet"};
  ASSERT_EQ(run_mrtb(d, a).rc, 0);
  EXPECT_EQ(read_file_or_empty(d / "results/analysis" / kFolderMarkerFile).rfind("mrtb-folder 1 kind=analysis ", 0),
            0u);
  ASSERT_EQ(run_mrtb(d, a).rc, 0) << "the earlier analysis folder is replaced";
  write(d / "results/analysis/my_notes.md", "mine\n");
  const Ran r = run_mrtb(d, a);
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("also holds 'my_notes.md', which mrtb did not write"), std::string::npos) << r.err;
  EXPECT_EQ(read_file_or_empty(d / "results/analysis/my_notes.md"), "mine\n");
  std::vector<std::string> forced = a;
  forced.push_back("--force");
  EXPECT_EQ(run_mrtb(d, forced).rc, 0);
  EXPECT_FALSE(fs::exists(d / "results/analysis/my_notes.md"));
  EXPECT_EQ(others(d / "results", {"system_performance.csv", "analysis"}), std::vector<std::string>{});
  // An analysis folder of an mrtb before markers cannot be told from a user's: refused, --force or not.
  fs::remove(d / "results/analysis" / kFolderMarkerFile);
  const std::string report = read_file_or_empty(d / "results/analysis/report.md");
  for (const std::vector<std::string>& args : {a, forced}) {
    const Ran old = run_mrtb(d, args);
    EXPECT_EQ(old.rc, 2) << old.err;
    EXPECT_NE(old.err.find("it looks like an analysis folder of an older mrtb"), std::string::npos) << old.err;
    EXPECT_EQ(read_file_or_empty(d / "results/analysis/report.md"), report);
  }
  fs::remove_all(d.parent_path());
}

// File outputs: written when absent, refused when present, replaced with --force; nothing else left.
TEST(FileOutputs, WrittenWhenAbsentReplacedOnlyWithForce) {
  const fs::path d = test::scratch_dir("mrtb-writers", "files");
  const std::string csv = (d / "s.csv").string();
  ASSERT_EQ(run_mrtb(d, {"scenarios", "generate", "--count", "2", "--out", csv}).rc, 0);
  const std::string first = read_file_or_empty(csv);
  Ran r = run_mrtb(d, {"scenarios", "generate", "--count", "3", "--out", csv});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("scenario file " + csv + ": the file exists"), std::string::npos) << r.err;
  EXPECT_EQ(read_file_or_empty(csv), first);
  ASSERT_EQ(run_mrtb(d, {"scenarios", "generate", "--count", "3", "--out", csv, "--force"}).rc, 0);
  EXPECT_NE(read_file_or_empty(csv), first);
  // The picture, its data and its script; no log when gnuplot said nothing, no staging folder.
  write(d / "c.yaml",
        "mission: {grid_size: 19, robots: 4, scenario_file: s.csv, num_trials: 1}\n"
        "allocator: {name: nearest, bundle_length: 3}\nchannel: {model: ideal}\ntestbed: {transport: inproc}\n"
        "output: {event_log: true}\n");
  ASSERT_EQ(run_mrtb(d, {"run", (d / "c.yaml").string(), "--out", (d / "run").string(), "--quiet"}).rc, 0);
  const std::string trial = (d / "run/trials/trial_0").string();
  fs::create_directories(d / "pics");
  const std::string png = (d / "pics/p.png").string();
  r = run_mrtb(d, {"replay", trial, "--plot", png});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(others(d / "pics", {"p.png", "p.dat", "p.gp"}), std::vector<std::string>{});
  const std::string dat = read_file_or_empty(d / "pics/p.dat");
  r = run_mrtb(d, {"replay", trial, "--plot", png});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("picture " + png + ": the file exists"), std::string::npos) << r.err;
  write(d / "pics/p.dat", "changed\n");
  ASSERT_EQ(run_mrtb(d, {"replay", trial, "--plot", png, "--force"}).rc, 0);
  EXPECT_EQ(read_file_or_empty(d / "pics/p.dat"), dat);
  EXPECT_EQ(others(d / "pics", {"p.png", "p.dat", "p.gp"}), std::vector<std::string>{});
  fs::remove_all(d.parent_path());
}

// A finished campaign over DDS leaves no work folder behind, even when an agent's statistics file is
// written after its run was over.
TEST(CampaignOverDds, AFinishedCampaignLeavesNoWorkFolder) {
  ASSERT_TRUE(fs::exists(std::string(MRTB_BIN_DIR) + "/mrtb-agent")) << "build mrtb-world / mrtb-agent first";
  const fs::path d = test::scratch_dir("mrtb-writers", "dds-campaign");
  fs::copy_file(kScenarios, d / "s.csv");
  write(d / "c.yaml",
        "campaign: no-work-left\nbase:\n  mission: {grid_size: 19, robots: 4}\nfactors:\n"
        "  scenario_sets:\n    - {name: t10, file: s.csv, num_trials: 4}\n"
        "  allocators: [nearest]\n  bundle_lengths: [1, 3]\n  channels:\n    - {name: ideal, model: ideal}\n"
        "transport: dds\n");
  const Ran r = run_mrtb(
      d, {"campaign", (d / "c.yaml").string(), "--out", (d / "out").string(), "--jobs", "2", "--progress", "none"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(fs::exists(d / "out/manifest.yaml"));
  EXPECT_FALSE(fs::exists(d / "out/work"))
      << "left: " << (fs::exists(d / "out/work") ? others(d / "out/work", {}).front() : "");
  fs::remove_all(d.parent_path());
}
