#include "campaign_parse.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>

#include "mrtb/core/name_value.hpp"
#include "mrtb/core/scratch_dir.hpp"
#include "mrtb/description/archive.hpp"
#include "mrtb/description/channel_yaml.hpp"
#include "mrtb/orchestrator/runner.hpp"
#include "mrtb/robot/plugin_allocator.hpp"

namespace mrtb::campaign::parse {

namespace fs = std::filesystem;
using yamlx::Ctx;

namespace {

bool valid_level_name(const std::string& s) {
  if (s.empty()) return false;
  for (char ch : s)
    if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-' || ch == '.')) return false;
  return true;
}

// A factor list: present, a sequence, not empty.
YAML::Node factor_list(const Ctx& ctx, const YAML::Node& factors, const std::string& key, bool required) {
  YAML::Node n = factors[key];
  const std::string p = "factors." + key;
  if (!n || n.IsNull()) {
    if (required) ctx.fail(p, "is required (a non-empty list)");
    return YAML::Node();
  }
  if (!n.IsSequence()) ctx.fail(p, "must be a list");
  if (n.size() == 0) ctx.fail(p, "must not be empty");
  return n;
}

// A scenario set's `generate:` mapping. grid and robots default to the base's mission.
struct GenerateSpec {
  int grid = 19, robots = 4, targets = 0, count = 0;
  long seed = 0;
  template <class A>
  void Serialize(A* a) {
    a->Visit(MRTB_NVP(grid), Bound::range(2, kMaxGridSide));
    a->Visit(MRTB_NVP(robots), Bound::range(1, kMaxRobots));
    a->Visit(MRTB_NVP(targets), Bound::range(1, kMaxScenarioTargets));
    a->Visit(MRTB_NVP(count), Bound::range(1, kMaxScenarioRows));
    a->Visit(MRTB_NVP(seed), Bound::at_least(0));
  }
};

// parse_run_config needs a scenario file; a generated set is written into a private scratch folder
// (mkdtemp) for the duration of the parse.
RunConfig parse_set_config(const YAML::Node& base, const ScenarioSet& s, const std::string& file,
                           const std::string& base_dir) {
  YAML::Node root = YAML::Clone(base);
  if (!root || root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  if (!root["mission"] || root["mission"].IsNull()) root["mission"] = YAML::Node(YAML::NodeType::Map);
  YAML::Node m = root["mission"];
  std::optional<ScratchDir> tmp;  // a generated set's file, in a private folder removed after the parse
  if (s.generated) {
    tmp.emplace("mrtb-campaign", file);
    const std::string path = tmp->path() + "/scenarios.csv";
    write_file_atomic(path, scenarios_text(s.scenarios));
    m["scenario_file"] = path;
    m["grid_size"] = s.grid;
    m["robots"] = s.robots;
  } else {
    m["scenario_file"] = s.file;
  }
  return parse_run_config(root, file, base_dir);
}

// A set's `file:` (resolved against `base_dir`, opened to check) and its first_trial / num_trials,
// which go into the set's copy of the base's mission.
void set_file(const Ctx& ctx, const YAML::Node& e, const std::string& p, const std::string& base_dir, ScenarioSet& s,
              YAML::Node& set_base) {
  s.file = ctx.as<std::string>(e["file"], p + ".file");
  fs::path fp(s.file);
  s.path = fp.is_absolute() ? fp.string() : (fs::path(base_dir) / fp).lexically_normal().string();
  s.source = s.file;
  {
    std::error_code ec;
    if (fs::is_directory(s.path, ec))
      ctx.fail(p + ".file", "cannot open '" + s.file + "' (" + s.path + "): it is a folder");
    std::ifstream probe(s.path);
    if (!probe) ctx.fail(p + ".file", "cannot open '" + s.file + "' (" + s.path + "): " + std::strerror(errno));
  }
  if (!set_base["mission"] || set_base["mission"].IsNull()) set_base["mission"] = YAML::Node(YAML::NodeType::Map);
  if (e["first_trial"]) set_base["mission"]["first_trial"] = e["first_trial"];
  if (e["num_trials"]) set_base["mission"]["num_trials"] = e["num_trials"];
}

// A set's `generate:` (its field list, GenerateSpec) and the scenarios it generates.
void set_generator(const Ctx& ctx, const YAML::Node& e, const std::string& p, const Base& base, ScenarioSet& s) {
  if (e["first_trial"] || e["num_trials"])
    ctx.fail(p, "first_trial/num_trials apply to a file; a generated set has 'count'");
  const YAML::Node g = e["generate"];
  const std::string gp = p + ".generate";
  GenerateSpec spec{base.grid, base.robots};
  archive::load_section(ctx, g, gp, [&](auto* a) { spec.Serialize(a); });
  for (const char* k : {"targets", "count", "seed"})
    if (!g[k]) ctx.fail(g, Ctx::join(gp, k), "is required");
  {  // the base's grid and robots, when not written here, are checked by the same bounds
    YAML::Node inherited(YAML::NodeType::Map);
    if (!g["grid"]) inherited["grid"] = base.grid;
    if (!g["robots"]) inherited["robots"] = base.robots;
    archive::YamlLoader from_base(ctx, inherited, gp);
    spec.Serialize(&from_base);
  }
  if (spec.robots > spec.grid) ctx.fail(gp + ".robots", "must be in [1, grid]");
  if (spec.targets > spec.grid * spec.grid - spec.robots) ctx.fail(gp + ".targets", "more targets than free cells");
  s.generated = true;
  s.grid = spec.grid;
  s.robots = spec.robots;
  s.targets = spec.targets;
  s.count = spec.count;
  s.gen_seed = uint64_t(spec.seed);
  s.scenarios = generate_scenarios(s.grid, s.count, s.targets, s.robots, s.gen_seed);
  s.source = "generate(grid=" + std::to_string(s.grid) + " robots=" + std::to_string(s.robots) +
             " targets=" + std::to_string(s.targets) + " count=" + std::to_string(s.count) +
             " seed=" + std::to_string(s.gen_seed) + ")";
}

// factors.scenario_sets[i] (`p`): its name, its scenarios (a file or a generator) and its config.
ScenarioSet scenario_set(const Ctx& ctx, const YAML::Node& e, const std::string& p, const Base& base,
                         const std::string& base_dir, const std::vector<ScenarioSet>& earlier) {
  if (!e.IsMap()) ctx.fail(p, "must be a mapping {name, file} or {name, generate: {...}}");
  ctx.only_keys(e, p, {"name", "file", "generate", "first_trial", "num_trials"});
  ScenarioSet s;
  s.name = ctx.require<std::string>(e, p, "name");
  if (!valid_level_name(s.name)) ctx.fail(p + ".name", "must be letters, digits, '_', '-', '.' (got '" + s.name + "')");
  for (auto& o : earlier)
    if (o.name == s.name) ctx.fail(p + ".name", "duplicate level '" + s.name + "'");
  const bool has_file = bool(e["file"]), has_gen = bool(e["generate"]);
  if (has_file == has_gen) ctx.fail(p, "needs exactly one of 'file' or 'generate'");
  YAML::Node set_base = base.node ? YAML::Clone(base.node) : YAML::Node(YAML::NodeType::Map);
  if (has_file)
    set_file(ctx, e, p, base_dir, s, set_base);
  else
    set_generator(ctx, e, p, base, s);
  const std::string& file = ctx.file();
  try {
    s.cfg = parse_set_config(set_base, s, file, base_dir);
    if (!s.generated) s.scenarios = load_selected_scenarios(s.cfg);
  } catch (const InputError& err) {
    throw InputError(file + ": scenario set '" + s.name + "' does not load: " + err.what());
  }
  s.cfg.mission.scenario_file = s.source;
  if (s.generated) s.cfg.mission.scenario_path = s.source;  // no file: the generator spec
  if (s.scenarios.empty()) ctx.fail(p, "selects no scenarios");
  return s;
}

// factors.channels[i] (`p`): `ideal`, or a channel mapping with an optional level name.
ChannelLevel channel_level(const Ctx& ctx, const YAML::Node& e, const std::string& p, const Base& base) {
  ChannelLevel lv;
  std::string name;
  if (e.IsScalar()) {
    std::string s = e.as<std::string>();
    if (s != "ideal")
      ctx.fail(p,
               "a channel must be a mapping such as {name: bernoulli_0.25, model: bernoulli, p: 0.25} (only "
               "'ideal' may be written alone)");
    lv.cfg = netem::ChannelConfig{};
  } else if (e.IsMap()) {
    YAML::Node copy = YAML::Clone(e);
    if (copy["name"]) {
      name = ctx.as<std::string>(copy["name"], p + ".name");
      copy.remove("name");
    }
    lv.cfg = parse_channel(ctx, copy, p, base.robots);
  } else {
    ctx.fail(p, "must be a mapping");
  }
  lv.label = channel_label(lv.cfg);
  lv.name = name.empty() ? lv.label : name;
  if (!valid_level_name(lv.name))
    ctx.fail(p + ".name", "must be letters, digits, '_', '-', '.' (got '" + lv.name + "')");
  return lv;
}

// A factors.clocks level: `virtual`, `realtime` (at the base's scale) or {clock: realtime, scale: S}.
ClockLevel clock_level(const Ctx& ctx, const YAML::Node& e, double base_scale) {
  ClockLevel lv;
  const std::string p = "factors.clocks";
  std::string clock;
  if (e.IsScalar()) {
    clock = ctx.as<std::string>(e, p);
    lv.scale = base_scale;
  } else if (e.IsMap()) {
    ctx.only_keys(e, p, {"clock", "scale"});
    clock = ctx.get<std::string>(e, p, "clock", "realtime");
    lv.scale = ctx.get<double>(e, p, "scale", base_scale);
  } else {
    ctx.fail(p, "each level is virtual, realtime or {clock: realtime, scale: S}");
  }
  if (const std::string why = parse_clock(clock, lv.clock); !why.empty()) ctx.fail(p, why);
  if (lv.clock == ClockMode::Realtime && !(lv.scale > 0)) ctx.fail(p + ".scale", "must be > 0");
  char nm[64];
  std::snprintf(nm, sizeof nm, "realtime_x%g", lv.scale);
  lv.name = lv.clock == ClockMode::Virtual ? "virtual" : nm;
  return lv;
}

}  // namespace

std::string scenarios_text(const std::vector<Scenario>& sc) {
  std::ostringstream ss;
  write_scenarios_csv(ss, sc);
  return ss.str();
}

void top_level(const Ctx& ctx, const YAML::Node& root, Campaign& c) {
  const std::string stem = fs::path(ctx.file()).stem().string();
  c.name = stem.empty() ? "campaign" : stem;
  archive::YamlLoader top(ctx, root, "");  // the top level's keys are checked by parse_campaign
  c.SerializeTop(&top);
  if (!valid_level_name(c.name)) ctx.fail("campaign", "must be a name of letters, digits, '_', '-', '.'");
  if (c.jobs < 0 || c.jobs > kMaxJobs)
    ctx.fail("jobs", "must be in [0, " + std::to_string(kMaxJobs) + "] (0 = number of cores; got " +
                         std::to_string(c.jobs) + ")");
  c.output_dir = "runs/" + c.name;
  const YAML::Node o = root["output"];
  archive::load_section(ctx, o, "output", [&](auto* a) { c.SerializeOutput(a); }, {"event_log"});
  if (o && o["event_log"]) c.event_log = parse_event_log_value(o["event_log"], ctx.file(), "output.event_log");
}

Base base(const Ctx& ctx, const YAML::Node& root) {
  Base b{root["base"]};  // copied, not assigned: assigning an absent key's node throws
  const YAML::Node& base = b.node;
  if (base && !base.IsNull() && !base.IsMap()) ctx.fail("base", "must be a mapping (a run config)");
  if (base && base.IsMap()) {
    if (base["channel"]) ctx.fail("base.channel", "is a campaign factor: list channels under factors.channels");
    if (base["output"]) ctx.fail("base.output", "set the campaign's output folder with the top-level output.dir");
    if (base["allocator"] && base["allocator"].IsMap()) {
      if (base["allocator"]["name"]) ctx.fail("base.allocator.name", "is a campaign factor: use factors.allocators");
      if (base["allocator"]["bundle_length"])
        ctx.fail("base.allocator.bundle_length", "is a campaign factor: use factors.bundle_lengths");
    }
    if (base["mission"] && base["mission"].IsMap()) {
      for (const char* k : {"scenario_file", "first_trial", "num_trials"})
        if (base["mission"][k])
          ctx.fail(std::string("base.mission.") + k, "belongs to a scenario set: use factors.scenario_sets");
    }
    if (base["testbed"] && base["testbed"].IsMap() && base["testbed"]["transport"])
      ctx.fail("base.testbed.transport", "set the transport with the top-level transport: key (or --transport)");
  }
  if (base && base.IsMap() && base["mission"] && base["mission"].IsMap()) {
    b.grid = ctx.get<int>(base["mission"], "base.mission", "grid_size", b.grid);
    b.robots = ctx.get<int>(base["mission"], "base.mission", "robots", b.robots);
  }
  b.has_plugin = base && base.IsMap() && base["allocator"] && base["allocator"].IsMap() &&
                 (base["allocator"]["plugin"] || base["allocator"]["module"]);
  return b;
}

YAML::Node factors(const Ctx& ctx, const YAML::Node& root) {
  YAML::Node factors = root["factors"];
  if (!factors || factors.IsNull()) ctx.fail("factors", "is required");
  if (!factors.IsMap()) ctx.fail("factors", "must be a mapping");
  static const std::set<std::string> known_factors{"allocators", "bundle_lengths", "channels",
                                                   "clocks",     "scenario_sets",  "seeds"};
  for (auto it = factors.begin(); it != factors.end(); ++it) {
    std::string k = it->first.as<std::string>();
    if (!known_factors.count(k))
      ctx.fail("factors." + k,
               "unknown factor (known: allocators, bundle_lengths, channels, clocks, scenario_sets, seeds)");
  }
  return factors;
}

namespace {

// A spec level factors.allocators[i] (`p`): its label, `bundle`, and the rest read as an allocator section.
AllocatorLevel allocator_spec(const Ctx& ctx, const YAML::Node& e, const std::string& p, const std::string& base_dir) {
  AllocatorLevel lv;
  lv.spec = true;
  if (!e["label"]) ctx.fail(e, p + ".label", "is required in an allocator mapping (the level's name in run ids and tables)");
  lv.label = ctx.as<std::string>(e["label"], p + ".label");
  if (!valid_level_name(lv.label))
    ctx.fail(p + ".label", "must be letters, digits, '_', '-', '.' (got '" + lv.label + "')");
  if (e["bundle_length"])
    ctx.fail(p + ".bundle_length", "is a campaign factor: use factors.bundle_lengths (or bundle: none)");
  if (e["bundle"]) {
    const std::string b = ctx.as<std::string>(e["bundle"], p + ".bundle");
    if (b != "none")
      ctx.fail(p + ".bundle", "must be none (an allocator without a bundle bound; leave it out to run every B)");
    lv.bound_free = true;
  }
  lv.cfg = parse_allocator(ctx, e, base_dir, p, {"label", "bundle"});
  if (!lv.cfg.plugin.empty()) {  // a library or a Python class runs as the plugin allocator
    if (e["name"] && lv.cfg.name != kPluginAllocatorName)
      ctx.fail(p + ".name", "must be plugin (or python) with a plugin library or module (got '" + lv.cfg.name + "')");
    lv.cfg.name = kPluginAllocatorName;
  }
  return lv;
}

}  // namespace

void allocators(const Ctx& ctx, const YAML::Node& factors, const Base& base, const std::string& base_dir, Campaign& c) {
  auto n = factor_list(ctx, factors, "allocators", true);
  auto names = allocator_names();
  if (base.has_plugin) names.push_back(kPluginAllocatorName);
  std::string known;
  for (auto& s : names) known += (known.empty() ? "" : ", ") + s;
  for (size_t i = 0; i < n.size(); ++i) {
    const YAML::Node e = n[i];
    const std::string p = "factors.allocators[" + std::to_string(i) + "]";
    AllocatorLevel lv;
    if (e.IsMap()) {
      lv = allocator_spec(ctx, e, p, base_dir);
      c.allocator_specs = true;
    } else {
      std::string a = ctx.as<std::string>(e, "factors.allocators");
      if (a == kPluginAllocatorName && !base.has_plugin)
        ctx.fail("factors.allocators",
                 "level 'plugin' needs base.allocator.plugin (the plugin library) or base.allocator.module");
      if (std::find(names.begin(), names.end(), a) == names.end())
        ctx.fail("factors.allocators", "unknown allocator '" + a + "' (known: " + known +
                                           "; or a mapping {label: L, name: N, ...}, docs/campaigns.md)");
      lv.label = a;
    }
    if (std::find(c.allocators.begin(), c.allocators.end(), lv.label) != c.allocators.end())
      ctx.fail(lv.spec ? p + ".label" : std::string("factors.allocators"), "duplicate level '" + lv.label + "'");
    c.allocators.push_back(lv.label);
    c.allocator_levels.push_back(std::move(lv));
  }
}

void bundle_lengths(const Ctx& ctx, const YAML::Node& factors, Campaign& c) {
  auto n = factor_list(ctx, factors, "bundle_lengths", true);
  for (auto e : n) {
    int b = ctx.as<int>(e, "factors.bundle_lengths");
    if (b < 1) ctx.fail("factors.bundle_lengths", "must be >= 1 (got " + std::to_string(b) + ")");
    if (b > kMaxBundleLength)
      ctx.fail("factors.bundle_lengths",
               "must be <= " + std::to_string(kMaxBundleLength) + " (got " + std::to_string(b) + ")");
    if (std::find(c.bundle_lengths.begin(), c.bundle_lengths.end(), b) != c.bundle_lengths.end())
      ctx.fail("factors.bundle_lengths", "duplicate level " + std::to_string(b));
    c.bundle_lengths.push_back(b);
  }
}

void channels(const Ctx& ctx, const YAML::Node& factors, const Base& base, Campaign& c) {
  auto n = factor_list(ctx, factors, "channels", true);
  std::set<std::string> dumped;
  for (size_t i = 0; i < n.size(); ++i) {
    const std::string p = "factors.channels[" + std::to_string(i) + "]";
    ChannelLevel lv = channel_level(ctx, n[i], p, base);
    for (auto& o : c.channels)
      if (o.name == lv.name) ctx.fail(p, "duplicate level '" + lv.name + "'");
    YAML::Emitter em;
    emit_channel(em, lv.cfg);
    if (!dumped.insert(em.c_str()).second) ctx.fail(p, "duplicate level: the same channel as an earlier entry");
    c.channels.push_back(lv);
  }
}

void clocks(const Ctx& ctx, const YAML::Node& factors, const Base& base, Campaign& c) {
  auto n = factor_list(ctx, factors, "clocks", false);
  if (!n.IsSequence()) return;
  const YAML::Node& b = base.node;
  double base_scale = 1.0;  // a bare `realtime` level runs at base.testbed.realtime_scale
  if (b && b.IsMap() && b["testbed"] && b["testbed"].IsMap() && b["testbed"]["realtime_scale"])
    base_scale = ctx.as<double>(b["testbed"]["realtime_scale"], "base.testbed.realtime_scale");
  c.clock_factor = true;
  for (auto e : n) {
    ClockLevel lv = clock_level(ctx, e, base_scale);
    for (auto& o : c.clocks)
      if (o.name == lv.name) ctx.fail("factors.clocks", "duplicate level '" + lv.name + "'");
    c.clocks.push_back(lv);
  }
}

void seeds(const Ctx& ctx, const YAML::Node& factors, Campaign& c) {
  auto n = factor_list(ctx, factors, "seeds", false);
  if (!n) return;
  for (auto e : n) {
    long s = ctx.as<long>(e, "factors.seeds");
    if (s < 0) ctx.fail("factors.seeds", "must be >= 0");
    if (std::find(c.seeds.begin(), c.seeds.end(), uint64_t(s)) != c.seeds.end())
      ctx.fail("factors.seeds", "duplicate level " + std::to_string(s));
    c.seeds.push_back(uint64_t(s));
  }
}

void scenario_sets(const Ctx& ctx, const YAML::Node& factors, const Base& base, const std::string& base_dir,
                   Campaign& c) {
  auto n = factor_list(ctx, factors, "scenario_sets", true);
  for (size_t i = 0; i < n.size(); ++i) {
    const std::string p = "factors.scenario_sets[" + std::to_string(i) + "]";
    c.sets.push_back(scenario_set(ctx, n[i], p, base, base_dir, c.sets));
  }
}

}  // namespace mrtb::campaign::parse
