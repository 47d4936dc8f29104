#include "mrtb/description/sections.hpp"

#include <algorithm>
#include <filesystem>
#include <map>

#include "mrtb/core/format.hpp"
#include "mrtb/robot/plugin_allocator.hpp"

namespace mrtb {

namespace fs = std::filesystem;
using yamlx::Ctx;

namespace {

// allocator.plugin_path: the folders searched for a plugin given by name, resolved against `base_dir`.
std::vector<std::string> plugin_search_path(const Ctx& ctx, const YAML::Node& n, const std::string& base_dir) {
  std::vector<std::string> search;
  if (n && n["plugin_path"]) {
    auto sp = n["plugin_path"];
    if (!sp.IsSequence()) ctx.fail("allocator.plugin_path", "must be a list of folders");
    for (auto e : sp) {
      fs::path d(ctx.as<std::string>(e, "allocator.plugin_path"));
      search.push_back((d.is_absolute() ? d : fs::path(base_dir) / d).lexically_normal().string());
    }
  }
  return search;
}

std::map<std::string, std::string> given_params(const Ctx& ctx, const YAML::Node& n) {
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
  return given;
}

// The plugin of `a` (a.name may be any allocator: a campaign's base may carry one for its plugin level).
void parse_plugin(const Ctx& ctx, const YAML::Node& n, const std::string& base_dir, AllocatorConfig& a) {
  const std::vector<std::string> search = plugin_search_path(ctx, n, base_dir);
  const std::map<std::string, std::string> given = given_params(ctx, n);
  std::string plugin_spec = ctx.get<std::string>(n, "allocator", "plugin", "");
  const std::string pinned = ctx.get<std::string>(n, "allocator", "plugin_sha256", "");
  if (!pinned.empty() && (pinned.size() != 64 || pinned.find_first_not_of("0123456789abcdef") != std::string::npos))
    ctx.fail("allocator.plugin_sha256", "must be 64 lowercase hex digits (a SHA-256), got '" + pinned + "'");
  if (a.name == kPluginAllocatorName && plugin_spec.empty())
    ctx.fail("allocator.plugin", "is required with allocator.name: plugin (the plugin library's file)");
  if (plugin_spec.empty()) {
    if (!given.empty()) ctx.fail("allocator.params", "only with allocator.plugin");
    if (!search.empty()) ctx.fail("allocator.plugin_path", "only with allocator.plugin");
    if (!pinned.empty()) ctx.fail("allocator.plugin_sha256", "only with allocator.plugin");
    return;
  }
  try {
    a.plugin = find_allocator_plugin(plugin_spec, base_dir, search);
    const LoadedPlugin& lp = load_allocator_plugin(a.plugin);
    // A pinned build (config_used.yaml of an earlier run, a trial description): the library must be
    // the one that ran then.
    if (!pinned.empty() && pinned != lp.sha256)
      ctx.fail("allocator.plugin_sha256", a.plugin + " has sha256 " + lp.sha256 + ", not " + pinned +
                                              " (the plugin was rebuilt or replaced since)");
    a.plugin_sha256 = lp.sha256;
    try {
      a.params = resolve_plugin_params(lp, given);
    } catch (const PluginError& e) {
      ctx.fail("allocator.params", e.what());
    }
  } catch (const PluginError& e) {
    ctx.fail("allocator.plugin", e.what());
  }
}

}  // namespace

AllocatorConfig parse_allocator(const Ctx& ctx, const YAML::Node& n, const std::string& base_dir) {
  const std::string p = "allocator";
  ctx.only_keys(n, p,
                {"name", "bundle_length", "max_candidate_cells", "hipc_stall_recovery", "plugin", "plugin_path",
                 "params", "plugin_sha256"});
  AllocatorConfig a;
  a.name = ctx.get<std::string>(n, p, "name", "acbba");
  auto names = allocator_names();
  names.push_back(kPluginAllocatorName);
  if (std::find(names.begin(), names.end(), a.name) == names.end()) {
    std::string known;
    for (auto& s : names) known += (known.empty() ? "" : ", ") + s;
    ctx.fail("allocator.name", "unknown allocator '" + a.name + "' (known: " + known + ")");
  }
  parse_plugin(ctx, n, base_dir, a);
  a.bundle_length = ctx.get<int>(n, p, "bundle_length", 3);
  if (a.bundle_length < 1)
    ctx.fail("allocator.bundle_length", "must be >= 1 (got " + std::to_string(a.bundle_length) + ")");
  if (a.bundle_length > kMaxBundleLength)
    ctx.fail("allocator.bundle_length",
             "must be <= " + std::to_string(kMaxBundleLength) + " (got " + std::to_string(a.bundle_length) + ")");
  a.max_candidate_cells = ctx.get_opt<int>(n, p, "max_candidate_cells");
  if (a.max_candidate_cells && *a.max_candidate_cells < 1) ctx.fail("allocator.max_candidate_cells", "must be >= 1");
  std::string hs = ctx.get<std::string>(n, p, "hipc_stall_recovery", "mark_peers");
  if (hs == "mark_peers")
    a.hipc_stall_recovery = HipcStallRecovery::MarkPeers;
  else if (hs == "reset_only")
    a.hipc_stall_recovery = HipcStallRecovery::ResetOnly;
  else
    ctx.fail("allocator.hipc_stall_recovery", "must be mark_peers or reset_only (got '" + hs + "')");
  return a;
}

void emit_allocator(YAML::Emitter& o, const AllocatorConfig& a) {
  o << YAML::BeginMap;
  o << YAML::Key << "name" << YAML::Value << a.name;
  o << YAML::Key << "bundle_length" << YAML::Value << a.bundle_length;
  if (a.max_candidate_cells) o << YAML::Key << "max_candidate_cells" << YAML::Value << *a.max_candidate_cells;
  o << YAML::Key << "hipc_stall_recovery" << YAML::Value
    << (a.hipc_stall_recovery == HipcStallRecovery::MarkPeers ? "mark_peers" : "reset_only");
  if (!a.plugin.empty()) {
    o << YAML::Key << "plugin" << YAML::Value << a.plugin;
    if (!a.plugin_sha256.empty()) o << YAML::Key << "plugin_sha256" << YAML::Value << a.plugin_sha256;
    o << YAML::Key << "params" << YAML::Value << YAML::BeginMap;
    for (auto& [k, v] : a.params) o << YAML::Key << k << YAML::Value << v;
    o << YAML::EndMap;
  }
  o << YAML::EndMap;
}

void parse_timing(const Ctx& ctx, const YAML::Node& n, ShellConfig& s, SchedulerConfig& sc) {
  const std::string p = "timing";
  ctx.only_keys(
      n, p,
      {"turn_quarter_s", "replan_delay_s", "no_goal_delay_s", "collision_intent_settle_s",
       "collision_goal_backoff_max_s", "quarantine_schedule_s", "stalled_allocation_recovery_s", "async_step_mean_s",
       "async_step_jitter_s", "async_min_delay_s", "async_max_delay_s", "async_initial_spread_s"});
  auto nonneg = [&](const char* key, double& v) {
    v = ctx.get<double>(n, p, key, v);
    ctx.check_min(v, 0.0, Ctx::join(p, key));
  };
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
    if (!q.IsSequence() || q.size() == 0)
      ctx.fail("timing.quarantine_schedule_s", "must be a non-empty list of seconds");
    s.quarantine_schedule_s.clear();
    for (auto e : q) {
      double v = ctx.as<double>(e, "timing.quarantine_schedule_s");
      ctx.check_min(v, 0.0, "timing.quarantine_schedule_s");
      s.quarantine_schedule_s.push_back(v);
    }
  }
}

