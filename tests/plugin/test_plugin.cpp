// Allocator plugins: every error class is a one-line configuration error (exit 2 from the CLI, before
// any process starts) or a failed trial with the plugin's reason, never a crash, and leaves no process;
// the example plugin gives byte-identical tables in-process and over DDS; a campaign mixing it with the
// built-in allocators runs and analyses cleanly.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "mrtb/core/errors.hpp"
#include "mrtb/core/scenario.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/robot/plugin_allocator.hpp"
#include "mrtb/sim/tables.hpp"
#include "mrtb/testbed/runner.hpp"

#include "support/test_util.hpp"
#include "support/trial_util.hpp"

using namespace mrtb;
using test::tables_text;
namespace fs = std::filesystem;

namespace {

std::string tmpdir(const std::string& name) { return test::scratch_dir("mrtb-plugin-test", name); }

std::string read_all(const std::string& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// A config in `dir` with the given allocator section (YAML flow or block text after "allocator:").
std::string write_config(const std::string& dir, const std::string& allocator,
                         const std::string& channel = "{model: ideal}", int trials = 2) {
  {
    std::ofstream csv(dir + "/scenarios.csv");
    write_scenarios_csv(csv, generate_scenarios(19, trials, 10, 4, 11));
  }
  std::string path = dir + "/cfg.yaml";
  std::ofstream(path) << "mission: {grid_size: 19, robots: 4, scenario_file: scenarios.csv}\n"
                      << "allocator: " << allocator << "\n"
                      << "channel: " << channel << "\n"
                      << "testbed: {wall_clock_limit_s: 120, teardown_grace_s: 1}\n";
  return path;
}

// The InputError text of loading the config, "" if it loads.
std::string load_error(const std::string& path) {
  try {
    (void)load_run_config(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

void expect_one_line_error(const std::string& path, const std::string& key, const std::string& reason) {
  std::string e = load_error(path);
  ASSERT_FALSE(e.empty()) << "config loaded: " << path;
  EXPECT_NE(e.find(path), std::string::npos) << e;
  EXPECT_NE(e.find("'" + key + "'"), std::string::npos) << e;
  EXPECT_NE(e.find(reason), std::string::npos) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
}


dds::DdsRunnerOptions opts() {
  dds::DdsRunnerOptions o;
  o.bin_dir = MRTB_BIN_DIR;
  return o;
}

// Runs a command line; returns its exit status and (merged) output.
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

std::string greedy(const std::string& params = "{}") {
  return std::string("{name: plugin, plugin: ") + GREEDY_PLUGIN + ", params: " + params + "}";
}

}  // namespace

// ---------------- configuration errors: one line naming the file, the key and the reason ----------------

TEST(PluginConfig, MissingFile) {
  std::string d = tmpdir("missing");
  expect_one_line_error(write_config(d, "{name: plugin, plugin: /nonexistent/libnothing.so}"), "allocator.plugin",
                        "/nonexistent/libnothing.so: no such file");
  expect_one_line_error(write_config(d, "{name: plugin, plugin: ./libnothing.so}"), "allocator.plugin", "no such file");
  expect_one_line_error(write_config(d, "{name: plugin, plugin: nothing, plugin_path: [plugins]}"), "allocator.plugin",
                        "nothing: not found (searched: " + d + "/plugins/nothing, " + d + "/plugins/libnothing.so");
}

TEST(PluginConfig, MissingSymbol) {
  std::string d = tmpdir("nosym");
  expect_one_line_error(write_config(d, std::string("{name: plugin, plugin: ") + NO_SYMBOL_PLUGIN + "}"),
                        "allocator.plugin", "no symbol mrtb_allocator_plugin_entry");
}

TEST(PluginConfig, VersionMismatch) {
  std::string d = tmpdir("abi");
  expect_one_line_error(write_config(d, std::string("{name: plugin, plugin: ") + BAD_ABI_PLUGIN + "}"),
                        "allocator.plugin", "plugin ABI version 999, this mrtb needs 1");
}

TEST(PluginConfig, NotASharedLibrary) {
  std::string d = tmpdir("notlib");
  std::ofstream(d + "/libfake.so") << "not an ELF file\n";
  expect_one_line_error(write_config(d, "{name: plugin, plugin: ./libfake.so}"), "allocator.plugin",
                        "cannot be loaded");
}

TEST(PluginConfig, BadParamsAreThePluginsReason) {
  std::string d = tmpdir("params");
  expect_one_line_error(write_config(d, greedy("{tie_break: coin}")), "allocator.params",
                        "GREEDY (" + std::string(GREEDY_PLUGIN) +
                            ") rejected its params: params.tie_break: must be lower_cell or random (got 'coin')");
  expect_one_line_error(write_config(d, greedy("{colour: red}")), "allocator.params", "params.colour: unknown");
  expect_one_line_error(write_config(d, greedy("{claim_timeout_s: [1, 2]}")), "allocator.params.claim_timeout_s",
                        "must be a scalar");
  expect_one_line_error(write_config(d, "{name: acbba, params: {x: 1}}"), "allocator.params",
                        "only with allocator.plugin");
  expect_one_line_error(write_config(d, "{name: plugin}"), "allocator.plugin",
                        "is required with allocator.name: plugin");
}

TEST(PluginConfig, SearchPathAndResolvedParamsWrittenBack) {
  std::string d = tmpdir("search");
  fs::create_directories(d + "/plugins");
  fs::copy_file(GREEDY_PLUGIN, d + "/plugins/libgreedy.so");
  std::string path =
      write_config(d, "{name: plugin, plugin: greedy, plugin_path: [plugins], params: {claim_timeout_s: 30}}");
  RunConfig c = load_run_config(path);
  EXPECT_EQ(c.allocator.plugin, d + "/plugins/libgreedy.so");
  EXPECT_EQ(c.allocator.params.at("claim_timeout_s"), "30");
  EXPECT_EQ(c.allocator.params.at("tie_break"), "lower_cell");  // the plugin's default, written back
  std::string dumped = dump_run_config(c);
  EXPECT_NE(dumped.find("plugin: " + d + "/plugins/libgreedy.so"), std::string::npos) << dumped;
  EXPECT_NE(dumped.find("protect_claims: false"), std::string::npos) << dumped;
  // config_used.yaml loads again to the same config
  std::ofstream(d + "/used.yaml") << dumped;
  RunConfig again = load_run_config(d + "/used.yaml");
  EXPECT_EQ(again.allocator.params, c.allocator.params);
  EXPECT_EQ(again.allocator.plugin, c.allocator.plugin);
  // $MRTB_PLUGIN_PATH is searched too
  ::setenv("MRTB_PLUGIN_PATH", (d + "/plugins").c_str(), 1);
  EXPECT_EQ(find_allocator_plugin("greedy", d, {}), d + "/plugins/libgreedy.so");
  ::unsetenv("MRTB_PLUGIN_PATH");
}

TEST(PluginCli, BadPluginExitsTwoBeforeAnyProcessStarts) {
  std::string d = tmpdir("cli");
  for (std::string alloc : {std::string("{name: plugin, plugin: ") + BAD_ABI_PLUGIN + "}", greedy("{tie_break: coin}"),
                            std::string("{name: plugin, plugin: ") + NO_SYMBOL_PLUGIN + "}",
                            std::string("{name: plugin, plugin: /nonexistent/x.so}")}) {
    std::string path = write_config(d, alloc), out;
    int rc = run_cmd(std::string(MRTB_BIN_DIR) + "/mrtb run " + path + " --transport dds --out " + d + "/out", &out);
    EXPECT_EQ(rc, 2) << out;
    while (!out.empty() && out.back() == '\n') out.pop_back();
    EXPECT_EQ(out.find('\n'), std::string::npos) << out;
    EXPECT_NE(out.find("allocator."), std::string::npos) << out;
    EXPECT_FALSE(fs::exists(d + "/out")) << "a run folder was made";
  }
}

// ---------------- a plugin that throws: a failed trial with the reason ----------------

TEST(PluginFailure, ThrowInStepFailsTheTrialInProcess) {
  std::string d = tmpdir("throw-inproc");
  RunConfig c = load_run_config(write_config(
      d, std::string("{name: plugin, plugin: ") + THROWING_PLUGIN + ", params: {throw_in: choose_goal, throw_at: 3}}"));
  auto scs = load_selected_scenarios(c);
  TrialOutcome o = run_trial_inproc(make_trial_spec(c, scs[0]));
  EXPECT_EQ(o.status, TrialStatus::Error);
  EXPECT_EQ(o.error, "allocator plugin THROWING: choose_goal: test plugin throws in choose_goal at call 3");
  EXPECT_EQ(o.algorithm, "THROWING");
  // outbound, and a refused create
  c.allocator.params["throw_in"] = "outbound";
  o = run_trial_inproc(make_trial_spec(c, scs[0]));
  EXPECT_EQ(o.status, TrialStatus::Error);
  EXPECT_EQ(o.error, "allocator plugin THROWING: outbound: test plugin throws in outbound at call 3");
  c.allocator.params["throw_in"] = "create";
  o = run_trial_inproc(make_trial_spec(c, scs[0]));
  EXPECT_EQ(o.status, TrialStatus::Error);
  EXPECT_EQ(o.error, "allocator plugin THROWING: create failed: refusing to create (test)");
  // a message over the size bound is refused by the host: the trial fails, naming the size
  c.allocator.params["throw_in"] = "oversize";
  o = run_trial_inproc(make_trial_spec(c, scs[0]));
  EXPECT_EQ(o.status, TrialStatus::Error);
  EXPECT_EQ(o.error,
            "allocator plugin THROWING: outbound: host refused a plugin message (1025 bytes, channel category 2)");
  // without throwing, the same plugin completes the mission
  c.allocator.params["throw_in"] = "none";
  o = run_trial_inproc(make_trial_spec(c, scs[0]));
  EXPECT_EQ(o.status, TrialStatus::Completed) << o.error;
}

TEST(PluginFailure, ThrowInStepFailsTheTrialOverDdsWithoutOrphans) {
  std::string d = tmpdir("throw-dds");
  RunConfig c = load_run_config(write_config(
      d, std::string("{name: plugin, plugin: ") + THROWING_PLUGIN + ", params: {throw_in: choose_goal, throw_at: 3}}"));
  auto scs = load_selected_scenarios(c);
  dds::DdsRunner runner(opts());
  TrialOutcome o = runner.run(c, make_trial_spec(c, scs[0]), d + "/w");
  EXPECT_EQ(o.status, TrialStatus::Error);
  EXPECT_NE(o.error.find("allocator plugin THROWING: choose_goal: test plugin throws in choose_goal at call 3"),
            std::string::npos)
      << o.error;
  const uint64_t sid = runner.last_stats().session_id;
  runner.end_session();
  EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(sid)).empty());
  // an instance the plugin refuses to create: the agents fail at the trial's start
  c.allocator.params["throw_in"] = "create";
  dds::DdsRunner r2(opts());
  o = r2.run(c, make_trial_spec(c, scs[0]), d + "/w2");
  EXPECT_EQ(o.status, TrialStatus::Error);
  EXPECT_NE(o.error.find("allocator plugin THROWING: create failed: refusing to create (test)"), std::string::npos)
      << o.error;
  const uint64_t sid2 = r2.last_stats().session_id;
  r2.end_session();
  if (sid2) {
    EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(sid2)).empty());
  }
}

