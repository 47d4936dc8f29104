// Campaigns and runs over DDS: SIGINT stops a campaign or a run cleanly without orphaned processes,
// and a real agent crash is recorded and retried. The campaign module's own tests are in
// orchestrator/campaign/test.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <thread>

#include "mrtb/campaign/campaign.hpp"
#include "mrtb/campaign/execute.hpp"
#include "mrtb/campaign/journal.hpp"
#include "mrtb/testbed/runner.hpp"
#include "support/campaign_util.hpp"

namespace fs = std::filesystem;
using namespace mrtb;
using namespace mrtb::campaign;
using namespace mrtb::test;

namespace {

// Testbed processes (mrtb-world / mrtb-agent) whose arguments name a path under `dir`.
std::vector<std::string> testbed_processes_under(const std::string& dir) {
  return mrtb::dds::find_testbed_processes(fs::absolute(dir).lexically_normal().string());
}

}  // namespace

// SIGINT over DDS (one signal design for every transport): the runs in flight are aborted and their
// processes torn down, the journal is synced, exit 130; a second session completes the campaign with
// every run recorded once and the in-process tables.
TEST(CampaignKill, SigintOverDdsStopsCleanlyWithoutOrphansAndResumes) {
  ASSERT_TRUE(fs::exists(mrtb_bin())) << "build the mrtb tool first";
  ASSERT_TRUE(fs::exists(std::string(MRTB_BIN_DIR) + "/mrtb-agent")) << "build mrtb-world / mrtb-agent first";
  TempDir d;
  std::string y = campaign_yaml(20, "", "[3]");
  write(d / "c.yaml", y);
  Campaign c = load_campaign(d / "c.yaml");
  run_campaign(c, quiet(d / "ref"));
  const std::string journal = d / "out/journal.mrtbj";
  pid_t pid = spawn({mrtb_bin(), "campaign", d / "c.yaml", "--out", d / "out", "--transport", "dds", "--jobs", "2",
                     "--progress", "lines"},
                    d / "log.txt");
  // A few runs recorded (one record is some hundred bytes), runs in flight: interrupt.
  ASSERT_TRUE(wait_for_journal(pid, journal, 3000))
      << "the campaign finished before the signal: " << read(d / "log.txt");
  ::kill(pid, SIGINT);
  EXPECT_EQ(wait_exit(pid), 130) << read(d / "log.txt");
  EXPECT_NE(read(d / "log.txt").find("resume"), std::string::npos) << read(d / "log.txt");
  EXPECT_TRUE(testbed_processes_under(d.p.string()).empty()) << testbed_processes_under(d.p.string()).front();
  JournalContents mid = read_journal(journal);
  EXPECT_EQ(mid.valid_end, mid.file_size);  // synced, nothing torn
  EXPECT_GT(mid.records.size(), 0u);
  EXPECT_LT(mid.records.size(), c.size());
  for (auto& r : mid.records)
    EXPECT_EQ(r.status, "ok") << r.run_id << ": " << r.error;  // aborted runs are not failures
  Options o = quiet(d / "out");
  Result r = run_campaign(c, o);
  ASSERT_TRUE(r.complete);
  EXPECT_EQ(r.done_before, mid.records.size());
  JournalContents jc = read_journal(journal);
  std::map<size_t, int> n;
  for (auto& rec : jc.records) ++n[rec.index];
  EXPECT_EQ(n.size(), c.size());
  for (auto& [i, k] : n) EXPECT_EQ(k, 1) << "run " << i << " recorded " << k << " times";
  EXPECT_EQ(tables_of(d / "out"), tables_of(d / "ref"));
}

