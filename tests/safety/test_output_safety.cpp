// Every command that writes output, run as a user types it (the built `mrtb` in a subprocess), against
// the same decoys at its target: a file, a foreign folder, a symbolic link to a file, one to a folder,
// a dangling one, a target under a file, an empty path, the command's input, and a folder holding the
// input. Each
// must be refused with exit status 2 and one line naming the path and the reason, and nothing in the
// sandbox may change (byte for byte, links and all; no staging or temporary file left behind).
//
// MRTB_TEST_MRTB=/path/to/mrtb runs the table against another build of the tool (test_util.hpp).
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "safety/safety_util.hpp"
#include "support/test_util.hpp"

namespace fs = std::filesystem;

namespace {

using namespace mrtb::test::safety;
using mrtb::test::read_file_or_empty;

std::string mrtb_under_test() { return mrtb::test::mrtb_tool(); }

// Everything under `root` as lstat sees it: kind, mode, a link's target, a file's bytes.
std::map<std::string, std::string> snapshot(const fs::path& root) {
  std::map<std::string, std::string> m;
  std::function<void(const fs::path&)> walk = [&](const fs::path& dir) {
    for (auto& e : fs::directory_iterator(dir)) {
      const std::string rel = fs::relative(e.path(), root).string();
      struct stat st {};
      ::lstat(e.path().c_str(), &st);
      const std::string mode = " mode " + std::to_string(st.st_mode & 07777);
      if (S_ISLNK(st.st_mode))
        m[rel] = "link -> " + fs::read_symlink(e.path()).string();
      else if (S_ISDIR(st.st_mode)) {
        m[rel] = "folder" + mode;
        walk(e.path());
      } else
        m[rel] = "file" + mode + ": " + read_file_or_empty(e.path());
    }
  };
  walk(root);
  return m;
}

std::string run_config(const std::string& extra = "") {
  return "mission: {grid_size: 19, robots: 4, scenario_file: s.csv, num_trials: 1}\n"
         "allocator: {name: nearest, bundle_length: 3}\nchannel: {model: bernoulli, p: 0.25}\n"
         "testbed: {transport: inproc}\n" +
         extra;
}

std::string campaign_text() {
  return "campaign: decoys\nbase:\n  mission: {grid_size: 19, robots: 4}\nfactors:\n"
         "  scenario_sets:\n    - {name: t10, file: s.csv, num_trials: 1}\n"
         "  allocators: [nearest]\n  bundle_lengths: [1]\n  channels:\n    - {name: ideal, model: ideal}\n"
         "transport: inproc\n";
}

// What the decoys need that is made once by the tool under test: a finished campaign (merge's input)
// and a trial's event log (replay's input).
struct Fixtures {
  fs::path dir;
  Fixtures() {
    dir = fs::temp_directory_path() / ("mrtb-safety-fixtures-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    fs::copy_file(kScenarios, dir / "s.csv");
    write(dir / "c.yaml", run_config("output: {event_log: true}\n"));
    write(dir / "campaign.yaml", campaign_text());
    const std::string m = mrtb_under_test();
    const std::string log = (dir / "log.txt").string();
    if (mrtb::test::run_command({m, "run", (dir / "c.yaml").string(), "--out", (dir / "run").string(), "--quiet"}, log,
                                log) != 0 ||
        mrtb::test::run_command(
            {m, "campaign", (dir / "campaign.yaml").string(), "--out", (dir / "shard").string(), "--progress", "none"},
            log, log) != 0)
      throw std::runtime_error("fixtures: " + read_file_or_empty(log));
  }
  ~Fixtures() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  fs::path event_log() const { return dir / "run/trials/trial_0/events.csv"; }
  fs::path shard() const { return dir / "shard"; }
};

const Fixtures& fixtures() {
  static const Fixtures f;
  return f;
}

// One command that writes. setup() fills the sandbox's input folder IN (named in.png: a folder with
// the picture's extension, so that replay --plot IN is about the folder, not the extension); args()
// is the command line for a target.
struct Writer {
  std::string name;
  std::string leaf;          // the target's name in the sandbox
  bool file_target = false;  // writes a file (else a folder)
  bool has_force = false;
  std::string fixed_target;  // the target is not the user's to name (relative to IN): analyze's default
  std::string input;         // a path under IN the command reads ("" = none: no input decoys)
  std::function<void(const fs::path& in)> setup;
  std::function<std::vector<std::string>(const fs::path& in, const fs::path& target)> args;
};

std::vector<Writer> writers() {
  const std::string m = mrtb_under_test();
  auto run_inputs = [](const fs::path& in) {
    fs::copy_file(kScenarios, in / "s.csv");
    write(in / "c.yaml", run_config());
  };
  auto results = [](const fs::path& in) {
    fs::create_directories(in / "results");
    fs::copy_file(std::string(MRTB_SOURCE_DIR) + "/orchestrator/analysis/test/data/two_channel/system_performance.csv",
                  in / "results/system_performance.csv");
  };
  auto analyze = [m](const fs::path& in, const std::vector<std::string>& out) {
    std::vector<std::string> a{m, "analyze", (in / "results").string()};
    a.insert(a.end(), out.begin(), out.end());
    for (const char* f : {"--resamples", "20", "--reps", "1", "--folds", "2", "--no-figures", "--quiet"})
      a.push_back(f);
    return a;
  };
  std::vector<Writer> w;
  w.push_back({"run --out", "out", false, true, "", "c.yaml", run_inputs, [=](const fs::path& in, const fs::path& t) {
                 return std::vector<std::string>{m, "run", (in / "c.yaml").string(), "--out", t.string(), "--quiet"};
               }});
  w.push_back(
      {"run (output.dir)", "out", false, true, "", "c.yaml", run_inputs, [=](const fs::path& in, const fs::path& t) {
         write(in / "c.yaml", run_config("output: {dir: '" + t.string() + "'}\n"));
         return std::vector<std::string>{m, "run", (in / "c.yaml").string(), "--quiet"};
       }});
  w.push_back({"campaign --out", "out", false, false, "", "campaign.yaml",
               [](const fs::path& in) {
                 fs::copy_file(kScenarios, in / "s.csv");
                 write(in / "campaign.yaml", campaign_text());
               },
               [=](const fs::path& in, const fs::path& t) {
                 return std::vector<std::string>{
                     m, "campaign", (in / "campaign.yaml").string(), "--out", t.string(), "--progress", "none"};
               }});
  w.push_back({"merge --out", "out", false, false, "", "shard",
               [](const fs::path& in) { fs::copy(fixtures().shard(), in / "shard", fs::copy_options::recursive); },
               [=](const fs::path& in, const fs::path& t) {
                 return std::vector<std::string>{m, "merge", (in / "shard").string(), "--out", t.string()};
               }});
  w.push_back({"analyze --out", "out", false, true, "", "results", results, [=](const fs::path& in, const fs::path& t) {
                 return analyze(in, {"--out", t.string()});
               }});
  w.push_back({"analyze (default RESULTS/analysis)", "", false, true, "results/analysis", "", results,
               [=](const fs::path& in, const fs::path&) { return analyze(in, {}); }});
  w.push_back({"replay --plot", "pic.png", true, true, "", "log.png",
               [](const fs::path& in) { fs::copy_file(fixtures().event_log(), in / "log.png"); },  // any name will do
               [=](const fs::path& in, const fs::path& t) {
                 return std::vector<std::string>{m, "replay", (in / "log.png").string(), "--plot", t.string()};
               }});
  w.push_back({"scenarios generate --out", "s.csv", true, true, "", "", [](const fs::path&) {},
               [=](const fs::path&, const fs::path& t) {
                 return std::vector<std::string>{m, "scenarios", "generate", "--count", "3", "--out", t.string()};
               }});
  return w;
}

// A decoy prepares the sandbox S and says where the target is and what the refusal must say.
struct Decoy {
  std::string name;
  bool needs_input = false;  // only for writers that read something
  bool user_named = true;    // only where the user names the target (not a fixed default)
  std::function<fs::path(const fs::path& S, const fs::path& target, const fs::path& input)> make;  // -> target
  std::string folder_reason, file_reason;  // part of the message for a folder / a file writer
};

std::vector<Decoy> decoys() {
  return {
      {"a file", false, false,
       [](const fs::path&, const fs::path& t, const fs::path&) {
         write(t, "the user's own file\n");
         return t;
       },
       "it is a file, not a folder", "the file exists"},
      {"a foreign folder", false, false,
       [](const fs::path&, const fs::path& t, const fs::path&) {
         fs::create_directories(t);
         write(t / "data.txt", "the user's data\n");
         return t;
       },
       "not empty and not", "it is a folder, not a file"},
      {"a symbolic link to a file", false, false,
       [](const fs::path& S, const fs::path& t, const fs::path&) {
         write(S / "victim.txt", "someone's file\n");
         fs::create_symlink(S / "victim.txt", t);
         return t;
       },
       "symbolic link", "symbolic link"},
      {"a symbolic link to a folder", false, false,
       [](const fs::path& S, const fs::path& t, const fs::path&) {
         fs::create_directories(S / "victim");
         write(S / "victim/data.txt", "someone's data\n");
         fs::create_directory_symlink(S / "victim", t);
         return t;
       },
       "symbolic link", "symbolic link"},
      {"a dangling symbolic link", false, false,
       [](const fs::path& S, const fs::path& t, const fs::path&) {
         fs::create_symlink(S / "nowhere", t);
         return t;
       },
       "symbolic link", "symbolic link"},
      {"a target under a file", false, true,
       [](const fs::path& S, const fs::path& t, const fs::path&) {
         write(S / "plain", "a file, not a folder\n");
         return S / "plain" / t.filename();
       },
       "is not a folder", "is not a folder"},
      {"an empty path", false, true, [](const fs::path&, const fs::path&, const fs::path&) { return fs::path(); },
       "the path is empty", "the path is empty"},
      {"the input", true, true, [](const fs::path&, const fs::path&, const fs::path& input) { return input; },
       "an input of this command", "an input of this command"},
      {"a folder holding the input", true, true,
       [](const fs::path&, const fs::path&, const fs::path& input) { return input.parent_path(); },
       "an input of this command", "an input of this command"},
  };
}

void PrintTo(const Writer& w, std::ostream* os) { *os << w.name; }

class OutputSafety : public ::testing::TestWithParam<Writer> {};

TEST_P(OutputSafety, EveryDecoyIsRefusedUntouched) {
  const Writer& w = GetParam();
  ASSERT_TRUE(fs::exists(mrtb_under_test())) << mrtb_under_test();
  int cases = 0;
  for (const bool force : {false, true}) {
    if (force && !w.has_force) continue;
    for (const Decoy& d : decoys()) {
      if (d.needs_input && w.input.empty()) continue;
      if (d.user_named && !w.fixed_target.empty()) continue;
      // --force replaces a file of a file writer by design: that decoy is for the plain run.
      if (force && w.file_target && d.name == "a file") continue;
      SCOPED_TRACE(w.name + (force ? " --force" : "") + " into " + d.name);
      const fs::path S = mrtb::test::scratch_dir("mrtb-safety", "sandbox");
      const fs::path in = S / "in.png";
      fs::create_directories(in);
      w.setup(in);
      const fs::path nominal = w.fixed_target.empty() ? S / w.leaf : in / w.fixed_target;
      const fs::path target = d.make(S, nominal, in / w.input);
      std::vector<std::string> args = w.args(in, target);
      if (force) args.push_back("--force");
      const auto before = snapshot(S);
      const std::string out = (S.parent_path() / "stdout.txt").string(),
                        err = (S.parent_path() / "stderr.txt").string();
      const int rc = mrtb::test::run_command(args, out, err);
      const std::string msg = read_file_or_empty(err);
      ++cases;
      EXPECT_EQ(rc, 2) << msg;
      EXPECT_EQ(std::count(msg.begin(), msg.end(), '\n'), 1) << "one line: " << msg;
      EXPECT_NE(msg.find(target.empty() ? "''" : target.string()), std::string::npos) << "names the path: " << msg;
      const std::string& reason = w.file_target ? d.file_reason : d.folder_reason;
      EXPECT_NE(msg.find(reason), std::string::npos) << "says '" << reason << "': " << msg;
      EXPECT_EQ(snapshot(S), before) << "the sandbox changed";
    }
  }
  EXPECT_GE(cases, 5);
  fs::remove_all(fs::temp_directory_path() / ("mrtb-safety-" + std::to_string(::getpid())));
}

INSTANTIATE_TEST_SUITE_P(Writers, OutputSafety, ::testing::ValuesIn(writers()),
                         [](const ::testing::TestParamInfo<Writer>& i) {
                           std::string n;
                           for (char c : i.param.name) n += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
                           return n;
                         });

}  // namespace
