#include "mrtb/orchestrator/config.hpp"
#include "mrtb/orchestrator/runner.hpp"

#include <filesystem>

#include "mrtb/agents/plugin_allocator.hpp"
#include "mrtb/orchestrator/channel_yaml.hpp"
#include "mrtb/orchestrator/yaml_util.hpp"
#include "mrtb/world/format.hpp"

namespace mrtb {

namespace fs = std::filesystem;
using yamlx::Ctx;

RunConfig load_run_config(const std::string& path) {
  YAML::Node root = yamlx::load_file(path);
  fs::path base = fs::path(path).parent_path();
  return parse_run_config(root, path, base.empty() ? "." : base.string());
}

RunConfig parse_run_config(const YAML::Node& root, const std::string& file, const std::string& base_dir) {
  Ctx ctx(file);
  RunConfig c;
  c.source_file = file;
  if (!root || root.IsNull()) throw InputError(file + ": empty config");
  ctx.only_keys(root, "", {"mission", "allocator", "channel", "timing", "planner", "shell", "caps", "seed",
                           "testbed", "output"});

  // mission
  {
    auto n = root["mission"];
    const std::string p = "mission";
    if (!n) ctx.fail(p, "is required");
    ctx.only_keys(n, p, {"grid_size", "robots", "layout", "scenario_file", "first_trial", "num_trials"});
    auto& m = c.mission;
    m.grid_size = ctx.get<int>(n, p, "grid_size", m.grid_size);
    if (m.grid_size < 2) ctx.fail("mission.grid_size", "must be >= 2 (got " + std::to_string(m.grid_size) + ")");
    if (m.grid_size > kMaxGridSide)
      ctx.fail("mission.grid_size", "must be <= " + std::to_string(kMaxGridSide) + " (got " +
                                        std::to_string(m.grid_size) + ")");
    m.robots = ctx.get<int>(n, p, "robots", m.robots);
    if (m.robots < 1) ctx.fail("mission.robots", "must be >= 1 (got " + std::to_string(m.robots) + ")");
    if (m.robots > m.grid_size)
      ctx.fail("mission.robots", "more robots (" + std::to_string(m.robots) + ") than the grid side (" +
                                     std::to_string(m.grid_size) + ")");
    if (m.robots > kMaxRobots)
      ctx.fail("mission.robots", "at most " + std::to_string(kMaxRobots) + " robots (two-digit ids; got " +
                                     std::to_string(m.robots) + ")");
    m.layout = ctx.get<std::string>(n, p, "layout", m.layout);
    if (m.layout != "edge_even") ctx.fail("mission.layout", "only 'edge_even' is supported (got '" + m.layout + "')");
    m.scenario_file = ctx.require<std::string>(n, p, "scenario_file");
    fs::path sp(m.scenario_file);
    m.scenario_path = sp.is_absolute() ? sp.string() : (fs::path(base_dir) / sp).lexically_normal().string();
    m.first_trial = ctx.get<int>(n, p, "first_trial", 0);
    if (m.first_trial < 0) ctx.fail("mission.first_trial", "must be >= 0");
    m.num_trials = ctx.get_opt<int>(n, p, "num_trials");
    if (m.num_trials && *m.num_trials < 1) ctx.fail("mission.num_trials", "must be >= 1");
    if (m.num_trials && *m.num_trials > kMaxScenarioRows)
      ctx.fail("mission.num_trials", "must be <= " + std::to_string(kMaxScenarioRows));
  }
  // allocator
  {
    auto n = root["allocator"];
    const std::string p = "allocator";
    ctx.only_keys(n, p, {"name", "bundle_length", "max_candidate_cells", "hipc_stall_recovery", "plugin",
                         "plugin_path", "params"});
    auto& a = c.allocator;
    a.name = ctx.get<std::string>(n, p, "name", "acbba");
    auto names = allocator_names();
    names.push_back(kPluginAllocatorName);
    if (std::find(names.begin(), names.end(), a.name) == names.end()) {
      std::string known;
      for (auto& s : names) known += (known.empty() ? "" : ", ") + s;
      ctx.fail("allocator.name", "unknown allocator '" + a.name + "' (known: " + known + ")");
    }
    // plugin (docs/writing-an-allocator.md): found, loaded, version-checked and its params validated
    // here, so a bad plugin is a config error before any process starts.
    std::vector<std::string> search;
    if (n && n["plugin_path"]) {
      auto sp = n["plugin_path"];
      if (!sp.IsSequence()) ctx.fail("allocator.plugin_path", "must be a list of folders");
      for (auto e : sp) {
        fs::path d(ctx.as<std::string>(e, "allocator.plugin_path"));
        search.push_back((d.is_absolute() ? d : fs::path(base_dir) / d).lexically_normal().string());
      }
    }
    std::map<std::string, std::string> given;
    if (n && n["params"] && !n["params"].IsNull()) {
      auto pm = n["params"];
      if (!pm.IsMap()) ctx.fail("allocator.params", "must be a mapping of names to scalars");
      for (auto it = pm.begin(); it != pm.end(); ++it) {
        std::string k = ctx.as<std::string>(it->first, "allocator.params");
        if (!it->second.IsScalar()) ctx.fail("allocator.params." + k, "must be a scalar (number, string or bool)");
        given[k] = it->second.Scalar();
      }
    }
    std::string plugin_spec = ctx.get<std::string>(n, p, "plugin", "");
    if (a.name == kPluginAllocatorName && plugin_spec.empty())
      ctx.fail("allocator.plugin", "is required with allocator.name: plugin (the plugin library's file)");
    if (plugin_spec.empty()) {
      if (!given.empty()) ctx.fail("allocator.params", "only with allocator.plugin");
      if (!search.empty()) ctx.fail("allocator.plugin_path", "only with allocator.plugin");
    } else {
      try {
        a.plugin = find_allocator_plugin(plugin_spec, base_dir, search);
        const LoadedPlugin& lp = load_allocator_plugin(a.plugin);
        try {
          a.params = resolve_plugin_params(lp, given);
        } catch (const PluginError& e) {
          ctx.fail("allocator.params", e.what());
        }
      } catch (const PluginError& e) {
        ctx.fail("allocator.plugin", e.what());
      }
    }
    a.bundle_length = ctx.get<int>(n, p, "bundle_length", 3);
    if (a.bundle_length < 1)
      ctx.fail("allocator.bundle_length", "must be >= 1 (got " + std::to_string(a.bundle_length) + ")");
    if (a.bundle_length > kMaxBundleLength)
      ctx.fail("allocator.bundle_length", "must be <= " + std::to_string(kMaxBundleLength) + " (got " +
                                              std::to_string(a.bundle_length) + ")");
    a.max_candidate_cells = ctx.get_opt<int>(n, p, "max_candidate_cells");
    if (a.max_candidate_cells && *a.max_candidate_cells < 1) ctx.fail("allocator.max_candidate_cells", "must be >= 1");
    std::string hs = ctx.get<std::string>(n, p, "hipc_stall_recovery", "mark_peers");
    if (hs == "mark_peers") a.hipc_stall_recovery = HipcStallRecovery::MarkPeers;
    else if (hs == "reset_only") a.hipc_stall_recovery = HipcStallRecovery::ResetOnly;
    else ctx.fail("allocator.hipc_stall_recovery", "must be mark_peers or reset_only (got '" + hs + "')");
  }
  c.channel = parse_channel(ctx, root["channel"], "channel", c.mission.robots);
  // timing
  {
    auto n = root["timing"];
    const std::string p = "timing";
    ctx.only_keys(n, p, {"turn_quarter_s", "replan_delay_s", "no_goal_delay_s", "collision_intent_settle_s",
                         "collision_goal_backoff_max_s", "quarantine_schedule_s", "stalled_allocation_recovery_s",
                         "async_step_mean_s", "async_step_jitter_s", "async_min_delay_s", "async_max_delay_s",
                         "async_initial_spread_s"});
    auto nonneg = [&](const char* key, double& v) {
      v = ctx.get<double>(n, p, key, v);
      ctx.check_min(v, 0.0, Ctx::join(p, key));
    };
    auto& s = c.shell;
    auto& sc = c.scheduler;
    nonneg("turn_quarter_s", s.turn_quarter_s);
    nonneg("replan_delay_s", s.replan_delay_s);
    nonneg("no_goal_delay_s", s.no_goal_delay_s);
    nonneg("collision_intent_settle_s", s.collision_intent_settle_s);
    nonneg("collision_goal_backoff_max_s", s.collision_goal_backoff_max_s);
    nonneg("stalled_allocation_recovery_s", s.stalled_allocation_recovery_s);
    nonneg("async_step_mean_s", sc.async_step_mean_s);
    nonneg("async_step_jitter_s", sc.async_step_jitter_s);
    nonneg("async_min_delay_s", sc.async_min_delay_s);
    nonneg("async_max_delay_s", sc.async_max_delay_s);
    nonneg("async_initial_spread_s", sc.async_initial_spread_s);
    if (sc.async_min_delay_s > sc.async_max_delay_s)
      ctx.fail("timing.async_min_delay_s", "must not exceed timing.async_max_delay_s");
    if (n && n["quarantine_schedule_s"]) {
      auto q = n["quarantine_schedule_s"];
      if (!q.IsSequence() || q.size() == 0) ctx.fail("timing.quarantine_schedule_s", "must be a non-empty list of seconds");
      s.quarantine_schedule_s.clear();
      for (auto e : q) {
        double v = ctx.as<double>(e, "timing.quarantine_schedule_s");
        ctx.check_min(v, 0.0, "timing.quarantine_schedule_s");
        s.quarantine_schedule_s.push_back(v);
      }
    }
  }
  // planner
  {
    auto n = root["planner"];
    const std::string p = "planner";
    ctx.only_keys(n, p, {"move_cost", "turn_cost", "visited_step_penalty", "reward_factor", "min_step_cost"});
    auto& pl = c.shell.planner;
    pl.move_cost = ctx.get<double>(n, p, "move_cost", pl.move_cost);
    pl.turn_cost = ctx.get<double>(n, p, "turn_cost", pl.turn_cost);
    pl.visited_step_penalty = ctx.get<double>(n, p, "visited_step_penalty", pl.visited_step_penalty);
    pl.reward_factor = ctx.get<double>(n, p, "reward_factor", pl.reward_factor);
    pl.min_step_cost = ctx.get<double>(n, p, "min_step_cost", pl.min_step_cost);
    if (pl.min_step_cost <= 0) ctx.fail("planner.min_step_cost", "must be > 0");
  }
  // shell
  {
    auto n = root["shell"];
    ctx.only_keys(n, "shell", {"blocked_goal_rule"});
    std::string r = ctx.get<std::string>(n, "shell", "blocked_goal_rule", "legacy");
    if (r == "legacy") c.shell.blocked_goal_rule = BlockedGoalRule::Legacy;
    else if (r == "schedule") c.shell.blocked_goal_rule = BlockedGoalRule::Schedule;
    else ctx.fail("shell.blocked_goal_rule", "must be legacy or schedule (got '" + r + "')");
  }
  // caps
  {
    auto n = root["caps"];
    ctx.only_keys(n, "caps", {"max_events", "max_stagnant_events"});
    c.caps.max_events = ctx.get<long>(n, "caps", "max_events", c.caps.max_events);
    c.caps.max_stagnant_events = ctx.get<long>(n, "caps", "max_stagnant_events", c.caps.max_stagnant_events);
    if (c.caps.max_events < 1) ctx.fail("caps.max_events", "must be >= 1");
    if (c.caps.max_stagnant_events < 1) ctx.fail("caps.max_stagnant_events", "must be >= 1");
    for (auto [key, v] : {std::pair<const char*, long>{"caps.max_events", c.caps.max_events},
                          {"caps.max_stagnant_events", c.caps.max_stagnant_events}})
      if (v > kMaxCapEvents) ctx.fail(key, "must be <= " + std::to_string(kMaxCapEvents) + " (got " + std::to_string(v) + ")");
  }
  // seed
  if (auto n = root["seed"]) {
    if (n.IsScalar()) {
      long v = ctx.as<long>(n, "seed");
      if (v < 0) ctx.fail("seed", "must be >= 0");
      c.seed.base = uint64_t(v);
    } else {
      ctx.only_keys(n, "seed", {"base", "mode"});
      long v = ctx.get<long>(n, "seed", "base", 0);
      if (v < 0) ctx.fail("seed.base", "must be >= 0");
      c.seed.base = uint64_t(v);
      std::string m = ctx.get<std::string>(n, "seed", "mode", "per_trial");
      if (m == "per_trial") c.seed.mode = SeedMode::PerTrial;
      else if (m == "run_trials") c.seed.mode = SeedMode::RunTrials;
      else ctx.fail("seed.mode", "must be per_trial or run_trials (got '" + m + "')");
    }
  }
  // testbed
  {
    auto n = root["testbed"];
    const std::string p = "testbed";
    ctx.only_keys(n, p, {"transport", "wall_clock_limit_s", "teardown_grace_s", "clock", "realtime_scale", "domain_base",
                        "reuse_processes"});
    auto& t = c.testbed;
    t.transport = ctx.get<std::string>(n, p, "transport", t.transport);
    if (const std::string e = transport_error(t.transport); !e.empty()) ctx.fail("testbed.transport", e);
    t.wall_clock_limit_s = ctx.get<double>(n, p, "wall_clock_limit_s", t.wall_clock_limit_s);
    if (t.wall_clock_limit_s <= 0) ctx.fail("testbed.wall_clock_limit_s", "must be > 0");
    ctx.check_range(t.wall_clock_limit_s, 0, kMaxSeconds, "testbed.wall_clock_limit_s");
    t.teardown_grace_s = ctx.get<double>(n, p, "teardown_grace_s", t.teardown_grace_s);
    ctx.check_range(t.teardown_grace_s, 0.0, kMaxSeconds, "testbed.teardown_grace_s");
    t.clock = ctx.get<std::string>(n, p, "clock", t.clock);
    if (t.clock != "virtual" && t.clock != "realtime")
      ctx.fail("testbed.clock", "must be virtual or realtime (got '" + t.clock + "')");
    t.realtime_scale = ctx.get<double>(n, p, "realtime_scale", t.realtime_scale);
    if (t.realtime_scale <= 0) ctx.fail("testbed.realtime_scale", "must be > 0");
    t.domain_base = ctx.get<int>(n, p, "domain_base", t.domain_base);
    ctx.check_range(t.domain_base, 0, 132, "testbed.domain_base");
    t.reuse_processes = ctx.get<bool>(n, p, "reuse_processes", t.reuse_processes);
  }
  // output
  if (auto n = root["output"]) {
    ctx.only_keys(n, "output", {"dir"});
    c.output_dir = ctx.get<std::string>(n, "output", "dir", c.output_dir);
  }
  // The scenario file must load (fail before anything starts).
  (void)load_selected_scenarios(c);
  return c;
}

std::vector<Cell> mission_starts(const MissionConfig& m) { return edge_even_starts(m.grid_size, m.robots); }

std::vector<Scenario> load_selected_scenarios(const RunConfig& c) {
  const auto& m = c.mission;
  std::vector<Scenario> all;
  try {
    all = load_scenarios(m.scenario_path, m.grid_size, mission_starts(m));
  } catch (const InputError& e) {
    // Name the config file and the key, then what is wrong with the file.
    throw InputError(c.source_file + ": key 'mission.scenario_file' ('" + m.scenario_file + "'): " + e.what());
  }
  if (m.first_trial >= int(all.size()))
    throw InputError(c.source_file + ": key 'mission.first_trial': " + std::to_string(m.first_trial) +
                     " is past the last row of " + m.scenario_path + " (" + std::to_string(all.size()) + " rows)");
  int end = int(all.size());
  if (m.num_trials) end = std::min(end, m.first_trial + *m.num_trials);
  return std::vector<Scenario>(all.begin() + m.first_trial, all.begin() + end);
}

uint64_t trial_seed(const SeedConfig& s, int trial_id) {
  return s.mode == SeedMode::PerTrial ? s.base + uint64_t(trial_id) : s.base + 1009ULL * uint64_t(trial_id);
}

TrialSpec make_trial_spec(const RunConfig& c, const Scenario& sc) {
  TrialSpec t;
  t.grid_side = c.mission.grid_size;
  t.robots = c.mission.robots;
  t.starts = mission_starts(c.mission);
  t.scenario = sc;
  t.seed = trial_seed(c.seed, sc.trial_id);
  t.allocator = c.allocator;
  t.allocator.trial_seed = t.seed;
  t.channel = c.channel;
  t.shell = c.shell;
  t.scheduler = c.scheduler;
  t.caps = c.caps;
  return t;
}

std::string dump_run_config(const RunConfig& c) {
  YAML::Emitter o;
  auto num = [](double v) { return py_repr(v); };
  o << YAML::BeginMap;
  o << YAML::Key << "mission" << YAML::Value << YAML::BeginMap;
  o << YAML::Key << "grid_size" << YAML::Value << c.mission.grid_size;
  o << YAML::Key << "robots" << YAML::Value << c.mission.robots;
  o << YAML::Key << "layout" << YAML::Value << c.mission.layout;
  o << YAML::Key << "scenario_file" << YAML::Value << fs::absolute(c.mission.scenario_path).lexically_normal().string();
  o << YAML::Key << "first_trial" << YAML::Value << c.mission.first_trial;
  if (c.mission.num_trials) o << YAML::Key << "num_trials" << YAML::Value << *c.mission.num_trials;
  o << YAML::EndMap;
  o << YAML::Key << "allocator" << YAML::Value << YAML::BeginMap;
  o << YAML::Key << "name" << YAML::Value << c.allocator.name;
  o << YAML::Key << "bundle_length" << YAML::Value << c.allocator.bundle_length;
  if (c.allocator.max_candidate_cells)
    o << YAML::Key << "max_candidate_cells" << YAML::Value << *c.allocator.max_candidate_cells;
  o << YAML::Key << "hipc_stall_recovery" << YAML::Value
    << (c.allocator.hipc_stall_recovery == HipcStallRecovery::MarkPeers ? "mark_peers" : "reset_only");
  if (!c.allocator.plugin.empty()) {
    o << YAML::Key << "plugin" << YAML::Value << c.allocator.plugin;
    o << YAML::Key << "params" << YAML::Value << YAML::BeginMap;
    for (auto& [k, v] : c.allocator.params) o << YAML::Key << k << YAML::Value << v;
    o << YAML::EndMap;
  }
  o << YAML::EndMap;
  o << YAML::Key << "channel" << YAML::Value;
  emit_channel(o, c.channel);
  o << YAML::Key << "timing" << YAML::Value << YAML::BeginMap;
  o << YAML::Key << "turn_quarter_s" << YAML::Value << num(c.shell.turn_quarter_s);
  o << YAML::Key << "replan_delay_s" << YAML::Value << num(c.shell.replan_delay_s);
  o << YAML::Key << "no_goal_delay_s" << YAML::Value << num(c.shell.no_goal_delay_s);
  o << YAML::Key << "collision_intent_settle_s" << YAML::Value << num(c.shell.collision_intent_settle_s);
  o << YAML::Key << "collision_goal_backoff_max_s" << YAML::Value << num(c.shell.collision_goal_backoff_max_s);
  o << YAML::Key << "quarantine_schedule_s" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (double q : c.shell.quarantine_schedule_s) o << num(q);
  o << YAML::EndSeq;
  o << YAML::Key << "stalled_allocation_recovery_s" << YAML::Value << num(c.shell.stalled_allocation_recovery_s);
  o << YAML::Key << "async_step_mean_s" << YAML::Value << num(c.scheduler.async_step_mean_s);
  o << YAML::Key << "async_step_jitter_s" << YAML::Value << num(c.scheduler.async_step_jitter_s);
  o << YAML::Key << "async_min_delay_s" << YAML::Value << num(c.scheduler.async_min_delay_s);
  o << YAML::Key << "async_max_delay_s" << YAML::Value << num(c.scheduler.async_max_delay_s);
  o << YAML::Key << "async_initial_spread_s" << YAML::Value << num(c.scheduler.async_initial_spread_s);
  o << YAML::EndMap;
  const auto& pl = c.shell.planner;
  o << YAML::Key << "planner" << YAML::Value << YAML::BeginMap;
  o << YAML::Key << "move_cost" << YAML::Value << num(pl.move_cost);
  o << YAML::Key << "turn_cost" << YAML::Value << num(pl.turn_cost);
  o << YAML::Key << "visited_step_penalty" << YAML::Value << num(pl.visited_step_penalty);
  o << YAML::Key << "reward_factor" << YAML::Value << num(pl.reward_factor);
  o << YAML::Key << "min_step_cost" << YAML::Value << num(pl.min_step_cost);
  o << YAML::EndMap;
  o << YAML::Key << "shell" << YAML::Value << YAML::BeginMap;
  o << YAML::Key << "blocked_goal_rule" << YAML::Value
    << (c.shell.blocked_goal_rule == BlockedGoalRule::Legacy ? "legacy" : "schedule");
  o << YAML::EndMap;
  o << YAML::Key << "caps" << YAML::Value << YAML::BeginMap;
  o << YAML::Key << "max_events" << YAML::Value << c.caps.max_events;
  o << YAML::Key << "max_stagnant_events" << YAML::Value << c.caps.max_stagnant_events;
  o << YAML::EndMap;
  o << YAML::Key << "seed" << YAML::Value << YAML::BeginMap;
  o << YAML::Key << "base" << YAML::Value << c.seed.base;
  o << YAML::Key << "mode" << YAML::Value << (c.seed.mode == SeedMode::PerTrial ? "per_trial" : "run_trials");
  o << YAML::EndMap;
  o << YAML::Key << "testbed" << YAML::Value << YAML::BeginMap;
  o << YAML::Key << "transport" << YAML::Value << c.testbed.transport;
  o << YAML::Key << "wall_clock_limit_s" << YAML::Value << num(c.testbed.wall_clock_limit_s);
  o << YAML::Key << "teardown_grace_s" << YAML::Value << num(c.testbed.teardown_grace_s);
  o << YAML::Key << "clock" << YAML::Value << c.testbed.clock;
  o << YAML::Key << "realtime_scale" << YAML::Value << num(c.testbed.realtime_scale);
  o << YAML::Key << "domain_base" << YAML::Value << c.testbed.domain_base;
  o << YAML::Key << "reuse_processes" << YAML::Value << c.testbed.reuse_processes;
  o << YAML::EndMap;
  o << YAML::Key << "output" << YAML::Value << YAML::BeginMap;
  o << YAML::Key << "dir" << YAML::Value << c.output_dir;
  o << YAML::EndMap;
  o << YAML::EndMap;
  return std::string(o.c_str()) + "\n";
}

}  // namespace mrtb
