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
#include <regex>
#include <set>
#include <sstream>

#include "mrtb/campaign/journal.hpp"
#include "mrtb/core/errors.hpp"
#include "mrtb/core/scenario.hpp"
#include "mrtb/core/sha256.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/robot/plugin_allocator.hpp"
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

std::string file_sha256(const std::string& path) { return sha256_hex(read_all(path)); }

// Puts a build of a plugin at `dst` as a linker does (a new file renamed into place).
void install_build(const std::string& build, const std::string& dst) {
  fs::create_directories(fs::path(dst).parent_path());
  fs::copy_file(build, dst + ".new", fs::copy_options::overwrite_existing);
  fs::rename(dst + ".new", dst);
}

std::string mrtb_cmd() { return std::string(MRTB_BIN_DIR) + "/mrtb"; }

std::string trimmed(std::string s) {
  while (!s.empty() && s.back() == '\n') s.pop_back();
  return s;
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
    test::expect_dds_equals_inproc(c, d, params, [](const TrialSpec& spec, const TrialOutcome& ref) {
      EXPECT_NE(tables_text(spec, ref).find("plugin:"), std::string::npos) << "claims counted as topic plugin";
    });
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

// ---------------- which build ran: the plugin's content hash and version ----------------

// run.yaml names the plugin's build (SHA-256 of the library, the version it declares); config_used.yaml
// pins the hash, so running it again against a rebuilt plugin is refused, naming both hashes.
TEST(PluginBuild, HashAndVersionAreRecordedAndPinned) {
  const std::string d = tmpdir("build-recorded");
  const std::string lib = d + "/plugins/libvariant.so";
  install_build(VARIANT_LT_PLUGIN, lib);
  const std::string lt = file_sha256(VARIANT_LT_PLUGIN), le = file_sha256(VARIANT_LE_PLUGIN);
  ASSERT_NE(lt, le);
  const std::string cfg = write_config(d, "{name: plugin, plugin: plugins/libvariant.so}");
  std::string out;
  ASSERT_EQ(run_cmd(mrtb_cmd() + " run " + cfg + " --transport inproc --quiet --out " + d + "/run", &out), 0) << out;
  YAML::Node run = YAML::LoadFile(d + "/run/run.yaml");
  ASSERT_TRUE(run["allocator_plugin"]) << read_all(d + "/run/run.yaml");
  EXPECT_EQ(run["allocator_plugin"]["file"].as<std::string>(), lib);
  EXPECT_EQ(run["allocator_plugin"]["name"].as<std::string>(), "VARIANT");
  EXPECT_EQ(run["allocator_plugin"]["version"].as<std::string>(), "1.0");
  EXPECT_EQ(run["allocator_plugin"]["sha256"].as<std::string>(), lt);
  YAML::Node used = YAML::LoadFile(d + "/run/config_used.yaml");
  EXPECT_EQ(used["allocator"]["plugin_sha256"].as<std::string>(), lt);
  // The same build runs config_used.yaml again; a rebuild (one comparison changed) is refused.
  ASSERT_EQ(run_cmd(mrtb_cmd() + " run " + d + "/run/config_used.yaml --transport inproc --quiet --out " + d + "/again",
                    &out),
            0)
      << out;
  install_build(VARIANT_LE_PLUGIN, lib);
  EXPECT_EQ(run_cmd(mrtb_cmd() + " run " + d + "/run/config_used.yaml --transport inproc --out " + d + "/rebuilt", &out),
            2)
      << out;
  out = trimmed(out);
  EXPECT_EQ(out.find('\n'), std::string::npos) << out;
  EXPECT_NE(out.find("'allocator.plugin_sha256'"), std::string::npos) << out;
  EXPECT_NE(out.find(lib + " has sha256 " + le + ", not " + lt), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(d + "/rebuilt"));
}

// A plugin rebuilt between two shards (one `<` changed to `<=`): the merge and a resume refuse to mix
// the builds, naming both hashes (exit 2, nothing written); with the same build both work.
TEST(PluginBuild, ResumeAndMergeRefuseAnotherBuild) {
  const std::string d = tmpdir("build-mixed");
  const std::string lib = d + "/plugins/libvariant.so";
  const std::string lt = file_sha256(VARIANT_LT_PLUGIN), le = file_sha256(VARIANT_LE_PLUGIN);
  std::ofstream(d + "/c.yaml") << "campaign: builds\n"
                               << "base:\n  mission: {grid_size: 19, robots: 4}\n"
                               << "  allocator: {plugin: plugins/libvariant.so}\n"
                               << "factors:\n"
                               << "  scenario_sets:\n    - {name: t10, generate: {targets: 10, count: 8, seed: 3}}\n"
                               << "  allocators: [plugin]\n  bundle_lengths: [1]\n  channels: [ideal]\n"
                               << "retries: 0\njobs: 1\ntransport: inproc\n";
  const std::string camp = mrtb_cmd() + " campaign " + d + "/c.yaml --progress none";
  std::string out;
  install_build(VARIANT_LT_PLUGIN, lib);
  ASSERT_EQ(run_cmd(camp + " --shard 1/2 --out " + d + "/s1", &out), 0) << out;
  ASSERT_EQ(run_cmd(camp + " --shard 2/2 --out " + d + "/s2", &out), 0) << out;
  EXPECT_EQ(YAML::LoadFile(d + "/s1/manifest.yaml")["allocator_plugin"]["sha256"].as<std::string>(), lt);
  install_build(VARIANT_LE_PLUGIN, lib);
  ASSERT_EQ(run_cmd(camp + " --shard 2/2 --out " + d + "/s2-rebuilt", &out), 0) << out;
  // The builds differ in results: mixing them would give tables that match neither.
  EXPECT_NE(read_all(d + "/s2/system_performance.csv"), read_all(d + "/s2-rebuilt/system_performance.csv"));
  EXPECT_NE(YAML::LoadFile(d + "/s2/manifest.yaml")["fingerprint"].as<std::string>(),
            YAML::LoadFile(d + "/s2-rebuilt/manifest.yaml")["fingerprint"].as<std::string>());
  // Exit 2 and one error line naming both hashes (after the campaign's banner line, if any).
  auto refused = [&](const std::string& cmd, const std::string& what) {
    std::string o;
    EXPECT_EQ(run_cmd(cmd, &o), 2) << what << ": " << o;
    o = trimmed(o);
    const size_t at = o.find("mrtb: error: ");
    ASSERT_NE(at, std::string::npos) << what << ": " << o;
    const std::string line = o.substr(at);
    EXPECT_EQ(line.find('\n'), std::string::npos) << what << ": " << o;
    EXPECT_NE(line.find(lt), std::string::npos) << what << ": " << o;
    EXPECT_NE(line.find(le), std::string::npos) << what << ": " << o;
  };
  refused(mrtb_cmd() + " merge " + d + "/s1 " + d + "/s2-rebuilt --out " + d + "/mixed", "merge");
  EXPECT_FALSE(fs::exists(d + "/mixed"));
  const std::string journal = read_all(d + "/s1/journal.mrtbj");
  refused(camp + " --shard 1/2 --out " + d + "/s1", "resume with the other build");
  EXPECT_EQ(read_all(d + "/s1/journal.mrtbj"), journal);
  // The same build: merge and resume go on.
  ASSERT_EQ(run_cmd(mrtb_cmd() + " merge " + d + "/s1 " + d + "/s2 --out " + d + "/merged", &out), 0) << out;
  EXPECT_EQ(YAML::LoadFile(d + "/merged/manifest.yaml")["allocator_plugin"]["sha256"].as<std::string>(), lt);
  install_build(VARIANT_LT_PLUGIN, lib);
  ASSERT_EQ(run_cmd(camp + " --shard 1/2 --out " + d + "/s1", &out), 0) << out;
  EXPECT_NE(out.find("4 from earlier sessions, 0 run now"), std::string::npos) << out;
}

// ---------------- a plugin that crashes ----------------

namespace {

// A campaign of the crashing plugin next to ACBBA; it crashes (params) in the scenarios whose first
// target has x == crash_x. Returns the file.
std::string crash_campaign(const std::string& d, const std::string& name, const std::string& params) {
  const std::string path = d + "/" + name + ".yaml";
  std::ofstream(path) << "campaign: crashes\n"
                      << "base:\n  mission: {grid_size: 19, robots: 4}\n"
                      << "  allocator: {plugin: " << CRASHING_PLUGIN << ", params: " << params << "}\n"
                      << "factors:\n"
                      << "  scenario_sets:\n    - {name: t10, generate: {targets: 10, count: 6, seed: 7}}\n"
                      << "  allocators: [acbba, plugin]\n  bundle_lengths: [1, 3]\n  channels: [ideal]\n"
                      << "retries: 0\njobs: 2\ntransport: inproc\n";
  return path;
}

}  // namespace

// In process: the run whose plugin segfaults fails with the signal and the allocator call, its
// backtrace is kept, every other run's rows are those of a campaign without the crash, the campaign
// exits 3, and a resume repeats no finished run.
TEST(PluginCrash, InProcessCampaignRecordsTheCrashedRunsAndGoesOn) {
  const std::string d = tmpdir("crash-campaign");
  const auto scs = generate_scenarios(19, 6, 10, 4, 7);
  const int crash_x = scs[1].targets.front().x;
  std::set<int> crashing;  // scenario indices
  for (size_t i = 0; i < scs.size(); ++i)
    if (scs[i].targets.front().x == crash_x) crashing.insert(int(i));
  ASSERT_LT(crashing.size(), scs.size()) << "pick another generator seed: every scenario would crash";
  const std::string params = "{crash_in: choose_goal, crash_at: 2, crash_target_x: " + std::to_string(crash_x) + "}";
  std::string out;
  ASSERT_EQ(run_cmd(mrtb_cmd() + " campaign " + crash_campaign(d, "ref", "{crash_in: none}") +
                        " --progress none --out " + d + "/ref",
                    &out),
            0)
      << out;
  const std::string file = crash_campaign(d, "crash", params);
  const std::string camp = mrtb_cmd() + " campaign " + file + " --progress none --out " + d + "/out";
  ASSERT_EQ(run_cmd(camp, &out), 3) << out;
  // The failed runs: exactly the plugin's runs of the crashing scenarios, each with its reason.
  YAML::Node m = YAML::LoadFile(d + "/out/manifest.yaml");
  std::set<std::string> failed;
  const std::regex reason(
      "worker process exited with signal 11 \\(Segmentation fault\\) in allocator call choose_goal of plugin "
      "CRASHING \\(see (work/[0-9]+-a1/crash\\.log)\\)");
  for (const auto& f : m["failures"]) {
    failed.insert(f["run_id"].as<std::string>());
    const std::string err = f["error"].as<std::string>();
    std::smatch sm;
    ASSERT_TRUE(std::regex_match(err, sm, reason)) << err;
    const std::string crash_log = read_all(d + "/out/" + sm[1].str());
    EXPECT_NE(crash_log.find("mrtb worker: fatal signal 11 (Segmentation fault) in allocator call choose_goal"),
              std::string::npos)
        << crash_log;
    EXPECT_NE(crash_log.find("libmrtb_test_crashing.so"), std::string::npos) << "a frame in the plugin\n" << crash_log;
    EXPECT_NE(crash_log.find("mrtb: end of backtrace"), std::string::npos) << crash_log;
  }
  std::set<std::string> expected;
  for (int b : {1, 3})
    for (int i : crashing) {
      char id[64];
      std::snprintf(id, sizeof id, "t10/plugin/B%d/ideal/s0/trial%04d", b, scs[size_t(i)].trial_id);
      expected.insert(id);
    }
  EXPECT_EQ(failed, expected);
  EXPECT_EQ(m["counts"]["runs"].as<size_t>(), 24u);
  EXPECT_EQ(m["counts"]["failed"].as<size_t>(), expected.size());
  // Every other run's data are complete: its rows equal the campaign without the crash.
  Table got = Table::read_csv(d + "/out/system_performance.csv"), ref = Table::read_csv(d + "/ref/system_performance.csv");
  ASSERT_EQ(got.size(), ref.size());
  for (size_t i = 0; i < got.size(); ++i) {
    if (failed.count(got.get(i, "run_id"))) {
      EXPECT_EQ(got.get(i, "status"), "error") << i;
      continue;
    }
    EXPECT_EQ(got.rows()[i], ref.rows()[i]) << "row " << i << " (" << got.get(i, "run_id") << ")";
  }
  // A resume runs nothing; with one more retry only the crashed runs run (and crash) again.
  const std::string journal = read_all(d + "/out/journal.mrtbj");
  ASSERT_EQ(run_cmd(camp, &out), 3) << out;
  EXPECT_NE(out.find("24 from earlier sessions, 0 run now"), std::string::npos) << out;
  EXPECT_EQ(read_all(d + "/out/journal.mrtbj"), journal);
  ASSERT_EQ(run_cmd(camp + " --retries 1", &out), 3) << out;
  EXPECT_NE(out.find("run now"), std::string::npos) << out;
  std::map<std::string, int> attempts;
  for (auto& r : campaign::read_journal(d + "/out/journal.mrtbj").records) ++attempts[r.run_id];
  for (auto& [id, n] : attempts) EXPECT_EQ(n, failed.count(id) ? 2 : 1) << id;
  EXPECT_EQ(attempts.size(), 24u);
}

// Over DDS: the agent whose plugin segfaults leaves the signal, the allocator call and a backtrace in
// its log, and the trial's reason names the signal and the call; an abort likewise.
TEST(PluginCrash, OverDdsTheAgentLogAndTheReasonNameTheSignalAndTheCall) {
  struct Case {
    std::string how, call, signal;
  };
  for (const Case& k : {Case{"segv", "choose_goal", "signal 11 (Segmentation fault)"},
                        Case{"abort", "outbound", "signal 6 (Aborted)"}}) {
    const std::string d = tmpdir("crash-dds-" + k.how);
    RunConfig c = load_run_config(write_config(
        d, std::string("{name: plugin, plugin: ") + CRASHING_PLUGIN + ", params: {crash_in: " + k.call +
               ", crash_at: 2, crash_how: " + k.how + "}}"));
    auto scs = load_selected_scenarios(c);
    dds::DdsRunner runner(opts());
    TrialOutcome o = runner.run(c, make_trial_spec(c, scs[0]), d + "/w");
    EXPECT_EQ(o.status, TrialStatus::Error);
    const std::string where = k.signal + " in allocator call " + k.call + " of plugin CRASHING";
    std::smatch sm;
    ASSERT_TRUE(std::regex_search(o.error, sm, std::regex("agent (0[0-3]) exited with ([^\\n]*) \\(see (agent_0[0-3]\\.log)\\)")))
        << o.error;
    EXPECT_EQ(sm[2].str(), where) << o.error;
    EXPECT_EQ("agent_" + sm[1].str() + ".log", sm[3].str());
    const std::string log = read_all(d + "/w/" + sm[3].str());
    EXPECT_NE(log.find("mrtb-agent agent_" + sm[1].str() + ": fatal " + where), std::string::npos) << log;
    EXPECT_NE(log.find("mrtb: backtrace (most recent call first):"), std::string::npos) << log;
    EXPECT_NE(log.find("libmrtb_test_crashing.so"), std::string::npos) << log;
    EXPECT_NE(log.find("mrtb: end of backtrace"), std::string::npos) << log;
    const uint64_t sid = runner.last_stats().session_id;
    runner.end_session();
    EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(sid)).empty());
  }
}

