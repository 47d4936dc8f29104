#include "mrtb/orchestrator/config.hpp"
#include "mrtb/orchestrator/runner.hpp"

#include <arpa/inet.h>

#include <cctype>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>

#include "mrtb/core/format.hpp"
#include "mrtb/description/archive.hpp"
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
      const YAML::Node h = hs[i];
      TestbedConfig::Host host;
      archive::load_section(ctx, h, p, [&](auto* a) { host.Serialize(a); });
      for (const char* k : {"name", "interface", "address"})
        if (!h[k]) ctx.fail(h, p + "." + k, "is required");
      if (!host_word_ok(host.name) || host.name.find_first_of("@:") != std::string::npos)
        ctx.fail(p + ".name", "must be letters, digits, '_', '-', '.' (got '" + host.name + "')");
      for (auto& o : t.hosts)
        if (o.name == host.name) ctx.fail(p + ".name", "duplicate host name '" + host.name + "'");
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
      if (!host_word_ok(host.interface)) ctx.fail(p + ".interface", "bad interface '" + host.interface + "'");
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

namespace {

// The keys of testbed: and output: that their loaders read themselves.
const std::set<std::string> kTestbedOwnKeys = {"hosts", "world_host", "agent_hosts"};
const std::set<std::string> kOutputOwnKeys = {"event_log"};

void parse_mission(const Ctx& ctx, const YAML::Node& n, const std::string& base_dir, MissionConfig& m) {
  const std::string p = "mission";
  if (!n) ctx.fail(p, "is required");
  archive::load_section(ctx, n, p, [&](auto* a) { m.Serialize(a); });
  if (m.robots > m.grid_size)
    ctx.fail("mission.robots", "more robots (" + std::to_string(m.robots) + ") than the grid side (" +
                                   std::to_string(m.grid_size) + ")");
  if (m.robots > kMaxRobots)
    ctx.fail("mission.robots", "at most " + std::to_string(kMaxRobots) + " robots (two-digit ids; got " +
                                   std::to_string(m.robots) + ")");
  if (!n["scenario_file"]) ctx.fail(n, "mission.scenario_file", "is required");
  fs::path sp(m.scenario_file);
  m.scenario_path = sp.is_absolute() ? sp.string() : (fs::path(base_dir) / sp).lexically_normal().string();
}

void parse_seed(const Ctx& ctx, const YAML::Node& n, SeedConfig& s) {
  if (n && n.IsScalar()) {  // `seed: N`, the base
    const long long v = ctx.as<long long>(n, "seed");
    if (v < 0) ctx.fail(n, "seed", "must be >= 0 (got " + std::to_string(v) + ")");
    s.base = uint64_t(v);
    return;
  }
  archive::load_section(ctx, n, "seed", [&](auto* a) { s.Serialize(a); });
}

void parse_testbed(const Ctx& ctx, const YAML::Node& n, TestbedConfig& t) {
  archive::load_section(ctx, n, "testbed", [&](auto* a) { t.Serialize(a); }, kTestbedOwnKeys);
  if (std::string why = xml_fragment_problem(t.cyclonedds_xml); !why.empty()) ctx.fail("testbed.cyclonedds_xml", why);
  parse_hosts(ctx, n, t);
}

void parse_output(const Ctx& ctx, const YAML::Node& n, RunConfig& c) {
  archive::load_section(ctx, n, "output", [&](auto* a) { c.SerializeOutput(a); }, kOutputOwnKeys);
  if (n && n["event_log"]) c.event_log = parse_event_log_value(n["event_log"], ctx.file(), "output.event_log");
}

// Real time: the agents decide every (message, receiver) fate on arrival, from the counter-based
// local source; an unspecified `decisions` means local, an explicit `sequenced` has no meaning.
void resolve_realtime(const Ctx& ctx, const YAML::Node& root, RunConfig& c) {
  if (c.testbed.clock != ClockMode::Realtime) return;
  if (auto ch = root["channel"]; ch && ch.IsMap() && ch["decisions"] && ch["decisions"].as<std::string>() == "sequenced")
    ctx.fail("channel.decisions",
             "sequenced decisions need the virtual clock's sequencer; with testbed.clock realtime every agent "
             "decides on arrival (omit the key or write local)");
  c.channel.decisions = netem::DecisionSource::Local;
  if (auto [key, why] = realtime_problem(c); !key.empty()) ctx.fail(key, why);
}

}  // namespace

RunConfig parse_run_config(const YAML::Node& root, const std::string& file, const std::string& base_dir) {
  Ctx ctx(file, root);
  RunConfig c;
  c.source_file = file;
  if (!root || root.IsNull()) throw InputError(file + ": empty config");
  std::set<std::string> keys = kSettingsSections;
  keys.insert({"mission", "seed", "testbed", "output"});
  ctx.only_keys(root, "", keys);
  parse_mission(ctx, root["mission"], base_dir, c.mission);
  parse_settings(ctx, root, c.mission.robots, base_dir, c);
  parse_seed(ctx, root["seed"], c.seed);
  parse_testbed(ctx, root["testbed"], c.testbed);
  parse_output(ctx, root["output"], c);
  resolve_realtime(ctx, root, c);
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
  static_cast<TrialSettings&>(t) = c;
  return t;
}

std::map<std::string, std::set<std::string>> run_config_section_keys() {
  RunConfig c;
  auto keys = settings_section_keys();
  keys["mission"] = archive::section_keys([&](auto* a) { c.mission.Serialize(a); });
  keys["seed"] = archive::section_keys([&](auto* a) { c.seed.Serialize(a); });
  keys["testbed"] = archive::section_keys([&](auto* a) { c.testbed.Serialize(a); }, kTestbedOwnKeys);
  keys["output"] = archive::section_keys([&](auto* a) { c.SerializeOutput(a); }, kOutputOwnKeys);
  return keys;
}

std::string dump_run_config(const RunConfig& c0) {
  RunConfig c = c0;
  YAML::Emitter o;
  o << YAML::BeginMap;
  MissionConfig m = c.mission;
  m.scenario_file = fs::absolute(m.scenario_path).lexically_normal().string();
  o << YAML::Key << "mission" << YAML::Value;
  archive::dump_section(o, [&](auto* a) { m.Serialize(a); });
  emit_settings(o, c);
  o << YAML::Key << "seed" << YAML::Value;
  archive::dump_section(o, [&](auto* a) { c.seed.Serialize(a); });
  o << YAML::Key << "testbed" << YAML::Value << YAML::BeginMap;
  archive::YamlDumper d(o);
  c.testbed.Serialize(&d);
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
