#include "mrtb/description/sections.hpp"

#include "mrtb/description/python_allocator_config.hpp"

#include <algorithm>
#include <filesystem>
#include <map>
#include <set>

#include "mrtb/core/format.hpp"
#include "mrtb/description/archive.hpp"
#include "mrtb/description/channel_yaml.hpp"
#include "mrtb/robot/plugin_allocator.hpp"

namespace mrtb {

namespace fs = std::filesystem;
using yamlx::Ctx;

namespace {

// The allocator section's keys that parse_plugin reads (docs/writing-an-allocator.md, docs/python.md).
const std::set<std::string> kPluginKeys = {"plugin", "plugin_path", "plugin_sha256", "params", "module", "class", "path"};

// allocator.plugin_path: the folders searched for a plugin given by name, resolved against `base_dir`.
std::vector<std::string> plugin_search_path(const Ctx& ctx, const YAML::Node& n, const std::string& base_dir,
                                            const std::string& p) {
  std::vector<std::string> search;
  if (n && n["plugin_path"]) {
    auto sp = n["plugin_path"];
    if (!sp.IsSequence()) ctx.fail(p + ".plugin_path", "must be a list of folders");
    for (auto e : sp) {
      fs::path d(ctx.as<std::string>(e, p + ".plugin_path"));
      search.push_back((d.is_absolute() ? d : fs::path(base_dir) / d).lexically_normal().string());
    }
  }
  return search;
}

std::map<std::string, std::string> given_params(const Ctx& ctx, const YAML::Node& n, const std::string& p) {
  std::map<std::string, std::string> given;
  if (n && n["params"] && !n["params"].IsNull()) {
    auto pm = n["params"];
    if (!pm.IsMap()) ctx.fail(p + ".params", "must be a mapping of names to scalars");
    for (auto it = pm.begin(); it != pm.end(); ++it) {
      std::string k = ctx.as<std::string>(it->first, p + ".params");
      if (!it->second.IsScalar()) ctx.fail(p + ".params." + k, "must be a scalar (number, string or bool)");
      given[k] = it->second.Scalar();
    }
  }
  return given;
}

// The plugin of `a` (a.name may be any allocator: a campaign's base may carry one for its plugin level).
void parse_plugin(const Ctx& ctx, const YAML::Node& n, const std::string& base_dir, const std::string& p,
                  AllocatorConfig& a) {
  const std::vector<std::string> search = plugin_search_path(ctx, n, base_dir, p);
  std::map<std::string, std::string> given = given_params(ctx, n, p);
  std::string plugin_spec = ctx.get<std::string>(n, p, "plugin", "");
  // name: python (docs/python.md): the PYTHON plugin with the module, class and path as its reserved params.
  const bool python = a.name == kPythonAllocatorName || (n && n["module"]);
  if (python)
    python_allocator_params(ctx, n, base_dir, p, plugin_spec, given, a);
  else if (n && (n["class"] || n["path"]))
    ctx.fail(n["class"] ? p + ".class" : p + ".path", "only with " + p + ".module");
  const std::string pinned = ctx.get<std::string>(n, p, "plugin_sha256", "");
  if (!pinned.empty() && (pinned.size() != 64 || pinned.find_first_not_of("0123456789abcdef") != std::string::npos))
    ctx.fail(p + ".plugin_sha256", "must be 64 lowercase hex digits (a SHA-256), got '" + pinned + "'");
  if (a.name == kPluginAllocatorName && plugin_spec.empty())
    ctx.fail(n, p + ".plugin", "is required with " + p + ".name: plugin (the plugin library's file)");
  if (plugin_spec.empty()) {
    if (!given.empty()) ctx.fail(p + ".params", "only with " + p + ".plugin");
    if (!search.empty()) ctx.fail(p + ".plugin_path", "only with " + p + ".plugin");
    if (!pinned.empty()) ctx.fail(p + ".plugin_sha256", "only with " + p + ".plugin");
    return;
  }
  try {
    a.plugin = find_allocator_plugin(plugin_spec, base_dir, search);
    const LoadedPlugin& lp = load_allocator_plugin(a.plugin);
    // A pinned build (config_used.yaml of an earlier run, a trial description): the library must be
    // the one that ran then.
    if (!pinned.empty() && pinned != lp.sha256)
      ctx.fail(p + ".plugin_sha256", a.plugin + " has sha256 " + lp.sha256 + ", not " + pinned +
                                         " (the plugin was rebuilt or replaced since)");
    a.plugin_sha256 = lp.sha256;
    try {
      a.params = resolve_plugin_params(lp, given);
    } catch (const PluginError& e) {
      ctx.fail(python ? python_param_key(e.what(), p) : p + ".params", e.what());
    }
  } catch (const PluginError& e) {
    ctx.fail(p + ".plugin", e.what());
  }
}

}  // namespace

AllocatorConfig parse_allocator(const Ctx& ctx, const YAML::Node& n, const std::string& base_dir, const std::string& p,
                                const std::set<std::string>& more_keys) {
  AllocatorConfig a;
  std::set<std::string> own = kPluginKeys;
  own.insert(more_keys.begin(), more_keys.end());
  archive::load_section(ctx, n, p, [&](auto* ar) { a.Serialize(ar); }, own);
  auto names = allocator_names();
  names.push_back(kPluginAllocatorName);
  names.push_back(kPythonAllocatorName);
  if (std::find(names.begin(), names.end(), a.name) == names.end()) {
    std::string known;
    for (auto& s : names) known += (known.empty() ? "" : ", ") + s;
    ctx.fail(p + ".name", "unknown allocator '" + a.name + "' (known: " + known + ")");
  }
  parse_plugin(ctx, n, base_dir, p, a);
  return a;
}

void emit_allocator(YAML::Emitter& o, const AllocatorConfig& a0) {
  AllocatorConfig a = a0;
  o << YAML::BeginMap;
  archive::YamlDumper d(o);
  a.Serialize(&d);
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

std::map<std::string, std::set<std::string>> settings_section_keys() {
  AllocatorConfig a;
  ShellConfig s;
  SchedulerConfig sc;
  CapsConfig c;
  return {{"allocator", archive::section_keys([&](auto* ar) { a.Serialize(ar); }, kPluginKeys)},
          {"timing", archive::section_keys([&](auto* ar) {
             s.SerializeTiming(ar);
             sc.Serialize(ar);
           })},
          {"planner", archive::section_keys([&](auto* ar) { s.planner.Serialize(ar); })},
          {"shell", archive::section_keys([&](auto* ar) { s.Serialize(ar); })},
          {"caps", archive::section_keys([&](auto* ar) { c.Serialize(ar); })}};
}

void parse_settings(const Ctx& ctx, const YAML::Node& root, int robots, const std::string& base_dir,
                    TrialSettings& s) {
  s.allocator = parse_allocator(ctx, root["allocator"], base_dir);
  s.channel = parse_channel(ctx, root["channel"], "channel", robots);
  parse_timing(ctx, root["timing"], s.shell, s.scheduler);
  parse_planner(ctx, root["planner"], s.shell.planner);
  parse_shell(ctx, root["shell"], s.shell);
  s.caps = parse_caps(ctx, root["caps"]);
}

void emit_settings(YAML::Emitter& o, const TrialSettings& s) {
  o << YAML::Key << "allocator" << YAML::Value;
  emit_allocator(o, s.allocator);
  o << YAML::Key << "channel" << YAML::Value;
  emit_channel(o, s.channel);
  o << YAML::Key << "timing" << YAML::Value;
  emit_timing(o, s.shell, s.scheduler);
  o << YAML::Key << "planner" << YAML::Value;
  emit_planner(o, s.shell.planner);
  o << YAML::Key << "shell" << YAML::Value;
  emit_shell(o, s.shell);
  o << YAML::Key << "caps" << YAML::Value;
  emit_caps(o, s.caps);
}

}  // namespace mrtb