// ---------------- the example plugin: in-process == DDS ----------------

TEST(PluginEquivalence, GreedyTablesAreByteIdenticalInProcessAndOverDds) {
  for (std::string params : {"{}", "{protect_claims: true, tie_break: random}"}) {
    std::string d = tmpdir(params.size() > 2 ? "eq-prot" : "eq");
    RunConfig c = load_run_config(write_config(d, greedy(params), "{model: bernoulli, p: 0.25}", 3));
    auto scs = load_selected_scenarios(c);
    dds::DdsRunner runner(opts());
    for (size_t t = 0; t < scs.size(); ++t) {
      TrialSpec spec = make_trial_spec(c, scs[t]);
      TrialOutcome ref = run_trial_inproc(spec);
      ASSERT_EQ(ref.status, TrialStatus::Completed) << ref.error;
      TrialOutcome got = runner.run(c, spec, d + "/trial_" + std::to_string(t));
      ASSERT_NE(got.status, TrialStatus::Error) << got.error;
      EXPECT_EQ(tables_text(spec, ref), tables_text(spec, got)) << params << " trial " << t;
      EXPECT_NE(tables_text(spec, ref).find("plugin:"), std::string::npos) << "claims counted as topic plugin";
    }
    const uint64_t sid = runner.last_stats().session_id;
    runner.end_session();
    EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(sid)).empty());
  }
}

