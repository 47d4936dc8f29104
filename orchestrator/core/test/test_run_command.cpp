// `mrtb run` and `mrtb scenarios` as a user runs them: exit statuses, the run folder, output safety.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "mrtb/core/errors.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/orchestrator/run_folder.hpp"

#include "config_test_util.hpp"
#include "support/test_util.hpp"

using namespace mrtb;
using namespace mrtb::config_test;
namespace fs = std::filesystem;

namespace {
// Every file under `root` with its contents (a snapshot to prove nothing was touched).
std::map<std::string, std::string> snapshot(const fs::path& root) {
  std::map<std::string, std::string> m;
  std::error_code ec;
  if (fs::is_regular_file(root)) {
    std::ifstream f(root);
    m[""].assign((std::istreambuf_iterator<char>(f)), {});
    return m;
  }
  if (!fs::is_directory(root)) return m;
  for (auto& e : fs::recursive_directory_iterator(root, ec)) {
    std::string rel = fs::relative(e.path(), root).string();
    if (e.is_regular_file()) {
      std::ifstream f(e.path());
      m[rel].assign((std::istreambuf_iterator<char>(f)), {});
    } else {
      m[rel] = "<dir>";
    }
  }
  return m;
}
}  // namespace

TEST(RunCommand, BadConfigExitsTwoAndWritesNothing) {
  TempDir d;
  std::string out = (d.p / "out").string();
  std::string y = kBase + "output:\n  dir: " + out + "\n";
  y.replace(y.find("robots: 4"), 9, "robots: 40");
  std::string cfg = d.write("bad.yaml", y);
  std::string cmd =
      std::string(MRTB_BIN_DIR) + "/mrtb run " + cfg + " --transport inproc >/dev/null 2>" + (d.p / "err.txt").string();
  int rc = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(rc));
  EXPECT_EQ(WEXITSTATUS(rc), 2);
  EXPECT_FALSE(fs::exists(out));
  std::ifstream ef(d.p / "err.txt");
  std::string err((std::istreambuf_iterator<char>(ef)), {});
  EXPECT_NE(err.find("bad.yaml:3: key 'mission.robots'"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;  // one line
}

TEST(RunCommand, InprocRunWritesTheRunFolder) {
  TempDir d;
  std::string out = (d.p / "out").string();
  std::string cfg = d.write("ok.yaml", kBase + "output:\n  dir: " + out + "\n");
  std::string cmd = std::string(MRTB_BIN_DIR) + "/mrtb run " + cfg + " --transport inproc --quiet >/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  for (auto f : {"config_used.yaml", "run.yaml", "trial_summary.csv", "system_performance.csv", "robot_performance.csv",
                 "target_performance.csv"})
    EXPECT_TRUE(fs::exists(fs::path(out) / f)) << f;
  // config_used.yaml is a loadable, fully resolved config
  auto c = load_run_config((fs::path(out) / "config_used.yaml").string());
  EXPECT_EQ(c.allocator.name, "nearest");
  EXPECT_EQ(c.testbed.transport, Transport::Inproc);
}

TEST(RunFolder, StagingFolderOfAKilledRunIsRemovedByTheNextRun) {
  TempDir d;
  const fs::path stale = d.p / ".out.tmp-999999999";  // no such pid
  fs::create_directories(stale / "trials");
  const fs::path live = d.p / (".out.tmp-" + std::to_string(::getppid()));  // a live process's
  fs::create_directories(live);
  std::string out = (d.p / "out").string();
  std::string cfg = d.write("ok.yaml", kBase + "output:\n  dir: " + out + "\n");
  ASSERT_EQ(
      std::system((std::string(MRTB_BIN_DIR) + "/mrtb run " + cfg + " --transport inproc --quiet >/dev/null").c_str()),
      0);
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_TRUE(fs::exists(live));  // another live run's staging folder is left alone
  EXPECT_TRUE(fs::exists(fs::path(out) / "system_performance.csv"));
}

