// Python allocators (docs/python.md): a class named by allocator.module/class/path runs as every
// robot's allocator through the PYTHON plugin. The ports of `nearest` and of HIPC give the built-in's
// tables on the first 50 study trials (HIPC at B = 1, 3 and 8, with and without loss, with its options
// and stall recoveries); the Python GREEDY gives the C++ GREEDY plugin's tables (messages, the robot's
// random stream); DDS equals in-process; config errors are one line naming the key, exit 2; a Python
// exception fails the trial with its type, message and call; the module's hash is recorded and pinned.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "mrtb/core/errors.hpp"
#include "mrtb/core/scenario.hpp"
#include "mrtb/core/sha256.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/sim/tables.hpp"
#include "mrtb/testbed/runner.hpp"

#include "support/config_errors.hpp"
#include "support/dds_equality.hpp"
#include "support/test_util.hpp"
#include "support/trial_util.hpp"

using namespace mrtb;
using test::tables_text;
namespace fs = std::filesystem;

namespace {
using test::expect_one_line_error;
using test::load_error;

const std::string kExamples = std::string(MRTB_SOURCE_DIR) + "/examples/python-allocator";
const std::string kModules = std::string(MRTB_SOURCE_DIR) + "/tests/python/modules";
const std::string kStudy = std::string(MRTB_SOURCE_DIR) + "/configs/scenarios/known_visit_10target_300.csv";

std::string tmpdir(const std::string& name) { return test::scratch_dir("mrtb-python-test", name); }

std::string read_all(const std::string& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// A config in `dir` on the study's scenarios with the given allocator section.
// `extra`: further top-level sections, one YAML line each.
std::string write_config(const std::string& dir, const std::string& allocator, int trials,
                         const std::string& channel = "{model: bernoulli, p: 0.25, protected: [collision_intent]}",
                         const std::string& extra = "") {
  std::string path = dir + "/cfg.yaml";
  std::ofstream(path) << "mission: {grid_size: 19, robots: 4, scenario_file: " << kStudy << ", num_trials: " << trials
                      << "}\n"
                      << "allocator: " << allocator << "\n"
                      << "channel: " << channel << "\n"
                      << extra << "testbed: {wall_clock_limit_s: 120, teardown_grace_s: 1}\n";
  return path;
}

std::string py(const std::string& module, const std::string& cls, const std::string& path,
               const std::string& params = "{}") {
  return "{name: python, module: " + module + ", class: " + cls + ", path: " + path + ", params: " + params + "}";
}

int run_cmd(const std::string& cmd, std::string* output) {
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return -1;
  std::string out;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  int st = ::pclose(p);
  if (output) *output = out;
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

std::string mrtb_cmd() { return std::string(MRTB_BIN_DIR) + "/mrtb"; }

dds::DdsRunnerOptions opts() {
  dds::DdsRunnerOptions o;
  o.bin_dir = MRTB_BIN_DIR;
  return o;
}

// The outcome as the reference allocator's name would have written it (the tables name the algorithm).
TrialOutcome named(TrialOutcome o, const std::string& algorithm) {
  o.algorithm = algorithm;
  return o;
}

}  // namespace

// ---------------- the port of a built-in allocator: the same tables ----------------

TEST(PythonPort, NearestEqualsTheBuiltinOnTheFirst50StudyTrials) {
  const std::string d = tmpdir("nearest");
  RunConfig cpp = load_run_config(write_config(d, "{name: nearest}", 50));
  RunConfig pyc = load_run_config(write_config(d, py("nearest", "Nearest", kExamples), 50));
  EXPECT_EQ(pyc.allocator.name, "plugin");
  auto scs = load_selected_scenarios(cpp);
  ASSERT_EQ(scs.size(), 50u);
  for (size_t t = 0; t < scs.size(); ++t) {
    TrialSpec s_cpp = make_trial_spec(cpp, scs[t]), s_py = make_trial_spec(pyc, scs[t]);
    TrialOutcome ref = run_trial_inproc(s_cpp), got = run_trial_inproc(s_py);
    ASSERT_EQ(got.status, ref.status) << got.error;
    ASSERT_EQ(got.algorithm, "nearest.Nearest");
    ASSERT_EQ(tables_text(s_cpp, ref), tables_text(s_cpp, named(got, ref.algorithm))) << "trial " << t;
  }
}

namespace {

// The outcome of a port of HIPC as the built-in's would read: its name, and its messages (plugin
// messages of channel category hipc_entry, counted under the topic `plugin`) under the topic hipc_entry.
// Every other count, the bytes on every link and every drop decision stay as the port produced them.
TrialOutcome as_builtin_hipc(TrialOutcome o, const std::string& algorithm) {
  auto& by = o.bus.sent_by_category;
  const size_t own = size_t(Category::HipcEntry), plugin = size_t(int(Category::Plugin) + int(Category::HipcEntry));
  EXPECT_EQ(by.at(own), 0) << "a plugin's messages are never counted as the built-in's";
  by.at(own) += by.at(plugin);
  by.at(plugin) = 0;
  return named(std::move(o), algorithm);
}

// hipc.py against the built-in HIPC on the first 50 study trials at bundle length B over `channel`.
// `options`: the built-in's allocator keys (`k: v, ...`), given to the port as its params; `extra`:
// further config sections. Returns the stall recoveries of the built-in's trials.
long expect_hipc_port_equal(int B, const std::string& channel, const std::string& tag, const std::string& options = "",
                            const std::string& extra = "") {
  const std::string d = tmpdir("hipc-" + tag);
  const std::string b = ", bundle_length: " + std::to_string(B) + "}";
  RunConfig cpp =
      load_run_config(write_config(d, "{name: hipc" + (options.empty() ? "" : ", " + options) + b, 50, channel, extra));
  std::string port = py("hipc", "Hipc", kExamples, "{" + options + "}");
  port.back() = ' ';
  RunConfig pyc = load_run_config(write_config(d, port + b, 50, channel, extra));
  EXPECT_EQ(pyc.allocator.bundle_length, B);
  auto scs = load_selected_scenarios(cpp);
  EXPECT_EQ(scs.size(), 50u);
  long hipc_messages = 0, stalls = 0;
  for (size_t t = 0; t < scs.size(); ++t) {
    TrialSpec s_cpp = make_trial_spec(cpp, scs[t]), s_py = make_trial_spec(pyc, scs[t]);
    TrialOutcome ref = run_trial_inproc(s_cpp), got = run_trial_inproc(s_py);
    EXPECT_EQ(ref.status, TrialStatus::Completed) << ref.error;
    EXPECT_EQ(got.status, TrialStatus::Completed) << got.error;
    hipc_messages += ref.bus.sent_by_category.at(size_t(Category::HipcEntry));
    for (auto& c : ref.shell) stalls += c.stall_recovery_count;
    const bool same = tables_text(s_cpp, ref) == tables_text(s_cpp, as_builtin_hipc(got, ref.algorithm));
    EXPECT_TRUE(same) << "B " << B << ", " << channel << " " << options << ", trial " << t;
    if (!same) break;
  }
  EXPECT_GT(hipc_messages, 0) << "the trials exchanged hipc_entry messages";
  return stalls;
}

constexpr const char* kIdeal = "{model: ideal}";
constexpr const char* kLossy = "{model: bernoulli, p: 0.25, protected: [collision_intent]}";

}  // namespace

TEST(PythonPort, HipcEqualsTheBuiltinAtB1Ideal) { expect_hipc_port_equal(1, kIdeal, "b1-ideal"); }
TEST(PythonPort, HipcEqualsTheBuiltinAtB1Bernoulli) { expect_hipc_port_equal(1, kLossy, "b1-loss"); }
TEST(PythonPort, HipcEqualsTheBuiltinAtB3Ideal) { expect_hipc_port_equal(3, kIdeal, "b3-ideal"); }
TEST(PythonPort, HipcEqualsTheBuiltinAtB3Bernoulli) { expect_hipc_port_equal(3, kLossy, "b3-loss"); }
TEST(PythonPort, HipcEqualsTheBuiltinAtB8Ideal) { expect_hipc_port_equal(8, kIdeal, "b8-ideal"); }
TEST(PythonPort, HipcEqualsTheBuiltinAtB8Bernoulli) { expect_hipc_port_equal(8, kLossy, "b8-loss"); }

// The options and the stall recovery, which the study's defaults never reach: a candidate cap, and a
// robot without a goal for 3 s recovers, by either rule.
TEST(PythonPort, HipcEqualsTheBuiltinWithACandidateCapAndBothStallRecoveries) {
  const std::string quick = "timing: {stalled_allocation_recovery_s: 3}\n";
  EXPECT_GT(expect_hipc_port_equal(3, kLossy, "mark", "max_candidate_cells: 4, hipc_stall_recovery: mark_peers", quick),
            0)
      << "stall recoveries ran";
  EXPECT_GT(expect_hipc_port_equal(3, kLossy, "reset", "hipc_stall_recovery: reset_only", quick), 0)
      << "stall recoveries ran";
}

TEST(PythonPort, GreedyEqualsTheCppGreedyPluginWithMessagesAndRandomTies) {
  const std::string d = tmpdir("greedy");
  const std::string params = "{claim_timeout_s: 45, tie_break: random}";
  RunConfig cpp = load_run_config(
      write_config(d, std::string("{name: plugin, plugin: ") + GREEDY_PLUGIN + ", params: " + params + "}", 10));
  RunConfig pyc = load_run_config(write_config(d, py("greedy_claim", "GreedyClaim", kExamples, params), 10));
  auto scs = load_selected_scenarios(cpp);
  for (size_t t = 0; t < scs.size(); ++t) {
    TrialSpec s_cpp = make_trial_spec(cpp, scs[t]), s_py = make_trial_spec(pyc, scs[t]);
    TrialOutcome ref = run_trial_inproc(s_cpp), got = run_trial_inproc(s_py);
    ASSERT_EQ(ref.status, TrialStatus::Completed) << ref.error;
    ASSERT_EQ(got.status, TrialStatus::Completed) << got.error;
    const std::string text = tables_text(s_cpp, ref);
    EXPECT_NE(text.find("plugin:"), std::string::npos) << "claims counted under the topic plugin";
    ASSERT_EQ(text, tables_text(s_cpp, named(got, ref.algorithm))) << "trial " << t;
  }
}

// ---------------- DDS == in-process, and repeated runs ----------------

TEST(PythonEquivalence, GreedyTablesAreByteIdenticalInProcessOverDdsAndAcrossRuns) {
  const std::string d = tmpdir("eq");
  RunConfig c = load_run_config(
      write_config(d, py("greedy_claim", "GreedyClaim", kExamples, "{tie_break: random, claim_timeout_s: 45}"), 3));
  test::expect_dds_equals_inproc(c, d, "greedy_claim", [](const TrialSpec& spec, const TrialOutcome& ref) {
    EXPECT_EQ(tables_text(spec, ref), tables_text(spec, run_trial_inproc(spec))) << "repeated in-process run";
  });
}

TEST(PythonEquivalence, HipcPortTablesAreByteIdenticalInProcessAndOverDds) {
  const std::string d = tmpdir("eq-hipc");
  std::string port = py("hipc", "Hipc", kExamples);
  port.back() = ' ';
  test::expect_dds_equals_inproc(load_run_config(write_config(d, port + ", bundle_length: 3}", 3)), d, "hipc.py");
}

// ---------------- configuration errors: one line, the key, the allocator's own message ----------------

TEST(PythonConfig, ImportErrorMissingClassAndBadParamsAreOneLineErrors) {
  const std::string d = tmpdir("config");
  expect_one_line_error(write_config(d, py("no_such_module", "X", kModules), 1), "allocator.module",
                        "cannot import 'no_such_module' from " + kModules + ": ModuleNotFoundError");
  expect_one_line_error(write_config(d, py("broken_import", "X", kModules), 1), "allocator.module",
                        "ModuleNotFoundError: No module named 'mrtb_no_such_module'");
  expect_one_line_error(write_config(d, py("nearest", "Farthest", kExamples), 1), "allocator.class",
                        "has no class 'Farthest'");
  expect_one_line_error(write_config(d, py("not_an_allocator", "Empty", kModules), 1), "allocator.class",
                        "Empty has no method choose_goal");
  expect_one_line_error(write_config(d, py("greedy_claim", "GreedyClaim", kExamples, "{claim_timeout_s: -1}"), 1),
                        "allocator.params", "params.claim_timeout_s: must be > 0");
  expect_one_line_error(write_config(d, py("nearest", "Nearest", kExamples, "{speed: 2}"), 1), "allocator.params",
                        "params.speed: unknown (Nearest takes no params)");
  expect_one_line_error(write_config(d, py("nearest", "Nearest", kExamples, "{python.module: x}"), 1),
                        "allocator.params.python.module", "reserved");
  expect_one_line_error(write_config(d, "{name: python, class: Nearest, path: " + kExamples + "}", 1),
                        "allocator.module", "is required");
  expect_one_line_error(write_config(d, py("nearest", "Nearest", d + "/nowhere"), 1), "allocator.path",
                        "no such folder");
}

TEST(PythonCli, BadModuleExitsTwoBeforeAnyProcessStarts) {
  const std::string d = tmpdir("cli");
  const std::string cfg = write_config(d, py("no_such_module", "X", kModules), 1);
  std::string out;
  EXPECT_EQ(run_cmd(mrtb_cmd() + " run " + cfg + " --out " + d + "/run", &out), 2) << out;
  while (!out.empty() && out.back() == '\n') out.pop_back();
  EXPECT_EQ(out.find('\n'), std::string::npos) << out;
  EXPECT_NE(out.find("'allocator.module'"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(d + "/run"));
}

// ---------------- a Python exception: the trial fails with type, message and call ----------------

TEST(PythonFailure, AnExceptionFailsTheTrialInProcessAndOverDds) {
  const std::string d = tmpdir("throw");
  RunConfig c = load_run_config(write_config(d, py("thrower", "Thrower", kModules, "{throw_in: choose_goal}"), 1));
  auto scs = load_selected_scenarios(c);
  TrialOutcome o = run_trial_inproc(make_trial_spec(c, scs[0]));
  EXPECT_EQ(o.status, TrialStatus::Error);
  EXPECT_EQ(o.error, "allocator plugin PYTHON: choose_goal: ZeroDivisionError: integer division or modulo by zero");
  c.allocator.params["throw_in"] = "init";
  o = run_trial_inproc(make_trial_spec(c, scs[0]));
  EXPECT_EQ(o.error, "allocator plugin PYTHON: create failed: RuntimeError: refusing to start (test)");
  c.allocator.params["throw_in"] = "none";
  o = run_trial_inproc(make_trial_spec(c, scs[0]));
  EXPECT_EQ(o.status, TrialStatus::Completed) << o.error;
  // over DDS: the agent's reason, and its log holds the traceback
  c.allocator.params["throw_in"] = "outbound";
  dds::DdsRunner runner(opts());
  o = runner.run(c, make_trial_spec(c, scs[0]), d + "/w");
  EXPECT_EQ(o.status, TrialStatus::Error);
  EXPECT_NE(o.error.find("allocator plugin PYTHON: outbound: ZeroDivisionError: integer division or modulo by zero"),
            std::string::npos)
      << o.error;
  const uint64_t sid = runner.last_stats().session_id;
  runner.end_session();
  EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(sid)).empty());
  std::string logs;
  for (auto& e : fs::recursive_directory_iterator(d + "/w"))
    if (e.path().filename().string().rfind("agent_", 0) == 0) logs += read_all(e.path().string());
  EXPECT_NE(logs.find("Traceback (most recent call last)"), std::string::npos) << logs;
  EXPECT_NE(logs.find("in count"), std::string::npos) << logs;
}

// ---------------- the module's build: recorded and pinned ----------------

TEST(PythonBuild, ModuleHashIsRecordedAndPinned) {
  const std::string d = tmpdir("build");
  fs::create_directories(d + "/mods");
  fs::copy_file(kExamples + "/nearest.py", d + "/mods/nearest.py", fs::copy_options::overwrite_existing);
  const std::string sha = sha256_hex(read_all(d + "/mods/nearest.py"));
  const std::string cfg = write_config(d, "{name: python, module: nearest, class: Nearest, path: mods}", 1);
  std::string out;
  ASSERT_EQ(run_cmd(mrtb_cmd() + " run " + cfg + " --transport inproc --quiet --out " + d + "/run", &out), 0) << out;
  YAML::Node used = YAML::LoadFile(d + "/run/config_used.yaml");
  EXPECT_EQ(used["allocator"]["params"]["python.module_sha256"].as<std::string>(), sha);
  EXPECT_EQ(used["allocator"]["params"]["python.class"].as<std::string>(), "Nearest");
  EXPECT_EQ(used["allocator"]["params"]["python.path"].as<std::string>(), d + "/mods");
  YAML::Node run = YAML::LoadFile(d + "/run/run.yaml");
  EXPECT_EQ(run["allocator_plugin"]["name"].as<std::string>(), "PYTHON");
  EXPECT_EQ(run["allocator_plugin"]["python"]["module"].as<std::string>(), "nearest");
  EXPECT_EQ(run["allocator_plugin"]["python"]["class"].as<std::string>(), "Nearest");
  EXPECT_EQ(run["allocator_plugin"]["python"]["module_sha256"].as<std::string>(), sha);
  EXPECT_EQ(run["allocator_plugin"]["python"]["algorithm"].as<std::string>(), "nearest.Nearest");
  EXPECT_NE(read_all(d + "/run/trial_summary.csv").find(",nearest.Nearest,"), std::string::npos);
  ASSERT_EQ(run_cmd(mrtb_cmd() + " run " + d + "/run/config_used.yaml --transport inproc --quiet --out " + d + "/again",
                    &out),
            0)
      << out;
  std::ofstream(d + "/mods/nearest.py", std::ios::app) << "# edited\n";
  EXPECT_EQ(run_cmd(mrtb_cmd() + " run " + d + "/run/config_used.yaml --transport inproc --out " + d + "/edited", &out),
            2)
      << out;
  EXPECT_NE(out.find("python.module_sha256: " + d + "/mods/nearest.py has sha256"), std::string::npos) << out;
  EXPECT_NE(out.find("not " + sha + " (the module changed since)"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(d + "/edited"));
}

// ---------------- a campaign: the Python class beside HIPC, in-process == DDS, recorded ----------------

TEST(PythonCampaign, BesideHipcInProcessEqualsDdsAndTheManifestNamesTheModule) {
  const std::string d = tmpdir("campaign");
  std::ofstream(d + "/c.yaml") << "campaign: py-vs-hipc\n"
                               << "base:\n  mission: {grid_size: 19, robots: 4}\n"
                               << "  allocator: {module: greedy_claim, class: GreedyClaim, path: " << kExamples
                               << ", params: {tie_break: random}}\n"
                               << "factors:\n  scenario_sets: [{name: t10, file: " << kStudy << ", num_trials: 2}]\n"
                               << "  allocators: [hipc, plugin]\n  bundle_lengths: [1, 3]\n"
                               << "  channels: [{name: bernoulli_0.25, model: bernoulli, p: 0.25}]\n";
  std::string out;
  ASSERT_EQ(
      run_cmd(mrtb_cmd() + " campaign " + d + "/c.yaml --transport inproc --progress none --out " + d + "/in", &out), 0)
      << out;
  ASSERT_EQ(run_cmd(mrtb_cmd() + " campaign " + d + "/c.yaml --progress none --out " + d + "/dds", &out), 0) << out;
  for (const char* t : {"trial_summary", "system_performance", "robot_performance", "link_performance"})
    EXPECT_EQ(read_all(d + "/in/" + t + ".csv"), read_all(d + "/dds/" + t + ".csv")) << t;
  const std::string ts = read_all(d + "/in/trial_summary.csv");
  EXPECT_NE(ts.find(",greedy_claim.GreedyClaim,"), std::string::npos) << ts;
  EXPECT_NE(ts.find(",HIPC,"), std::string::npos) << ts;
  YAML::Node m = YAML::LoadFile(d + "/in/manifest.yaml");
  EXPECT_EQ(m["allocator_plugin"]["python"]["module_sha256"].as<std::string>(),
            sha256_hex(read_all(kExamples + "/greedy_claim.py")));
  EXPECT_EQ(m["allocator_plugin"]["python"]["algorithm"].as<std::string>(), "greedy_claim.GreedyClaim");
}

// The port beside its original: two allocators in the tables and in the analysis, with equal figures
// (the port is exact), where both named PYTHON / HIPC would have merged or been told apart by nothing.
TEST(PythonCampaign, HipcPortBesideHipcIsItsOwnAllocatorInTheTablesAndTheAnalysis) {
  const std::string d = tmpdir("campaign-port");
  std::ofstream(d + "/c.yaml") << "campaign: port-vs-hipc\n"
                               << "base:\n  mission: {grid_size: 19, robots: 4}\n"
                               << "  allocator: {module: hipc, class: Hipc, path: " << kExamples << "}\n"
                               << "factors:\n  scenario_sets: [{name: t10, file: " << kStudy << ", num_trials: 6}]\n"
                               << "  allocators: [hipc, plugin]\n  bundle_lengths: [1, 3, 8]\n"
                               << "  channels: [{name: ideal, model: ideal}, {name: bernoulli_0.25, model: bernoulli, p: 0.25}]\n";
  std::string out;
  ASSERT_EQ(run_cmd(mrtb_cmd() + " campaign " + d + "/c.yaml --transport inproc --progress none --out " + d + "/in",
                    &out),
            0)
      << out;
  ASSERT_EQ(run_cmd(mrtb_cmd() + " analyze " + d + "/in --resamples 200 --reps 2 --folds 2 --no-figures --out " + d +
                        "/an",
                    &out),
            0)
      << out;
  // q_values.csv: one row per (set, allocator, objective, channel, B); the port's rows are HIPC's.
  Table q = Table::read_csv(d + "/an/q_values.csv");
  std::map<std::string, std::vector<std::string>> by_alg;
  ASSERT_GT(q.size(), 0u);
  for (size_t i = 0; i < q.size(); ++i) {
    const std::string a = q.get(i, "allocator");
    ASSERT_TRUE(a == "HIPC" || a == "hipc.Hipc") << a;
    by_alg[a].push_back(q.get(i, "set") + "," + q.get(i, "objective") + "," + q.get(i, "channel") + "," +
                        q.get(i, "B") + "," + q.get(i, "mean"));
  }
  ASSERT_EQ(by_alg.size(), 2u);
  EXPECT_EQ(by_alg["HIPC"].size(), 2u * 2u * 3u);
  EXPECT_EQ(by_alg["HIPC"], by_alg["hipc.Hipc"]);
}

// Two parameter sets of one Python class as labelled specs, and a second class bound-free: each its own
// level in the tables (allocator_label) and in the analysis (the bound-free one as a baseline).
TEST(PythonCampaign, TwoSpecsOfOneClassAndABoundFreeClass) {
  const std::string d = tmpdir("campaign-specs");
  auto greedy = [](const std::string& label, const std::string& params) {
    return "{label: " + label + ", module: greedy_claim, class: GreedyClaim, path: " + kExamples +
           ", params: " + params + "}";
  };
  auto write = [&](const std::string& allocators) {
    std::ofstream(d + "/c.yaml") << "campaign: py-specs\n"
                                 << "base:\n  mission: {grid_size: 19, robots: 4}\n"
                                 << "factors:\n  scenario_sets: [{name: t10, file: " << kStudy << ", num_trials: 4}]\n"
                                 << "  allocators: " << allocators << "\n  bundle_lengths: [1, 3]\n"
                                 << "  channels: [{name: ideal, model: ideal}, {name: bernoulli_0.25, model: bernoulli, "
                                    "p: 0.25}]\nretries: 0\n";
    return d + "/c.yaml";
  };
  const std::string file = write("[" + greedy("g30", "{claim_timeout_s: 30}") + ", " +
                                 greedy("g90", "{claim_timeout_s: 90, tie_break: random}") +
                                 ", {label: near, module: nearest, class: Nearest, path: " + kExamples +
                                 ", bundle: none}]");
  std::string out;
  ASSERT_EQ(run_cmd(mrtb_cmd() + " campaign " + file + " --transport inproc --progress none --out " + d + "/in", &out),
            0)
      << out;
  Table sys = Table::read_csv(d + "/in/system_performance.csv");
  std::map<std::string, int> runs;
  for (size_t i = 0; i < sys.size(); ++i) {
    ++runs[sys.get(i, "allocator_label")];
    EXPECT_EQ(sys.get(i, "bundle"), sys.get(i, "allocator_label") == "near" ? "none" : "bound");
  }
  EXPECT_EQ(runs, (std::map<std::string, int>{{"g30", 16}, {"g90", 16}, {"near", 8}}));
  const std::string resolved = read_all(d + "/in/campaign_resolved.yaml");
  EXPECT_NE(resolved.find("python.module_sha256: " + sha256_hex(read_all(kExamples + "/greedy_claim.py"))), std::string::npos)
      << resolved;
  EXPECT_EQ(resolved.find(kExamples), std::string::npos) << "the class's folder is not part of the identity";
  ASSERT_EQ(run_cmd(mrtb_cmd() + " analyze " + d + "/in --resamples 200 --reps 2 --folds 2 --no-figures --out " + d +
                        "/an",
                    &out),
            0)
      << out;
  Table q = Table::read_csv(d + "/an/q_values.csv");
  std::set<std::string> in_q;
  for (size_t i = 0; i < q.size(); ++i) in_q.insert(q.get(i, "allocator"));
  EXPECT_EQ(in_q, (std::set<std::string>{"g30", "g90"}));
  EXPECT_NE(read_all(d + "/an/baselines.csv").find("t10,near,ideal,ideal,4,"), std::string::npos)
      << read_all(d + "/an/baselines.csv");
  // the class's own refusal names the level's params key
  const std::string bad = write("[" + greedy("g", "{claim_timeout_s: -1}") + "]");
  EXPECT_EQ(run_cmd(mrtb_cmd() + " campaign " + bad + " --transport inproc --progress none --out " + d + "/bad", &out), 2)
      << out;
  EXPECT_NE(out.find("c.yaml:6: key 'factors.allocators[0].params'"), std::string::npos) << out;
}

TEST(PythonCampaign, AnExceptionFailsItsRunsAndTheCampaignGoesOn) {
  const std::string d = tmpdir("campaign-throw");
  std::ofstream(d + "/c.yaml") << "campaign: py-throw\n"
                               << "base:\n  mission: {grid_size: 19, robots: 4}\n"
                               << "  allocator: {module: thrower, class: Thrower, path: " << kModules
                               << ", params: {throw_in: choose_goal, throw_at: 2}}\n"
                               << "factors:\n  scenario_sets: [{name: t10, file: " << kStudy << ", num_trials: 2}]\n"
                               << "  allocators: [hipc, plugin]\n  bundle_lengths: [3]\n"
                               << "  channels: [{name: ideal, model: ideal}]\nretries: 0\n";
  std::string out;
  EXPECT_EQ(
      run_cmd(mrtb_cmd() + " campaign " + d + "/c.yaml --transport inproc --progress none --out " + d + "/in", &out), 3)
      << out;
  const std::string ts = read_all(d + "/in/trial_summary.csv");
  EXPECT_NE(ts.find("allocator plugin PYTHON: choose_goal: ZeroDivisionError"), std::string::npos) << ts;
  EXPECT_NE(ts.find(",HIPC,"), std::string::npos) << "the other runs went on: " << ts;
}