// ---------------- a campaign mixing the plugin with the built-in allocators ----------------

TEST(PluginCampaign, MixedWithBuiltinsRunsOverDdsEqualsInProcessAndAnalyses) {
  std::string d = tmpdir("campaign");
  std::ofstream(d + "/mixed.yaml")
      << "campaign: mixed\n"
      << "base:\n  mission: {grid_size: 19, robots: 4}\n"
      << "  allocator: {plugin: " << GREEDY_PLUGIN << ", params: {claim_timeout_s: 45}}\n"
      << "factors:\n"
      << "  scenario_sets:\n    - {name: t10, generate: {targets: 10, count: 4, seed: 5}}\n"
      << "  allocators: [acbba, pi, hipc, plugin]\n"
      << "  bundle_lengths: [1, 3]\n"
      << "  channels:\n    - {name: ideal, model: ideal}\n    - {name: bernoulli_0.25, model: bernoulli, p: 0.25}\n"
      << "retries: 0\njobs: 2\n";
  const std::string mrtb = std::string(MRTB_BIN_DIR) + "/mrtb";
  std::string out;
  ASSERT_EQ(run_cmd(mrtb + " campaign " + d + "/mixed.yaml --transport dds --progress none --out " + d + "/dds", &out),
            0)
      << out;
  ASSERT_EQ(
      run_cmd(mrtb + " campaign " + d + "/mixed.yaml --transport inproc --progress none --out " + d + "/inproc", &out),
      0)
      << out;
  for (auto t : {"trial_summary.csv", "system_performance.csv", "robot_performance.csv", "target_performance.csv",
                 "link_performance.csv"})
    EXPECT_EQ(read_all(d + "/dds/" + t), read_all(d + "/inproc/" + t)) << t;
  const std::string sys = read_all(d + "/dds/system_performance.csv");
  for (auto a : {"ACBBA", "PI", "HIPC", "GREEDY"}) EXPECT_NE(sys.find(a), std::string::npos) << a;
  ASSERT_EQ(run_cmd(mrtb + " analyze " + d + "/dds --resamples 200 --reps 2", &out), 0) << out;
  const std::string report = read_all(d + "/dds/analysis/report.md");
  EXPECT_NE(report.find("GREEDY"), std::string::npos) << report.substr(0, 2000);
  // a `plugin` level without base.allocator.plugin is a config error
  std::ofstream(d + "/bad.yaml")
      << "campaign: bad\nfactors:\n  scenario_sets:\n    - {name: t, generate: {targets: 5, count: 1, seed: 1}}\n"
      << "  allocators: [plugin]\n  bundle_lengths: [1]\n  channels: [ideal]\n";
  EXPECT_EQ(run_cmd(mrtb + " campaign " + d + "/bad.yaml --transport inproc --progress none --out " + d + "/bad", &out),
            2)
      << out;
  EXPECT_NE(out.find("needs base.allocator.plugin"), std::string::npos) << out;
}

