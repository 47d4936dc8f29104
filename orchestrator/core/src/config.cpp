#include "mrtb/orchestrator/config.hpp"
#include "mrtb/orchestrator/runner.hpp"

#include <arpa/inet.h>

#include <cctype>
#include <filesystem>
#include <fstream>
#include <functional>

#include "mrtb/core/format.hpp"
#include "mrtb/description/channel_yaml.hpp"
#include "mrtb/description/sections.hpp"
#include "mrtb/description/yaml_util.hpp"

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
  throw InputError(
      file + ": key '" + key + "': must be true, false or failed" +
      (v.IsScalar() ? " (got '" + s + "')" : std::string(" (got a ") + (v.IsMap() ? "mapping)" : "sequence)")));
}

RunConfig parse_run_config(const YAML::Node& root, const std::string& file, const std::string& base_dir) {
  Ctx ctx(file, root);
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
  c.allocator = parse_allocator(ctx, root["allocator"], base_dir);
  c.channel = parse_channel(ctx, root["channel"], "channel", c.mission.robots);
  parse_timing(ctx, root["timing"], c.shell, c.scheduler);
  parse_planner(ctx, root["planner"], c.shell.planner);
  parse_shell(ctx, root["shell"], c.shell);
  c.caps = parse_caps(ctx, root["caps"]);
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
                   "domain_base", "reuse_processes", "cyclonedds_xml", "hosts", "world_host", "agent_hosts"});
    auto& t = c.testbed;
    if (const std::string e = parse_transport(ctx.get<std::string>(n, p, "transport", "dds"), t.transport); !e.empty())
      ctx.fail("testbed.transport", e);
    t.wall_clock_limit_s = ctx.get<double>(n, p, "wall_clock_limit_s", t.wall_clock_limit_s);
    if (t.wall_clock_limit_s <= 0) ctx.fail("testbed.wall_clock_limit_s", "must be > 0");
    ctx.check_range(t.wall_clock_limit_s, 0, kMaxSeconds, "testbed.wall_clock_limit_s");
    t.teardown_grace_s = ctx.get<double>(n, p, "teardown_grace_s", t.teardown_grace_s);
    ctx.check_range(t.teardown_grace_s, 0.0, kMaxSeconds, "testbed.teardown_grace_s");
    if (const std::string e = parse_clock(ctx.get<std::string>(n, p, "clock", "virtual"), t.clock); !e.empty())
      ctx.fail("testbed.clock", e);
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
  if (c.testbed.clock == ClockMode::Realtime) {
    if (auto ch = root["channel"];
        ch && ch.IsMap() && ch["decisions"] && ch["decisions"].as<std::string>() == "sequenced")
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
  if (c.testbed.clock != ClockMode::Realtime) return {};
  if (c.testbed.transport != Transport::Dds)
    return {"testbed.transport",
            "testbed.clock realtime needs the dds transport (robots are processes on their own clocks)"};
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
    return {
        "channel.model",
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
  o << YAML::Key << "allocator" << YAML::Value;
  emit_allocator(o, c.allocator);
  o << YAML::Key << "channel" << YAML::Value;
  emit_channel(o, c.channel);
  o << YAML::Key << "timing" << YAML::Value;
  emit_timing(o, c.shell, c.scheduler);
  o << YAML::Key << "planner" << YAML::Value;
  emit_planner(o, c.shell.planner);
  o << YAML::Key << "shell" << YAML::Value;
  emit_shell(o, c.shell);
  o << YAML::Key << "caps" << YAML::Value;
  emit_caps(o, c.caps);
  o << YAML::Key << "seed" << YAML::Value << YAML::BeginMap;
  o << YAML::Key << "base" << YAML::Value << c.seed.base;
  o << YAML::Key << "mode" << YAML::Value << (c.seed.mode == SeedMode::PerTrial ? "per_trial" : "run_trials");
  o << YAML::EndMap;
  o << YAML::Key << "testbed" << YAML::Value << YAML::BeginMap;
  o << YAML::Key << "transport" << YAML::Value << transport_name(c.testbed.transport);
  o << YAML::Key << "wall_clock_limit_s" << YAML::Value << num(c.testbed.wall_clock_limit_s);
  o << YAML::Key << "teardown_grace_s" << YAML::Value << num(c.testbed.teardown_grace_s);
  o << YAML::Key << "clock" << YAML::Value << clock_name(c.testbed.clock);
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
  if (c.event_log != EventLogMode::Default)
    o << YAML::Key << "event_log" << YAML::Value << event_log_mode_name(c.event_log);
  if (c.plots) o << YAML::Key << "plots" << YAML::Value << true;
  o << YAML::EndMap;
  o << YAML::EndMap;
  return std::string(o.c_str()) + "\n";
}

}  // namespace mrtb