void emit_timing(YAML::Emitter& o, const ShellConfig& s, const SchedulerConfig& sc) {
  auto num = [](double v) { return py_repr(v); };
  o << YAML::BeginMap;
  o << YAML::Key << "turn_quarter_s" << YAML::Value << num(s.turn_quarter_s);
  o << YAML::Key << "replan_delay_s" << YAML::Value << num(s.replan_delay_s);
  o << YAML::Key << "no_goal_delay_s" << YAML::Value << num(s.no_goal_delay_s);
  o << YAML::Key << "collision_intent_settle_s" << YAML::Value << num(s.collision_intent_settle_s);
  o << YAML::Key << "collision_goal_backoff_max_s" << YAML::Value << num(s.collision_goal_backoff_max_s);
  o << YAML::Key << "quarantine_schedule_s" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (double q : s.quarantine_schedule_s) o << num(q);
  o << YAML::EndSeq;
  o << YAML::Key << "stalled_allocation_recovery_s" << YAML::Value << num(s.stalled_allocation_recovery_s);
  o << YAML::Key << "async_step_mean_s" << YAML::Value << num(sc.async_step_mean_s);
  o << YAML::Key << "async_step_jitter_s" << YAML::Value << num(sc.async_step_jitter_s);
  o << YAML::Key << "async_min_delay_s" << YAML::Value << num(sc.async_min_delay_s);
  o << YAML::Key << "async_max_delay_s" << YAML::Value << num(sc.async_max_delay_s);
  o << YAML::Key << "async_initial_spread_s" << YAML::Value << num(sc.async_initial_spread_s);
  o << YAML::EndMap;
}