// ---------------- the plugin message category ----------------

TEST(PluginMessage, TravelsAsItsChosenChannelCategory) {
  PluginMsg lossy, prot;
  lossy.channel_category = uint8_t(Category::AcbbaEntry);
  prot.channel_category = uint8_t(Category::CollisionIntent);
  EXPECT_EQ(int(category_of(lossy)), int(Category::Plugin) + 2);
  EXPECT_EQ(channel_category(category_of(prot)), int(Category::CollisionIntent));
  EXPECT_STREQ(category_name(category_of(lossy)), "plugin");
  EXPECT_TRUE(is_allocation(category_of(prot)));
  EXPECT_EQ(channel_category(Category::HipcEntry), int(Category::HipcEntry));  // built-ins unchanged
  // every message dropped unless protected: the chosen category decides
  TrialSpec spec;
  spec.grid_side = 19;
  spec.robots = 2;
  spec.starts = edge_even_starts(19, 2);
  spec.scenario.targets = {{5, 5}};
  spec.channel.loss = netem::BernoulliLoss{1.0};
  TrialEngine e(spec);
  e.on_publish(Message{0, 1, 0.0, lossy});
  e.on_publish(Message{0, 2, 0.0, prot});
  EXPECT_EQ(e.bus().dropped_total, 1);
  EXPECT_EQ(e.bus().protected_sent, 1);
  EXPECT_EQ(e.bus().allocation_sent, 2);
  EXPECT_EQ(e.bus().sent_by_category[size_t(category_of(lossy))], 1);
  EXPECT_EQ(e.bus().sent_by_category[size_t(category_of(prot))], 1);
}
