#include "mrtb/description/sections.hpp"

#include "mrtb/description/python_allocator_config.hpp"

#include <algorithm>
#include <filesystem>
#include <map>

#include "mrtb/core/format.hpp"
#include "mrtb/description/archive.hpp"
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
  std::map<std::string, std::string> given = given_params(ctx, n);
  std::string plugin_spec = ctx.get<std::string>(n, "allocator", "plugin", "");
  // name: python (docs/python.md): the PYTHON plugin with the module, class and path as its reserved params.
  const bool python = a.name == kPythonAllocatorName || (n && n["module"]);
  if (python)
    python_allocator_params(ctx, n, base_dir, plugin_spec, given, a);
  else if (n && (n["class"] || n["path"]))
    ctx.fail(n["class"] ? "allocator.class" : "allocator.path", "only with allocator.module");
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
      ctx.fail(python ? python_param_key(e.what()) : "allocator.params", e.what());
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
                 "params", "plugin_sha256", "module", "class", "path"});
  AllocatorConfig a;
  a.name = ctx.get<std::string>(n, p, "name", "acbba");
  auto names = allocator_names();
  names.push_back(kPluginAllocatorName);
  names.push_back(kPythonAllocatorName);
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
  archive::load_section(ctx, n, "timing", [&](auto* a) {
    s.SerializeTiming(a);
    sc.Serialize(a);
  });
  if (sc.async_min_delay_s > sc.async_max_delay_s)
    ctx.fail("timing.async_min_delay_s", "must not exceed timing.async_max_delay_s");
}

void emit_timing(YAML::Emitter& o, const ShellConfig& s0, const SchedulerConfig& sc0) {
  ShellConfig s = s0;
  SchedulerConfig sc = sc0;
  archive::dump_section(o, [&](auto* a) {
    s.SerializeTiming(a);
    sc.Serialize(a);
  });
}

void parse_planner(const Ctx& ctx, const YAML::Node& n, PlannerConfig& pl) {
  archive::load_section(ctx, n, "planner", [&](auto* a) { pl.Serialize(a); });
}

void emit_planner(YAML::Emitter& o, const PlannerConfig& pl0) {
  PlannerConfig pl = pl0;
  archive::dump_section(o, [&](auto* a) { pl.Serialize(a); });
}

void parse_shell(const Ctx& ctx, const YAML::Node& n, ShellConfig& s) {
  archive::load_section(ctx, n, "shell", [&](auto* a) { s.Serialize(a); });
}

void emit_shell(YAML::Emitter& o, const ShellConfig& s0) {
  ShellConfig s = s0;
  archive::dump_section(o, [&](auto* a) { s.Serialize(a); });
}

CapsConfig parse_caps(const Ctx& ctx, const YAML::Node& n) {
  CapsConfig c;
  archive::load_section(ctx, n, "caps", [&](auto* a) { c.Serialize(a); });
  return c;
}

void emit_caps(YAML::Emitter& o, const CapsConfig& c0) {
  CapsConfig c = c0;
  archive::dump_section(o, [&](auto* a) { c.Serialize(a); });
}

}  // namespace mrtb