void parse_planner(const Ctx& ctx, const YAML::Node& n, PlannerConfig& pl) {
  const std::string p = "planner";
  ctx.only_keys(n, p, {"move_cost", "turn_cost", "visited_step_penalty", "reward_factor", "min_step_cost"});
  pl.move_cost = ctx.get<double>(n, p, "move_cost", pl.move_cost);
  pl.turn_cost = ctx.get<double>(n, p, "turn_cost", pl.turn_cost);
  pl.visited_step_penalty = ctx.get<double>(n, p, "visited_step_penalty", pl.visited_step_penalty);
  pl.reward_factor = ctx.get<double>(n, p, "reward_factor", pl.reward_factor);
  pl.min_step_cost = ctx.get<double>(n, p, "min_step_cost", pl.min_step_cost);
  if (pl.min_step_cost <= 0) ctx.fail("planner.min_step_cost", "must be > 0");
}

void emit_planner(YAML::Emitter& o, const PlannerConfig& pl) {
  auto num = [](double v) { return py_repr(v); };
  o << YAML::BeginMap;
  o << YAML::Key << "move_cost" << YAML::Value << num(pl.move_cost);
  o << YAML::Key << "turn_cost" << YAML::Value << num(pl.turn_cost);
  o << YAML::Key << "visited_step_penalty" << YAML::Value << num(pl.visited_step_penalty);
  o << YAML::Key << "reward_factor" << YAML::Value << num(pl.reward_factor);
  o << YAML::Key << "min_step_cost" << YAML::Value << num(pl.min_step_cost);
  o << YAML::EndMap;
}

void parse_shell(const Ctx& ctx, const YAML::Node& n, ShellConfig& s) {
  ctx.only_keys(n, "shell", {"blocked_goal_rule"});
  std::string r = ctx.get<std::string>(n, "shell", "blocked_goal_rule", "legacy");
  if (r == "legacy")
    s.blocked_goal_rule = BlockedGoalRule::Legacy;
  else if (r == "schedule")
    s.blocked_goal_rule = BlockedGoalRule::Schedule;
  else
    ctx.fail("shell.blocked_goal_rule", "must be legacy or schedule (got '" + r + "')");
}

void emit_shell(YAML::Emitter& o, const ShellConfig& s) {
  o << YAML::BeginMap;
  o << YAML::Key << "blocked_goal_rule" << YAML::Value
    << (s.blocked_goal_rule == BlockedGoalRule::Legacy ? "legacy" : "schedule");
  o << YAML::EndMap;
}

CapsConfig parse_caps(const Ctx& ctx, const YAML::Node& n) {
  CapsConfig c;
  ctx.only_keys(n, "caps", {"max_events", "max_stagnant_events"});
  c.max_events = ctx.get<long>(n, "caps", "max_events", c.max_events);
  c.max_stagnant_events = ctx.get<long>(n, "caps", "max_stagnant_events", c.max_stagnant_events);
  if (c.max_events < 1) ctx.fail("caps.max_events", "must be >= 1");
  if (c.max_stagnant_events < 1) ctx.fail("caps.max_stagnant_events", "must be >= 1");
  for (auto [key, v] : {std::pair<const char*, long>{"caps.max_events", c.max_events},
                        {"caps.max_stagnant_events", c.max_stagnant_events}})
    if (v > kMaxCapEvents)
      ctx.fail(key, "must be <= " + std::to_string(kMaxCapEvents) + " (got " + std::to_string(v) + ")");
  return c;
}

void emit_caps(YAML::Emitter& o, const CapsConfig& c) {
  o << YAML::BeginMap;
  o << YAML::Key << "max_events" << YAML::Value << c.max_events;
  o << YAML::Key << "max_stagnant_events" << YAML::Value << c.max_stagnant_events;
  o << YAML::EndMap;
}

}  // namespace mrtb
