#include "mrtb/orchestrator/config.hpp"
#include "mrtb/orchestrator/runner.hpp"

#include <arpa/inet.h>

#include <cctype>
#include <filesystem>
#include <fstream>
#include <functional>

#include "mrtb/core/format.hpp"
#include "mrtb/orchestrator/channel_yaml.hpp"
#include "mrtb/orchestrator/python_allocator_config.hpp"
#include "mrtb/orchestrator/yaml_util.hpp"
#include "mrtb/robot/plugin_allocator.hpp"

namespace mrtb {

namespace fs = std::filesystem;
using yamlx::Ctx;

RunConfig load_run_config(const std::string& path) {
  YAML::Node root = yamlx::load_file(path);
  fs::path base = fs::path(path).parent_path();
  return parse_run_config(root, path, base.empty() ? "." : base.string());
}

namespace {

// Why `x` is not a usable fragment of Cyclone XML (children of <Domain>): "" when it is. Checks what
// Cyclone would reject or misread: balanced and matching tags, quoted attributes, entities, no
// declaration, no <CycloneDDS> / <Domain> wrapper, no stray text between elements.
std::string xml_fragment_problem(const std::string& x) {
  auto name_ok = [](const std::string& nm) {
    if (nm.empty() || !(std::isalpha((unsigned char)nm[0]) || nm[0] == '_')) return false;
    for (char c : nm)
      if (!(std::isalnum((unsigned char)c) || c == '_' || c == '-' || c == '.' || c == ':')) return false;
    return true;
  };
  auto entity_ok = [&](size_t i, size_t end) {  // x[i] == '&'
    size_t semi = x.find(';', i);
    if (semi == std::string::npos || semi >= end) return false;
    std::string e = x.substr(i + 1, semi - i - 1);
    if (e == "lt" || e == "gt" || e == "amp" || e == "quot" || e == "apos") return true;
    if (e.size() >= 2 && e[0] == '#') return e.find_first_not_of("0123456789xXabcdefABCDEF", 1) == std::string::npos;
    return false;
  };
  std::vector<std::string> open;
  size_t i = 0;
  while (i < x.size()) {
    if (x[i] != '<') {
      size_t lt = x.find('<', i);
      if (lt == std::string::npos) lt = x.size();
      for (size_t k = i; k < lt; ++k) {
        if (x[k] == '&' && !entity_ok(k, lt)) return "bad '&' (write &amp;)";
        if (open.empty() && !std::isspace((unsigned char)x[k])) return "text outside any element";
      }
      i = lt;
      continue;
    }
    if (x.compare(i, 4, "<!--") == 0) {
      size_t e = x.find("-->", i + 4);
      if (e == std::string::npos) return "unterminated comment";
      i = e + 3;
      continue;
    }
    if (x.compare(i, 9, "<![CDATA[") == 0) {
      if (open.empty()) return "CDATA outside any element";
      size_t e = x.find("]]>", i + 9);
      if (e == std::string::npos) return "unterminated CDATA section";
      i = e + 3;
      continue;
    }
    if (x.compare(i, 2, "<?") == 0 || x.compare(i, 2, "<!") == 0)
      return "no declarations here: give the children of <Domain>, e.g. <Internal>...</Internal>";
    const bool closing = x.compare(i, 2, "</") == 0;
    size_t j = i + (closing ? 2 : 1), k = j;
    while (k < x.size() && !std::isspace((unsigned char)x[k]) && x[k] != '>' && x[k] != '/') ++k;
    const std::string nm = x.substr(j, k - j);
    if (!name_ok(nm)) return "bad element name '" + nm + "'";
    if (closing) {
      while (k < x.size() && std::isspace((unsigned char)x[k])) ++k;
      if (k >= x.size() || x[k] != '>') return "unterminated </" + nm + ">";
      if (open.empty()) return "</" + nm + "> closes nothing";
      if (open.back() != nm) return "</" + nm + "> closes <" + open.back() + ">";
      open.pop_back();
      i = k + 1;
      continue;
    }
    if (open.empty() && (nm == "CycloneDDS" || nm == "Domain"))
      return "give the children of <Domain> (e.g. <Internal>...</Internal>), not <" + nm + ">";
    // attributes
    bool self_close = false;
    for (;;) {
      while (k < x.size() && std::isspace((unsigned char)x[k])) ++k;
      if (k >= x.size()) return "unterminated <" + nm + ">";
      if (x[k] == '>') break;
      if (x[k] == '/') {
        if (k + 1 < x.size() && x[k + 1] == '>') {
          self_close = true;
          ++k;
          break;
        }
        return "bad '/' in <" + nm + ">";
      }
      size_t a = k;
      while (k < x.size() && x[k] != '=' && x[k] != '>' && !std::isspace((unsigned char)x[k])) ++k;
      const std::string an = x.substr(a, k - a);
      if (!name_ok(an)) return "bad attribute name '" + an + "' in <" + nm + ">";
      while (k < x.size() && std::isspace((unsigned char)x[k])) ++k;
      if (k >= x.size() || x[k] != '=') return "attribute '" + an + "' of <" + nm + "> has no value";
      ++k;
      while (k < x.size() && std::isspace((unsigned char)x[k])) ++k;
      if (k >= x.size() || (x[k] != '"' && x[k] != '\'')) return "attribute '" + an + "' of <" + nm + "> is not quoted";
      size_t q = x.find(x[k], k + 1);
      if (q == std::string::npos) return "unterminated value of attribute '" + an + "' of <" + nm + ">";
      if (x.find('<', k + 1) < q) return "'<' in attribute '" + an + "' of <" + nm + ">";
      for (size_t m = k + 1; m < q; ++m)
        if (x[m] == '&' && !entity_ok(m, q)) return "bad '&' in attribute '" + an + "' (write &amp;)";
      k = q + 1;
    }
    if (!self_close) open.push_back(nm);
    i = k + 1;
  }
  if (!open.empty()) return "<" + open.back() + "> is not closed";
  return "";
}

bool host_word_ok(const std::string& s) {
  if (s.empty() || s[0] == '-') return false;
  for (char c : s)
    if (!(std::isalnum((unsigned char)c) || c == '_' || c == '-' || c == '.' || c == '@' || c == ':')) return false;
  return true;
}

// testbed.hosts / world_host / agent_hosts (docs/testbed.md, "Hosts").
void parse_hosts(const Ctx& ctx, const YAML::Node& n, TestbedConfig& t) {
  if (!n) return;
  if (auto hs = n["hosts"]) {
    if (!hs.IsSequence()) ctx.fail("testbed.hosts", "must be a list of {name, launcher, interface, address}");
    for (size_t i = 0; i < hs.size(); ++i) {
      const std::string p = "testbed.hosts[" + std::to_string(i) + "]";
      auto h = hs[i];
      ctx.only_keys(h, p, {"name", "launcher", "interface", "address", "bin_dir"});
      TestbedConfig::Host host;
      host.name = ctx.require<std::string>(h, p, "name");
      if (!host_word_ok(host.name) || host.name.find_first_of("@:") != std::string::npos)
        ctx.fail(p + ".name", "must be letters, digits, '_', '-', '.' (got '" + host.name + "')");
      for (auto& o : t.hosts)
        if (o.name == host.name) ctx.fail(p + ".name", "duplicate host name '" + host.name + "'");
      host.launcher = ctx.get<std::string>(h, p, "launcher", host.launcher);
      {
        const auto sp = host.launcher.find(' ');
        const std::string kind = host.launcher.substr(0, sp);
        const std::string arg = sp == std::string::npos ? "" : host.launcher.substr(sp + 1);
        if (kind == "local") {
          if (!arg.empty()) ctx.fail(p + ".launcher", "'local' takes no argument (got '" + host.launcher + "')");
        } else if (kind == "ssh" || kind == "netns") {
          if (!host_word_ok(arg) || (kind == "netns" && arg.find_first_of("@:") != std::string::npos))
            ctx.fail(p + ".launcher", "'" + kind + "' needs one " + (kind == "ssh" ? "[user@]host" : "namespace name") +
                                          " of letters, digits, '_', '-', '.' (got '" + host.launcher + "')");
        } else {
          ctx.fail(p + ".launcher", "must be 'local', 'ssh HOST' or 'netns NAME' (got '" + host.launcher + "')");
        }
      }
      host.interface = ctx.require<std::string>(h, p, "interface");
      if (!host_word_ok(host.interface)) ctx.fail(p + ".interface", "bad interface '" + host.interface + "'");
      host.address = ctx.require<std::string>(h, p, "address");
      {
        unsigned char b[16];
        if (inet_pton(AF_INET, host.address.c_str(), b) == 1) {
          if (b[0] == 127)
            ctx.fail(p + ".address", "a loopback address (" + host.address + ") cannot reach other hosts");
          if (b[0] >= 224) ctx.fail(p + ".address", "must be a unicast address (got " + host.address + ")");
        } else if (inet_pton(AF_INET6, host.address.c_str(), b) == 1) {
          if (host.address == "::1") ctx.fail(p + ".address", "a loopback address (::1) cannot reach other hosts");
          if (b[0] == 0xff) ctx.fail(p + ".address", "must be a unicast address (got " + host.address + ")");
        } else {
          ctx.fail(p + ".address", "must be an IPv4 or IPv6 address (got '" + host.address + "')");
        }
      }
      host.bin_dir = ctx.get<std::string>(h, p, "bin_dir", "");
      if (!host.bin_dir.empty() && (host.bin_dir[0] != '/' || host.bin_dir.find_first_of("'\n") != std::string::npos))
        ctx.fail(p + ".bin_dir", "must be an absolute path without quotes (got '" + host.bin_dir + "')");
      t.hosts.push_back(host);
    }
  }
  auto known = [&](const std::string& nm) -> const TestbedConfig::Host* {
    for (auto& h : t.hosts)
      if (h.name == nm) return &h;
    return nullptr;
  };
  t.world_host = ctx.get<std::string>(n, "testbed", "world_host", "");
  if (auto a = n["agent_hosts"]) {
    if (!a.IsSequence() || a.size() == 0) ctx.fail("testbed.agent_hosts", "must be a non-empty list of host names");
    for (size_t i = 0; i < a.size(); ++i) t.agent_hosts.push_back(ctx.as<std::string>(a[i], "testbed.agent_hosts"));
  }
  if (t.hosts.empty()) {
    if (!t.world_host.empty()) ctx.fail("testbed.world_host", "needs testbed.hosts");
    if (!t.agent_hosts.empty()) ctx.fail("testbed.agent_hosts", "needs testbed.hosts");
    return;
  }
  if (t.world_host.empty()) ctx.fail("testbed.world_host", "is required with testbed.hosts");
  const auto* w = known(t.world_host);
  if (!w) ctx.fail("testbed.world_host", "unknown host '" + t.world_host + "'");
  if (t.agent_hosts.empty()) ctx.fail("testbed.agent_hosts", "is required with testbed.hosts");
  for (auto& a : t.agent_hosts)
    if (!known(a)) ctx.fail("testbed.agent_hosts", "unknown host '" + a + "'");
  if (w->launcher.rfind("ssh ", 0) == 0 && t.reuse_processes)
    ctx.fail("testbed.world_host",
             "a world on an ssh host needs testbed.reuse_processes: false (the session's control "
             "socket is local)");
}

}  // namespace

const char* event_log_mode_name(EventLogMode m) {
  switch (m) {
    case EventLogMode::Default: return "default";
    case EventLogMode::Off: return "false";
    case EventLogMode::On: return "true";
    case EventLogMode::Failed: return "failed";
  }
  return "?";
}

EventLogMode parse_event_log_value(const YAML::Node& v, const std::string& file, const std::string& key) {
  const std::string s = v.IsScalar() ? v.Scalar() : std::string();
  if (s == "true") return EventLogMode::On;
  if (s == "false") return EventLogMode::Off;
  if (s == "failed") return EventLogMode::Failed;
  throw InputError(file + ": key '" + key + "': must be true, false or failed" +
                   (v.IsScalar() ? " (got '" + s + "')" : std::string(" (got a ") + (v.IsMap() ? "mapping)" : "sequence)")));
}

RunConfig parse_run_config(const YAML::Node& root, const std::string& file, const std::string& base_dir) {
  Ctx ctx(file);
  RunConfig c;
  c.source_file = file;
  if (!root || root.IsNull()) throw InputError(file + ": empty config");
  ctx.only_keys(root, "",
                {"mission", "allocator", "channel", "timing", "planner", "shell", "caps", "seed", "testbed", "output"});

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
      ctx.fail("mission.grid_size",
               "must be <= " + std::to_string(kMaxGridSide) + " (got " + std::to_string(m.grid_size) + ")");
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
    ctx.only_keys(
        n, p,
        {"name", "bundle_length", "max_candidate_cells", "hipc_stall_recovery", "plugin", "plugin_path", "params",
         "plugin_sha256", "module", "class", "path"});
    auto& a = c.allocator;
    a.name = ctx.get<std::string>(n, p, "name", "acbba");
    auto names = allocator_names();
    names.push_back(kPluginAllocatorName);
    names.push_back(kPythonAllocatorName);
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
    const bool python = a.name == kPythonAllocatorName || (n && n["module"]);
    if (python) python_allocator_params(ctx, n, base_dir, plugin_spec, given, a);
    else if (n && (n["class"] || n["path"]))
      ctx.fail(n["class"] ? "allocator.class" : "allocator.path", "only with allocator.module");
    const std::string pinned = ctx.get<std::string>(n, p, "plugin_sha256", "");
    if (!pinned.empty() && (pinned.size() != 64 || pinned.find_first_not_of("0123456789abcdef") != std::string::npos))
      ctx.fail("allocator.plugin_sha256", "must be 64 lowercase hex digits (a SHA-256), got '" + pinned + "'");
    if (a.name == kPluginAllocatorName && plugin_spec.empty())
      ctx.fail("allocator.plugin", "is required with allocator.name: plugin (the plugin library's file)");
    if (plugin_spec.empty()) {
      if (!given.empty()) ctx.fail("allocator.params", "only with allocator.plugin");
      if (!search.empty()) ctx.fail("allocator.plugin_path", "only with allocator.plugin");
      if (!pinned.empty()) ctx.fail("allocator.plugin_sha256", "only with allocator.plugin");
    } else {
      try {
        a.plugin = find_allocator_plugin(plugin_spec, base_dir, search);
        const LoadedPlugin& lp = load_allocator_plugin(a.plugin);
        // A pinned build (config_used.yaml of an earlier run, a campaign's trial description): the
        // library must be the one that ran then.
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
  }
  c.channel = parse_channel(ctx, root["channel"], "channel", c.mission.robots);
  // timing
  {
    auto n = root["timing"];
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
    if (r == "legacy")
      c.shell.blocked_goal_rule = BlockedGoalRule::Legacy;
    else if (r == "schedule")
      c.shell.blocked_goal_rule = BlockedGoalRule::Schedule;
    else
      ctx.fail("shell.blocked_goal_rule", "must be legacy or schedule (got '" + r + "')");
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
      if (v > kMaxCapEvents)
        ctx.fail(key, "must be <= " + std::to_string(kMaxCapEvents) + " (got " + std::to_string(v) + ")");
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
      if (m == "per_trial")
        c.seed.mode = SeedMode::PerTrial;
      else if (m == "run_trials")
        c.seed.mode = SeedMode::RunTrials;
      else
        ctx.fail("seed.mode", "must be per_trial or run_trials (got '" + m + "')");
    }
  }
  // testbed
  {
    auto n = root["testbed"];
    const std::string p = "testbed";
    ctx.only_keys(n, p,
                  {"transport", "wall_clock_limit_s", "teardown_grace_s", "clock", "realtime_scale", "realtime_policy",
                   "domain_base",
                   "reuse_processes", "cyclonedds_xml", "hosts", "world_host", "agent_hosts"});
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
    if (n && n["realtime_policy"]) {
      const std::string pol = ctx.as<std::string>(n["realtime_policy"], "testbed.realtime_policy");
      if (const std::string why = parse_realtime_policy(pol, t.realtime_policy); !why.empty())
        ctx.fail("testbed.realtime_policy", why);
    }
    t.domain_base = ctx.get<int>(n, p, "domain_base", t.domain_base);
    ctx.check_range(t.domain_base, 0, 132, "testbed.domain_base");
    t.reuse_processes = ctx.get<bool>(n, p, "reuse_processes", t.reuse_processes);
    t.cyclonedds_xml = ctx.get<std::string>(n, p, "cyclonedds_xml", t.cyclonedds_xml);
    if (std::string why = xml_fragment_problem(t.cyclonedds_xml); !why.empty()) ctx.fail("testbed.cyclonedds_xml", why);
    parse_hosts(ctx, n, t);
  }
  // output
  if (auto n = root["output"]) {
    ctx.only_keys(n, "output", {"dir", "event_log", "plots"});
    c.output_dir = ctx.get<std::string>(n, "output", "dir", c.output_dir);
    if (n["event_log"]) c.event_log = parse_event_log_value(n["event_log"], file, "output.event_log");
    c.plots = ctx.get<bool>(n, "output", "plots", c.plots);
  }
  // Real time: the agents decide every (message, receiver) fate on arrival, from the counter-based
  // local source; an unspecified `decisions` means local, an explicit `sequenced` has no meaning.
  if (c.testbed.clock == "realtime") {
    if (auto ch = root["channel"]; ch && ch.IsMap() && ch["decisions"] && ch["decisions"].as<std::string>() == "sequenced")
      ctx.fail("channel.decisions",
               "sequenced decisions need the virtual clock's sequencer; with testbed.clock realtime every agent "
               "decides on arrival (omit the key or write local)");
    c.channel.decisions = netem::DecisionSource::Local;
    if (auto [key, why] = realtime_problem(c); !key.empty()) ctx.fail(key, why);
  }
  // The scenario file must load (fail before anything starts).
  (void)scan_selected_scenarios(c, nullptr);
  return c;
}

std::pair<std::string, std::string> realtime_problem(const RunConfig& c) {
  if (c.testbed.clock != "realtime") return {};
  if (c.testbed.transport != "dds")
    return {"testbed.transport", "testbed.clock realtime needs the dds transport (robots are processes on their own clocks)"};
  if (!c.testbed.hosts.empty())
    return {"testbed.hosts", "testbed.clock realtime runs on one host (both ends stamp CLOCK_MONOTONIC)"};
  if (c.channel.decisions != netem::DecisionSource::Local)
    return {"channel.decisions", "testbed.clock realtime needs local decisions"};
  if (c.channel.rate.enabled())
    return {"channel.rate", "not supported with testbed.clock realtime (the sender's queue is the virtual clock's)"};
  if (c.channel.trace) return {"channel.trace", "not supported with testbed.clock realtime"};
  auto base_ok = [](const netem::BaseLossConfig& b) { return !std::holds_alternative<netem::RayleighLoss>(b); };
  const auto& l = c.channel.loss;
  if (std::holds_alternative<netem::ReplayLoss>(l))
    return {"channel.model", "replay is not supported with testbed.clock realtime (traces are virtual-time fates)"};
  if (std::holds_alternative<netem::RayleighLoss>(l) ||
      (std::holds_alternative<netem::ScheduleLoss>(l) && !base_ok(*std::get<netem::ScheduleLoss>(l).base)))
    return {"channel.model",
            "rayleigh_style is not supported with testbed.clock realtime (the receiver would need the sender's position at "
            "publish time)"};
  return {};
}

std::vector<Cell> mission_starts(const MissionConfig& m) { return edge_even_starts(m.grid_size, m.robots); }

size_t scan_selected_scenarios(const RunConfig& c, const std::function<bool(const Scenario&)>& each,
                               const std::string& first_name, const std::string& num_name) {
  const auto& m = c.mission;
  auto named = [&](const std::string& given, const char* key) {
    return given.empty() ? c.source_file + ": key '" + key + "'" : given;
  };
  int rows = 0;
  size_t selected = 0;
  try {
    std::ifstream f = open_scenario_file(m.scenario_path);
    ScenarioReader r(f, m.scenario_path, m.grid_size, mission_starts(m));
    for (Scenario sc; r.next(sc); ++rows) {
      if (rows < m.first_trial || (m.num_trials && rows >= m.first_trial + *m.num_trials)) continue;
      ++selected;
      if (each && !each(sc)) return selected;
    }
  } catch (const InputError& e) {
    // Name the config file and the key, then what is wrong with the file.
    throw InputError(c.source_file + ": key 'mission.scenario_file' ('" + m.scenario_file + "'): " + e.what());
  }
  if (m.first_trial >= rows)
    throw InputError(named(first_name, "mission.first_trial") + ": " + std::to_string(m.first_trial) +
                     " is past the last row of " + m.scenario_path + " (" + std::to_string(rows) + " rows)");
  if (m.num_trials && *m.num_trials > rows - m.first_trial)
    throw InputError(named(num_name, "mission.num_trials") + ": " + std::to_string(*m.num_trials) +
                     " trials from row " + std::to_string(m.first_trial) + " go past the last row of " +
                     m.scenario_path + " (" + std::to_string(rows) + " rows: " + std::to_string(rows - m.first_trial) +
                     " from row " + std::to_string(m.first_trial) + ")");
  return selected;
}

std::vector<Scenario> load_selected_scenarios(const RunConfig& c, const std::string& first_name,
                                              const std::string& num_name) {
  std::vector<Scenario> out;
  scan_selected_scenarios(
      c,
      [&](const Scenario& sc) {
        out.push_back(sc);
        return true;
      },
      first_name, num_name);
  return out;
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
    if (!c.allocator.plugin_sha256.empty())
      o << YAML::Key << "plugin_sha256" << YAML::Value << c.allocator.plugin_sha256;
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
  o << YAML::Key << "realtime_policy" << YAML::Value << realtime_policy_name(c.testbed.realtime_policy);
  o << YAML::Key << "domain_base" << YAML::Value << c.testbed.domain_base;
  o << YAML::Key << "reuse_processes" << YAML::Value << c.testbed.reuse_processes;
  o << YAML::Key << "cyclonedds_xml" << YAML::Value << YAML::DoubleQuoted << c.testbed.cyclonedds_xml;
  if (!c.testbed.hosts.empty()) {
    o << YAML::Key << "hosts" << YAML::Value << YAML::BeginSeq;
    for (auto& h : c.testbed.hosts) {
      o << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value << h.name << YAML::Key << "launcher"
        << YAML::Value << h.launcher << YAML::Key << "interface" << YAML::Value << h.interface << YAML::Key << "address"
        << YAML::Value << h.address;
      if (!h.bin_dir.empty()) o << YAML::Key << "bin_dir" << YAML::Value << h.bin_dir;
      o << YAML::EndMap;
    }
    o << YAML::EndSeq;
    o << YAML::Key << "world_host" << YAML::Value << c.testbed.world_host;
    o << YAML::Key << "agent_hosts" << YAML::Value << YAML::Flow << c.testbed.agent_hosts;
  }
  o << YAML::EndMap;
  o << YAML::Key << "output" << YAML::Value << YAML::BeginMap;
  o << YAML::Key << "dir" << YAML::Value << c.output_dir;
  if (c.event_log != EventLogMode::Default) o << YAML::Key << "event_log" << YAML::Value << event_log_mode_name(c.event_log);
  if (c.plots) o << YAML::Key << "plots" << YAML::Value << true;
  o << YAML::EndMap;
  o << YAML::EndMap;
  return std::string(o.c_str()) + "\n";
}

}  // namespace mrtb