// SIGINT to `mrtb run` over DDS: the trial in flight is aborted, its processes end, no run folder (and
// no staging folder) is left, exit 130.
TEST(RunKill, SigintOverDdsExits130WithoutOrphansOrFolders) {
  ASSERT_TRUE(fs::exists(mrtb_bin())) << "build the mrtb tool first";
  TempDir d;
  pid_t pid = spawn({mrtb_bin(), "run", std::string(MRTB_SOURCE_DIR) + "/configs/default.yaml", "--transport", "dds",
                     "--num-trials", "300", "--out", d / "run"},
                    d / "log.txt");
  // Two trials printed: the testbed is running trials.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(300);
  bool exited = false;
  while (std::chrono::steady_clock::now() < deadline) {
    const std::string log = read(d / "log.txt");
    size_t lines = size_t(std::count(log.begin(), log.end(), '\n'));
    if (lines >= 3) break;  // the header and two trials
    int st;
    if (::waitpid(pid, &st, WNOHANG) == pid) {
      exited = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_FALSE(exited) << read(d / "log.txt");
  ::kill(pid, SIGINT);
  EXPECT_EQ(wait_exit(pid), 130) << read(d / "log.txt");
  EXPECT_NE(read(d / "log.txt").find("interrupted"), std::string::npos) << read(d / "log.txt");
  EXPECT_TRUE(testbed_processes_under(d.p.string()).empty()) << testbed_processes_under(d.p.string()).front();
  EXPECT_FALSE(fs::exists(d / "run"));
  for (auto& e : fs::directory_iterator(d.p))
    EXPECT_EQ(e.path().filename().string().find(".run.tmp-"), std::string::npos) << e.path();
}

// Over DDS: an agent process really crashes (the DDS runner's crash test hook) on the first attempt
// of one run; the campaign records it, retries, and ends with the in-process results.
TEST(CampaignDds, AgentCrashIsRecordedAndRetried) {
  ASSERT_TRUE(fs::exists(std::string(MRTB_BIN_DIR) + "/mrtb-agent")) << "build mrtb-world / mrtb-agent first";
  TempDir d;
  std::string y = campaign_yaml(2, "", "[3]");
  y.replace(y.find("  allocators: " + alloc_list()), ("  allocators: " + alloc_list()).size(),
            "  allocators: " + alloc_list(1));
  Campaign c = parse_text(y);
  ASSERT_EQ(c.size(), 4u);
  run_campaign(c, quiet(d / "ref"));
  const std::string victim = c.runs[1].id;
  auto attempts = std::make_shared<std::atomic<int>>(0);
  Options o = quiet(d / "out", 2);
  o.transport = "dds";
  o.runner_factory = [&]() -> std::unique_ptr<TrialRunner> {
    struct Crashy final : TrialRunner {
      std::shared_ptr<std::atomic<int>> n;
      mrtb::dds::DdsRunner normal;
      explicit Crashy(std::shared_ptr<std::atomic<int>> n_) : n(std::move(n_)) {}
      std::string transport() const override { return "dds"; }
      TrialOutcome run(const RunConfig& cfg, const TrialSpec& s, const std::string& w) override {
        const bool is_victim = s.scenario.trial_id == 1 && netem::model_name(cfg.channel.loss) == "ideal";
        if (is_victim && n->fetch_add(1) == 0) {
          // agent_01 aborts at its first wake among the first events (the event number it gets first
          // depends on the scenario, so try the first few).
          for (long e = 0; e < 12; ++e) {
            mrtb::dds::DdsRunnerOptions x;
            x.crash_agent = 1;
            x.crash_at_event = e;
            mrtb::dds::DdsRunner crash(x);
            TrialOutcome o = crash.run(cfg, s, w);
            if (o.status != TrialStatus::Completed) return o;
          }
          ADD_FAILURE() << "could not make agent_01 crash";
        }
        return normal.run(cfg, s, w);
      }
    };
    return std::make_unique<Crashy>(attempts);
  };
  Result r = run_campaign(c, o);
  ASSERT_TRUE(r.complete);
  EXPECT_EQ(r.failed, 0u);
  EXPECT_EQ(r.ok, 4u);
  JournalContents jc = read_journal(d / "out/journal.mrtbj");
  std::vector<std::string> st;
  std::string err;
  for (auto& rec : jc.records)
    if (rec.run_id == victim) {
      st.push_back(rec.status);
      if (rec.status != "ok") err = rec.error;
    }
  EXPECT_EQ(st, (std::vector<std::string>{"error", "ok"}));
  EXPECT_FALSE(err.empty());
  std::cout << "recorded crash reason: " << err << "\n";
  EXPECT_EQ(tables_of(d / "out"), tables_of(d / "ref"));
  EXPECT_TRUE(fs::exists(d / ("out/work/1-a1")));   // the failed attempt's process logs are kept
  EXPECT_FALSE(fs::exists(d / ("out/work/1-a2")));  // a successful attempt's are removed
}