// `mrtb run --out P` never deletes a user's file or folder. Each case prepares P, runs
// with --out P (and with --force), and checks the exit status and that a refused P is untouched.
TEST(RunCommand, OutputFolderSafetyTable) {
  enum class Want { Written, Refused };
  struct Case {
    const char* name;
    std::function<void(const fs::path&)> prepare;
    Want plain, forced;
    const char* message;  // part of the refusal message
  };
  // An earlier run folder is one mrtb wrote: made by a run into it.
  auto earlier_run = [](const fs::path& p) {
    TempDir src;
    ASSERT_EQ(run_mrtb(src, src.write("ok.yaml", kBase) + " --out " + p.string()).rc, 0);
  };
  const std::vector<Case> cases = {
      {"absent", [](const fs::path&) {}, Want::Written, Want::Written, ""},
      {"empty folder", [](const fs::path& p) { fs::create_directories(p); }, Want::Written, Want::Written, ""},
      {"earlier run folder", earlier_run, Want::Written, Want::Written, ""},
      {"earlier run folder with a user's file",
       [&](const fs::path& p) {
         earlier_run(p);
         std::ofstream(p / "notes.txt") << "keep\n";
       },
       Want::Refused, Want::Written, "holds 'notes.txt', which mrtb did not write"},
      {"foreign folder",
       [](const fs::path& p) {
         fs::create_directories(p);
         std::ofstream(p / "d.txt") << "keep\n";
       },
       Want::Refused, Want::Refused, "not an mrtb run folder"},
      {"foreign folder with a run.yaml of its own",
       [](const fs::path& p) {
         fs::create_directories(p);
         std::ofstream(p / "run.yaml") << "jobs: [build]\n";
       },
       Want::Refused, Want::Refused, "not an mrtb run folder"},
      {"a user's data beside a one-line run.yaml like mrtb's",
       [](const fs::path& p) {
         fs::create_directories(p);
         std::ofstream(p / "run.yaml") << "mrtb_version: 0.1.0\n";
         std::ofstream(p / "data.txt") << "keep\n";
       },
       Want::Refused, Want::Refused, "cannot be told from a user's folder"},
      {"a marker that run.yaml does not confirm",
       [&](const fs::path& p) {
         earlier_run(p);
         std::ofstream(p / "run.yaml") << "mrtb_version: 0.1.0\nfolder_id: 0123456789abcdef0123456789abcdef\n";
       },
       Want::Refused, Want::Refused, "marker does not match what the folder holds"},
      {"an analysis folder",
       [](const fs::path& p) {
         fs::create_directories(p);
         std::ofstream(p / ".mrtb-folder") << "mrtb-folder 1 kind=analysis id=0123456789abcdef0123456789abcdef\n";
         std::ofstream(p / "report.md") << "keep\n";
       },
       Want::Refused, Want::Refused, "it is an mrtb analysis folder, not a run folder"},
      {"regular file", [](const fs::path& p) { std::ofstream(p) << "keep\n"; }, Want::Refused, Want::Refused,
       "it is a file, not a folder"},
      {"symbolic link to a folder",
       [](const fs::path& p) {
         fs::create_directories(p.string() + "-target");
         fs::create_directory_symlink(p.string() + "-target", p);
       },
       Want::Refused, Want::Refused, "symbolic link"},
  };
  for (bool force : {false, true}) {
    for (auto& c : cases) {
      TempDir d;
      const fs::path out = d.p / "out";
      c.prepare(out);
      const auto before = snapshot(out);
      const bool was_link = fs::is_symlink(out);
      std::string cfg = d.write("ok.yaml", kBase);
      RunResult r = run_mrtb(d, cfg + " --out " + out.string() + (force ? " --force" : ""));
      const Want want = force ? c.forced : c.plain;
      const std::string label = std::string(c.name) + (force ? " (--force)" : "");
      if (want == Want::Written) {
        EXPECT_EQ(r.rc, 0) << label << ": " << r.err;
        EXPECT_TRUE(fs::exists(out / "system_performance.csv")) << label;
        EXPECT_FALSE(fs::exists(out / "notes.txt")) << label;
      } else {
        EXPECT_EQ(r.rc, 2) << label << ": " << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << label << ": " << r.err;  // one line
        EXPECT_NE(r.err.find("--out: output folder " + out.string() + ": "), std::string::npos)
            << label << ": " << r.err;
        EXPECT_NE(r.err.find(c.message), std::string::npos) << label << ": " << r.err;
        EXPECT_EQ(fs::is_symlink(out), was_link) << label;
        EXPECT_EQ(snapshot(out), before) << label << ": touched";
        for (auto& e : fs::directory_iterator(d.p))  // no staging or .old folder left behind
          EXPECT_EQ(e.path().filename().string().find(".out"), std::string::npos) << label << ": " << e.path();
      }
    }
  }
}