// `mrtb run --transport inproc`: the trial whose plugin segfaults fails with the signal and the call
// (its backtrace kept beside its event log); the other trials' rows are those of a run without the
// crash; exit 3 with the run folder written.
TEST(PluginCrash, MrtbRunInProcessFailsTheTrialNotTheProcess) {
  const std::string d = tmpdir("crash-run");
  const auto scs = generate_scenarios(19, 3, 10, 4, 11);  // write_config's scenarios
  const int x = scs[0].targets.front().x;
  ASSERT_TRUE(scs[1].targets.front().x != x || scs[2].targets.front().x != x);
  auto cfg = [&](const std::string& params) {
    return write_config(d, std::string("{name: plugin, plugin: ") + CRASHING_PLUGIN + ", params: " + params + "}",
                        "{model: ideal}", 3);
  };
  std::string out;
  ASSERT_EQ(run_cmd(mrtb_cmd() + " run " + cfg("{crash_in: none}") + " --transport inproc --out " + d + "/ref", &out), 0)
      << out;
  ASSERT_EQ(run_cmd(mrtb_cmd() + " run " +
                        cfg("{crash_in: choose_goal, crash_at: 2, crash_target_x: " + std::to_string(x) + "}") +
                        " --transport inproc --out " + d + "/out",
                    &out),
            3)
      << out;
  YAML::Node run = YAML::LoadFile(d + "/out/run.yaml");
  EXPECT_EQ(run["exit_status"].as<int>(), 3);
  Table got = Table::read_csv(d + "/out/system_performance.csv"), ref = Table::read_csv(d + "/ref/system_performance.csv");
  ASSERT_EQ(got.size(), 3u);
  ASSERT_EQ(ref.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    const std::string id = std::to_string(scs[i].trial_id);
    const YAML::Node t = run["trials"][i];
    if (scs[i].targets.front().x == x) {
      EXPECT_EQ(t["status"].as<std::string>(), "error");
      EXPECT_EQ(t["error"].as<std::string>(),
                "worker process exited with signal 11 (Segmentation fault) in allocator call choose_goal of plugin "
                "CRASHING (see trials/trial_" + id + "/crash.log)");
      EXPECT_EQ(got.get(i, "status"), "error");
      // the reason is printed under the table, not only kept in run.yaml
      EXPECT_NE(out.find("failed trials:\n"), std::string::npos) << out;
      EXPECT_NE(out.find("  trial " + id + ": error: worker process exited with signal 11"), std::string::npos) << out;
      const std::string crash = read_all(d + "/out/trials/trial_" + id + "/crash.log");
      EXPECT_NE(crash.find("libmrtb_test_crashing.so"), std::string::npos) << crash;
    } else {
      EXPECT_EQ(t["status"].as<std::string>(), "ok") << t;
      EXPECT_EQ(got.rows()[i], ref.rows()[i]) << "trial " << id;
    }
  }
  EXPECT_NE(out.find("3 trials (" + std::to_string(3 - std::count_if(scs.begin(), scs.end(), [&](const Scenario& s) {
                                      return s.targets.front().x == x;
                                    })) + " ok"),
            std::string::npos)
      << out;
}