TEST(RunCommand, OutputDirKeyIsNamedAndAFileUnderAFileIsRefused) {
  TempDir d;
  std::ofstream(d.p / "plain") << "keep\n";
  std::string cfg = d.write("ok.yaml", kBase + "output:\n  dir: " + (d.p / "plain").string() + "\n");
  RunResult r = run_mrtb(d, cfg);
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("ok.yaml: key 'output.dir': output folder "), std::string::npos) << r.err;
  RunResult r2 = run_mrtb(d, cfg + " --out " + (d.p / "plain/sub").string());
  EXPECT_EQ(r2.rc, 2) << r2.err;
  EXPECT_NE(r2.err.find("is not a folder"), std::string::npos) << r2.err;
  std::ifstream f(d.p / "plain");
  std::string text((std::istreambuf_iterator<char>(f)), {});
  EXPECT_EQ(text, "keep\n");
}

TEST(RunCommand, RerunIntoItsOwnRunFolderReplacesIt) {
  TempDir d;
  const fs::path out = d.p / "out";
  std::string cfg = d.write("ok.yaml", kBase);
  ASSERT_EQ(run_mrtb(d, cfg + " --out " + out.string()).rc, 0);
  ASSERT_EQ(run_mrtb(d, cfg + " --out " + out.string()).rc, 0) << "a second run into the same folder";
  EXPECT_TRUE(fs::exists(out / "run.yaml"));
}

// Sizes past the bounds are one-line input errors (exit 2), never an exhausted memory (a grid of
// 100000 once ended in std::bad_alloc).
TEST(ScenariosCommand, SizeBoundsAreInputErrors) {
  TempDir d;
  struct Case {
    std::string args, error;
  };
  const std::vector<Case> cases = {
      {"generate --grid 100000", "--grid: must be in [2, 1000] (got 100000)"},
      {"generate --grid 19 --targets 400", "--targets: more targets than free cells"},
      {"generate --count 2000000000", "--count: must be in [1, 1000000]"},
      {"check x.csv --grid 50000", "--grid: must be in [2, 1000] (got 50000)"},
  };
  for (auto& c : cases) {
    std::string cmd =
        std::string(MRTB_BIN_DIR) + "/mrtb scenarios " + c.args + " >/dev/null 2>" + (d.p / "err.txt").string();
    int rc = std::system(cmd.c_str());
    std::ifstream ef(d.p / "err.txt");
    std::string err((std::istreambuf_iterator<char>(ef)), {});
    ASSERT_TRUE(WIFEXITED(rc)) << c.args;
    EXPECT_EQ(WEXITSTATUS(rc), 2) << c.args << ": " << err;
    EXPECT_NE(err.find(c.error), std::string::npos) << c.args << ": " << err;
  }
}

// The trial selection on the command line: a count that is not >= 1, a negative first row, or rows past
// the end of the scenario file are one-line errors naming the option (they were ignored, or fewer
// trials ran silently).
TEST(RunCommand, TrialSelectionOutOfRangeIsAnErrorNamingTheOption) {
  TempDir d;
  std::string cfg = d.write("ok.yaml", kBase);
  struct Case {
    std::string args, error;
  };
  const std::string out = " --out " + (d.p / "out").string();
  const std::vector<Case> cases = {
      {"--num-trials 0" + out, "--num-trials: must be in [1, 1000000] (got 0)"},
      {"--num-trials -1" + out, "--num-trials: must be in [1, 1000000] (got -1)"},
      {"--first-trial -1" + out, "--first-trial: must be >= 0 (got -1)"},
      {"--first-trial 298 --num-trials 5" + out, "--num-trials: 5 trials from row 298 go past the last row of"},
      {"--first-trial 400" + out, "--first-trial: 400 is past the last row of"},
      {"--out ''", "--out: output folder '': the path is empty"},  // not output.dir
  };
  for (auto& c : cases) {
    RunResult r = run_mrtb(d, cfg + " " + c.args);
    EXPECT_EQ(r.rc, 2) << c.args << ": " << r.err;
    EXPECT_NE(r.err.find(c.error), std::string::npos) << c.args << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << c.args << ": " << r.err;
    EXPECT_FALSE(fs::exists(d.p / "out")) << c.args;
  }
  EXPECT_EQ(run_mrtb(d, cfg + " --first-trial 298 --num-trials 2" + out).rc, 0);
}

// A scenario header is bounded: 200,000 columns are refused in one line before any row is parsed.
TEST(ScenariosCommand, AHeaderWithTooManyColumnsIsRefused) {
  TempDir d;
  std::string header = "trial_id";
  for (int k = 1; k <= 100000; ++k) header += ",target" + std::to_string(k) + "_x,target" + std::to_string(k) + "_y";
  const std::string file = d.write("wide.csv", header + "\n0,3,3\n");
  std::string cmd = test::mrtb_tool() + " scenarios check " + file + " >/dev/null 2>" + (d.p / "err.txt").string();
  const int rc = std::system(cmd.c_str());
  std::ifstream ef(d.p / "err.txt");
  std::string err((std::istreambuf_iterator<char>(ef)), {});
  ASSERT_TRUE(WIFEXITED(rc));
  EXPECT_EQ(WEXITSTATUS(rc), 2) << err;
  EXPECT_NE(err.find("wide.csv:1: header has 200001 columns, more than 20100"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
}

// run.yaml comes from yaml-cpp's emitter: a config path with a colon and an error text with quotes,
// a colon and a newline read back exactly as written.
TEST(RunFolder, RunYamlRoundTripsAwkwardPathsAndErrors) {
  RunConfig cfg;
  cfg.source_file = "/nonexistent/odd: dir/it's \"here\"/cfg.yaml";
  RunRecord rec;
  rec.started = "2026-01-01T00:00:00Z";
  rec.finished = "2026-01-01T00:00:01Z";
  rec.transport = "dds";
  rec.trials.push_back({0, 42, "ok", ""});
  rec.trials.push_back({7, 18446744073709551615ULL, "error", "agent 01 said \"no\": it's broken\nsecond line: {x}"});
  const YAML::Node y = YAML::Load(run_yaml(cfg, rec));
  EXPECT_EQ(y["config_file"].as<std::string>(), cfg.source_file);
  EXPECT_EQ(y["transport"].as<std::string>(), "dds");
  ASSERT_EQ(y["trials"].size(), 2u);
  EXPECT_EQ(y["trials"][0]["seed"].as<uint64_t>(), 42u);
  EXPECT_FALSE(y["trials"][0]["error"]);
  EXPECT_EQ(y["trials"][1]["trial_id"].as<int>(), 7);
  EXPECT_EQ(y["trials"][1]["seed"].as<uint64_t>(), 18446744073709551615ULL);
  EXPECT_EQ(y["trials"][1]["status"].as<std::string>(), "error");
  EXPECT_EQ(y["trials"][1]["error"].as<std::string>(), rec.trials[1].error);
  EXPECT_EQ(y["exit_status"].as<int>(), 3);
}

// `mrtb run` prints its summary table's header line before the trials' rows (it was built, never printed).
TEST(RunCommand, PrintsTheSummaryTableHeader) {
  TempDir d;
  std::string out = (d.p / "out").string();
  std::string cfg = d.write("ok.yaml", kBase + "output:\n  dir: " + out + "\n");
  const std::string txt = (d.p / "stdout.txt").string();
  ASSERT_EQ(std::system((std::string(MRTB_BIN_DIR) + "/mrtb run " + cfg + " --transport inproc > " + txt).c_str()), 0);
  std::ifstream f(txt);
  std::string first;
  std::getline(f, first);
  EXPECT_EQ(first.rfind("trial  status", 0), 0u) << first;
  EXPECT_NE(first.find("J_sum"), std::string::npos) << first;
  // the vocabulary of mrtb replay: published messages, their copies on links, the copies dropped
  EXPECT_NE(first.find("published   copies  dropped"), std::string::npos) << first;
  std::string row;
  std::getline(f, row);
  std::istringstream cols(row);
  std::vector<long> v;
  std::string id, status;
  cols >> id >> status;
  for (long x; cols >> x;) v.push_back(x);
  ASSERT_EQ(v.size(), 6u) << row;  // J_sum J_max events published copies dropped
  EXPECT_GE(v[4], v[5]) << "dropped copies are among the copies: " << row;
}

TEST(RunCommand, EveryProgramPrintsTheSameVersionLine) {
  auto version_of = [](const std::string& prog) {
    std::string out;
    FILE* p = ::popen((std::string(MRTB_BIN_DIR) + "/" + prog + " --version 2>&1").c_str(), "r");
    if (!p) return out;
    char b[256];
    for (size_t n; (n = std::fread(b, 1, sizeof b, p)) > 0;) out.append(b, n);
    ::pclose(p);
    return out;
  };
  const std::string mrtb = version_of("mrtb");
  EXPECT_EQ(mrtb.rfind("mrtb ", 0), 0u) << mrtb;
  EXPECT_EQ(version_of("mrtb-world"), mrtb);
  EXPECT_EQ(version_of("mrtb-agent"), mrtb);
}

// mrtb-world and mrtb-agent have one mode, the session's: the options of a trial run by arguments and
// files are unknown to them (one line, exit 2, before anything starts), and the world needs its
// control channel.
TEST(RunCommand, TheTestbedProcessesRefuseTheOptionsOfAnotherMode) {
  auto run = [](const std::string& prog, const std::string& args) {
    std::string out;
    FILE* p = ::popen((std::string(MRTB_BIN_DIR) + "/" + prog + " " + args + " 2>&1").c_str(), "r");
    if (!p) return std::make_pair(-1, out);
    char b[256];
    for (size_t n; (n = std::fread(b, 1, sizeof b, p)) > 0;) out.append(b, n);
    const int st = ::pclose(p);
    return std::make_pair(WIFEXITED(st) ? WEXITSTATUS(st) : -1, out);
  };
  const std::string common = "--trial /nonexistent/trial.yaml --run-id 1 --domain 0";
  EXPECT_EQ(run("mrtb-world", common + " --session-ctl-fd 3 --outcome o.yaml"),
            std::make_pair(2, std::string("mrtb-world: unknown option --outcome (see mrtb-world --help)\n")));
  EXPECT_EQ(run("mrtb-world", common + " --session-ctl-fd 3 --timing t.yaml"),
            std::make_pair(2, std::string("mrtb-world: unknown option --timing (see mrtb-world --help)\n")));
  EXPECT_EQ(run("mrtb-world", common),
            std::make_pair(2, std::string("mrtb-world: --session-ctl-fd is required (see mrtb-world --help)\n")));
  EXPECT_EQ(run("mrtb-agent", common + " --robot 0 --session"),
            std::make_pair(2, std::string("mrtb-agent: unknown option --session (see mrtb-agent --help)\n")));
  EXPECT_EQ(run("mrtb-agent", common + " --robot 0 --crash-at-event 3"),
            std::make_pair(2, std::string("mrtb-agent: unknown option --crash-at-event (see mrtb-agent --help)\n")));
}

TEST(RunCommand, AReplayTraceThatMissesSelectedTrialsIsExit2BeforeAnyTrialRuns) {
  TempDir d;
  const std::string bin = std::string(MRTB_BIN_DIR) + "/mrtb";
  const std::string rec = d.write("rec.yaml", kBase + "  trace: true\n");  // trials 0 and 1 recorded
  ASSERT_EQ(std::system((bin + " run " + rec + " --transport inproc --quiet --out " + (d.p / "rec").string() +
                         " >/dev/null 2>&1")
                            .c_str()),
            0);
  const std::string rep = d.write("rep.yaml", R"(mission: {grid_size: 19, robots: 4, scenario_file: s.csv, num_trials: 4}
allocator: {name: nearest, bundle_length: 3}
channel: {model: replay, trace_file: rec/drop_trace.csv}
)");
  const std::string txt = (d.p / "out.txt").string();
  const int rc = std::system((bin + " run " + rep + " --transport inproc --out " + (d.p / "out").string() + " > " +
                              txt + " 2>&1")
                                 .c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 2);
  std::ifstream f(txt);
  std::stringstream ss;
  ss << f.rdbuf();
  EXPECT_NE(ss.str().find("rep.yaml: key 'channel.trace_file': the trace "), std::string::npos) << ss.str();
  EXPECT_NE(ss.str().find("has no record of 2 of the 4 selected trials (trial 2, 3)"), std::string::npos) << ss.str();
  EXPECT_FALSE(fs::exists(d.p / "out"));  // nothing ran
  // the trials it covers run
  EXPECT_EQ(std::system((bin + " run " + rep + " --num-trials 2 --transport inproc --quiet --out " +
                         (d.p / "out").string() + " >/dev/null 2>&1")
                            .c_str()),
            0);
}
