#include "mrtb/campaign/campaign.hpp"

#include <unistd.h>

#include <algorithm>
#include <optional>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "mrtb/core/scratch_dir.hpp"
#include "mrtb/description/channel_yaml.hpp"
#include "mrtb/orchestrator/runner.hpp"
#include "mrtb/description/yaml_util.hpp"
#include "mrtb/robot/plugin_allocator.hpp"
#include "mrtb/sim/tables.hpp"

namespace mrtb::campaign {

namespace fs = std::filesystem;
using yamlx::Ctx;

std::string hex16(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

std::vector<size_t> set_sizes(const Campaign& c) {
  std::vector<size_t> n;
  for (const auto& s : c.sets) n.push_back(s.scenarios.size());
  return n;
}

size_t scenario_count(const Campaign& c) {
  size_t n = 0;
  for (const auto& s : c.sets) n += s.scenarios.size();
  return n;
}

size_t scenario_ordinal(size_t index, size_t total, const std::vector<size_t>& sizes) {
  size_t scenarios = 0;
  for (size_t n : sizes) scenarios += n;
  if (scenarios == 0) return 0;
  const size_t per_scenario = total / scenarios;  // runs of each scenario (conditions)
  size_t first_run = 0, first_scenario = 0;
  for (size_t n : sizes) {
    const size_t runs = n * per_scenario;
    if (index < first_run + runs) return first_scenario + (index - first_run) % n;
    first_run += runs;
    first_scenario += n;
  }
  return scenarios - 1;  // an index past the matrix (not a run): the last scenario
}

int shard_of(size_t index, size_t total, const std::vector<size_t>& sizes, int shard_n) {
  if (shard_n <= 1) return 1;
  return int(scenario_ordinal(index, total, sizes) % size_t(shard_n)) + 1;
}

bool in_shard(const Campaign& c, size_t index, int shard_i, int shard_n) {
  if (shard_n <= 1) return true;
  const Run& r = c.runs[index];
  size_t ordinal = r.scenario;
  for (uint32_t s = 0; s < r.set; ++s) ordinal += c.sets[s].scenarios.size();
  return ordinal % size_t(shard_n) == size_t(shard_i - 1);
}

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

std::string scenarios_text(const std::vector<Scenario>& sc) {
  std::ostringstream ss;
  write_scenarios_csv(ss, sc);
  return ss.str();
}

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

}  // namespace

Campaign load_campaign(const std::string& path) {
  YAML::Node root = yamlx::load_file(path);
  fs::path base = fs::path(path).parent_path();
  return parse_campaign(root, path, base.empty() ? "." : base.string());
}

Campaign parse_campaign(const YAML::Node& root, const std::string& file, const std::string& base_dir) {
  Ctx ctx(file, root);
  Campaign c;
  c.source_file = file;
  if (!root || root.IsNull()) throw InputError(file + ": empty campaign file");
  ctx.only_keys(root, "", {"campaign", "description", "base", "factors", "retries", "transport", "jobs", "output"});
  {
    std::string stem = fs::path(file).stem().string();
    c.name = ctx.get<std::string>(root, "", "campaign", stem.empty() ? "campaign" : stem);
    if (!valid_level_name(c.name)) ctx.fail("campaign", "must be a name of letters, digits, '_', '-', '.'");
  }
  c.retries = ctx.get<int>(root, "", "retries", 2);
  if (c.retries < 0 || c.retries > kMaxRetries)
    ctx.fail("retries", "must be in [0, " + std::to_string(kMaxRetries) + "] (got " + std::to_string(c.retries) + ")");
  c.transport = ctx.get<std::string>(root, "", "transport", "dds");
  if (const std::string e = transport_error(c.transport); !e.empty()) ctx.fail("transport", e);
  c.jobs = ctx.get<int>(root, "", "jobs", 0);
  if (c.jobs < 0 || c.jobs > kMaxJobs)
    ctx.fail("jobs", "must be in [0, " + std::to_string(kMaxJobs) + "] (0 = number of cores; got " +
                         std::to_string(c.jobs) + ")");
  c.output_dir = "runs/" + c.name;
  if (auto o = root["output"]) {
    ctx.only_keys(o, "output", {"dir", "event_log", "plots"});
    c.output_dir = ctx.get<std::string>(o, "output", "dir", c.output_dir);
    if (o["event_log"]) c.event_log = parse_event_log_value(o["event_log"], file, "output.event_log");
    c.plots = ctx.get<bool>(o, "output", "plots", false);
  }

  // base: the run-config schema, minus what the factors and the campaign's top level own.
  YAML::Node base = root["base"];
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
  int base_grid = 19, base_robots = 4;
  if (base && base.IsMap() && base["mission"] && base["mission"].IsMap()) {
    base_grid = ctx.get<int>(base["mission"], "base.mission", "grid_size", base_grid);
    base_robots = ctx.get<int>(base["mission"], "base.mission", "robots", base_robots);
  }

  YAML::Node factors = root["factors"];
  if (!factors || factors.IsNull()) ctx.fail("factors", "is required");
  if (!factors.IsMap()) ctx.fail("factors", "must be a mapping");
  static const std::set<std::string> known_factors{"allocators", "bundle_lengths", "channels", "clocks",
                                                   "scenario_sets", "seeds"};
  for (auto it = factors.begin(); it != factors.end(); ++it) {
    std::string k = it->first.as<std::string>();
    if (!known_factors.count(k))
      ctx.fail("factors." + k,
               "unknown factor (known: allocators, bundle_lengths, channels, clocks, scenario_sets, seeds)");
  }

  // allocators
  {
    auto n = factor_list(ctx, factors, "allocators", true);
    auto names = allocator_names();
    // The `plugin` level runs the plugin that base.allocator.plugin names (with base.allocator.params).
    const bool has_plugin =
        base && base.IsMap() && base["allocator"] && base["allocator"].IsMap() &&
        (base["allocator"]["plugin"] || base["allocator"]["module"]);  // a library, or a Python class
    if (has_plugin) names.push_back(kPluginAllocatorName);
    std::string known;
    for (auto& s : names) known += (known.empty() ? "" : ", ") + s;
    for (auto e : n) {
      std::string a = ctx.as<std::string>(e, "factors.allocators");
      if (a == kPluginAllocatorName && !has_plugin)
        ctx.fail("factors.allocators",
                 "level 'plugin' needs base.allocator.plugin (the plugin library) or base.allocator.module");
      if (std::find(names.begin(), names.end(), a) == names.end())
        ctx.fail("factors.allocators", "unknown allocator '" + a + "' (known: " + known + ")");
      if (std::find(c.allocators.begin(), c.allocators.end(), a) != c.allocators.end())
        ctx.fail("factors.allocators", "duplicate level '" + a + "'");
      c.allocators.push_back(a);
    }
  }
  // bundle lengths
  {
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
  // channels
  {
    auto n = factor_list(ctx, factors, "channels", true);
    std::set<std::string> dumped;
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string p = "factors.channels[" + std::to_string(i) + "]";
      YAML::Node e = n[i];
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
        lv.cfg = parse_channel(ctx, copy, p, base_robots);
      } else {
        ctx.fail(p, "must be a mapping");
      }
      lv.label = channel_label(lv.cfg);
      lv.name = name.empty() ? lv.label : name;
      if (!valid_level_name(lv.name))
        ctx.fail(p + ".name", "must be letters, digits, '_', '-', '.' (got '" + lv.name + "')");
      for (auto& o : c.channels)
        if (o.name == lv.name) ctx.fail(p, "duplicate level '" + lv.name + "'");
      YAML::Emitter em;
      emit_channel(em, lv.cfg);
      if (!dumped.insert(em.c_str()).second) ctx.fail(p, "duplicate level: the same channel as an earlier entry");
      c.channels.push_back(lv);
    }
  }
  // clocks: `virtual`, `realtime` (at base.testbed.realtime_scale) or {clock: realtime, scale: S}
  if (auto n = factor_list(ctx, factors, "clocks", false); n.IsSequence()) {
    double base_scale = 1.0;
    if (base && base.IsMap() && base["testbed"] && base["testbed"].IsMap() && base["testbed"]["realtime_scale"])
      base_scale = ctx.as<double>(base["testbed"]["realtime_scale"], "base.testbed.realtime_scale");
    c.clock_factor = true;
    for (auto e : n) {
      ClockLevel lv;
      const std::string p = "factors.clocks";
      if (e.IsScalar()) {
        lv.clock = ctx.as<std::string>(e, p);
        lv.scale = base_scale;
      } else if (e.IsMap()) {
        ctx.only_keys(e, p, {"clock", "scale"});
        lv.clock = ctx.get<std::string>(e, p, "clock", "realtime");
        lv.scale = ctx.get<double>(e, p, "scale", base_scale);
      } else {
        ctx.fail(p, "each level is virtual, realtime or {clock: realtime, scale: S}");
      }
      if (lv.clock != "virtual" && lv.clock != "realtime")
        ctx.fail(p, "must be virtual or realtime (got '" + lv.clock + "')");
      if (lv.clock == "realtime" && !(lv.scale > 0)) ctx.fail(p + ".scale", "must be > 0");
      char nm[64];
      std::snprintf(nm, sizeof nm, "realtime_x%g", lv.scale);
      lv.name = lv.clock == "virtual" ? "virtual" : nm;
      for (auto& o : c.clocks)
        if (o.name == lv.name) ctx.fail(p, "duplicate level '" + lv.name + "'");
      c.clocks.push_back(lv);
    }
  }
  // seeds
  if (auto n = factor_list(ctx, factors, "seeds", false)) {
    for (auto e : n) {
      long s = ctx.as<long>(e, "factors.seeds");
      if (s < 0) ctx.fail("factors.seeds", "must be >= 0");
      if (std::find(c.seeds.begin(), c.seeds.end(), uint64_t(s)) != c.seeds.end())
        ctx.fail("factors.seeds", "duplicate level " + std::to_string(s));
      c.seeds.push_back(uint64_t(s));
    }
  }
  // scenario sets
  {
    auto n = factor_list(ctx, factors, "scenario_sets", true);
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string p = "factors.scenario_sets[" + std::to_string(i) + "]";
      YAML::Node e = n[i];
      if (!e.IsMap()) ctx.fail(p, "must be a mapping {name, file} or {name, generate: {...}}");
      ctx.only_keys(e, p, {"name", "file", "generate", "first_trial", "num_trials"});
      ScenarioSet s;
      s.name = ctx.require<std::string>(e, p, "name");
      if (!valid_level_name(s.name))
        ctx.fail(p + ".name", "must be letters, digits, '_', '-', '.' (got '" + s.name + "')");
      for (auto& o : c.sets)
        if (o.name == s.name) ctx.fail(p + ".name", "duplicate level '" + s.name + "'");
      const bool has_file = bool(e["file"]), has_gen = bool(e["generate"]);
      if (has_file == has_gen) ctx.fail(p, "needs exactly one of 'file' or 'generate'");
      YAML::Node set_base = base ? YAML::Clone(base) : YAML::Node(YAML::NodeType::Map);
      if (has_file) {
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
      } else {
        if (e["first_trial"] || e["num_trials"])
          ctx.fail(p, "first_trial/num_trials apply to a file; a generated set has 'count'");
        YAML::Node g = e["generate"];
        const std::string gp = p + ".generate";
        ctx.only_keys(g, gp, {"grid", "robots", "targets", "count", "seed"});
        s.generated = true;
        s.grid = ctx.get<int>(g, gp, "grid", base_grid);
        s.robots = ctx.get<int>(g, gp, "robots", base_robots);
        s.targets = ctx.require<int>(g, gp, "targets");
        s.count = ctx.require<int>(g, gp, "count");
        long sd = ctx.require<long>(g, gp, "seed");
        if (s.grid < 2) ctx.fail(gp + ".grid", "must be >= 2");
        if (s.grid > kMaxGridSide)
          ctx.fail(gp + ".grid",
                   "must be <= " + std::to_string(kMaxGridSide) + " (got " + std::to_string(s.grid) + ")");
        if (s.robots < 1 || s.robots > s.grid) ctx.fail(gp + ".robots", "must be in [1, grid]");
        if (s.robots > kMaxRobots) ctx.fail(gp + ".robots", "must be <= " + std::to_string(kMaxRobots));
        if (s.targets < 1 || s.targets > kMaxScenarioTargets)
          ctx.fail(gp + ".targets", "must be in [1, " + std::to_string(kMaxScenarioTargets) + "]");
        if (s.targets > s.grid * s.grid - s.robots) ctx.fail(gp + ".targets", "more targets than free cells");
        if (s.count < 1) ctx.fail(gp + ".count", "must be >= 1");
        if (s.count > kMaxScenarioRows) ctx.fail(gp + ".count", "must be <= " + std::to_string(kMaxScenarioRows));
        if (sd < 0) ctx.fail(gp + ".seed", "must be >= 0");
        s.gen_seed = uint64_t(sd);
        s.scenarios = generate_scenarios(s.grid, s.count, s.targets, s.robots, s.gen_seed);
        s.source = "generate(grid=" + std::to_string(s.grid) + " robots=" + std::to_string(s.robots) +
                   " targets=" + std::to_string(s.targets) + " count=" + std::to_string(s.count) +
                   " seed=" + std::to_string(s.gen_seed) + ")";
      }
      try {
        s.cfg = parse_set_config(set_base, s, file, base_dir);
        if (!s.generated) s.scenarios = load_selected_scenarios(s.cfg);
      } catch (const InputError& err) {
        throw InputError(file + ": scenario set '" + s.name + "' does not load: " + err.what());
      }
      s.cfg.mission.scenario_file = s.source;
      if (s.generated) s.cfg.mission.scenario_path = s.source;  // no file: the generator spec
      if (s.scenarios.empty()) ctx.fail(p, "selects no scenarios");
      c.sets.push_back(std::move(s));
    }
  }
  if (c.seeds.empty()) c.seeds.push_back(c.sets.front().cfg.seed.base);
  c.plugin_path = c.sets.front().cfg.allocator.plugin;
  c.plugin_sha256 = c.sets.front().cfg.allocator.plugin_sha256;
  if (c.clocks.empty()) {
    const auto& tb = c.sets.front().cfg.testbed;
    c.clocks.push_back(ClockLevel{clock_name(tb.clock), clock_name(tb.clock), tb.realtime_scale});
  }

  // Resolved definition and fingerprint (transport, jobs, retries, output folder and the testbed's
  // operational settings do not change results
  // and are left out of the fingerprint; absolute paths are left out so shards on other machines match).
  {
    YAML::Emitter o;
    o << YAML::BeginMap;
    o << YAML::Key << "campaign" << YAML::Value << c.name;
    o << YAML::Key << "factors" << YAML::Value << YAML::BeginMap;
    o << YAML::Key << "scenario_sets" << YAML::Value << YAML::BeginSeq;
    uint64_t content = kFingerprintBasis;
    for (auto& s : c.sets) {
      std::string text = scenarios_text(s.scenarios);
      uint64_t h = fnv1a64(text.data(), text.size());
      content = fnv1a64(&h, sizeof h, content);
      o << YAML::BeginMap << YAML::Key << "name" << YAML::Value << s.name;
      o << YAML::Key << "source" << YAML::Value << s.source;
      o << YAML::Key << "scenarios" << YAML::Value << s.scenarios.size();
      o << YAML::Key << "first_trial_id" << YAML::Value << s.scenarios.front().trial_id;
      o << YAML::Key << "last_trial_id" << YAML::Value << s.scenarios.back().trial_id;
      o << YAML::Key << "scenarios_hash" << YAML::Value << hex16(h);
      YAML::Node cfg = YAML::Load(dump_run_config(s.cfg));
      cfg["mission"]["scenario_file"] = s.source;
      // Of the testbed section only the clock can change results; limits, grace, domains and process
      // reuse are operational and may differ between a campaign and its resumption.
      {
        YAML::Node tb;
        tb["clock"] = cfg["testbed"]["clock"];
        cfg["testbed"] = tb;
      }
      cfg.remove("output");
      cfg.remove("allocator");
      cfg.remove("channel");
      if (cfg["mission"]) {
        YAML::Node mm = cfg["mission"];
        mm.remove("first_trial");
        mm.remove("num_trials");
      }
      o << YAML::Key << "config" << YAML::Value << cfg;
      o << YAML::EndMap;
    }
    o << YAML::EndSeq;
    o << YAML::Key << "seeds" << YAML::Value << YAML::Flow << c.seeds;
    o << YAML::Key << "allocators" << YAML::Value << YAML::Flow << c.allocators;
    o << YAML::Key << "allocator_options" << YAML::Value;
    {
      YAML::Node a = YAML::Load(dump_run_config(c.sets.front().cfg))["allocator"];
      a.remove("name");
      a.remove("bundle_length");
      if (a["plugin"]) {
        a["plugin"] = fs::path(a["plugin"].as<std::string>()).filename().string();  // no absolute path
        // The version the plugin declares (its build is named by plugin_sha256, from the config).
        a["plugin_version"] = load_allocator_plugin(c.plugin_path).version;
        // A Python class is named by its module, class and module_sha256, not by the folder it is in.
        if (a["params"] && a["params"]["python.path"]) a["params"].remove("python.path");
      }
      o << a;
    }
    o << YAML::Key << "bundle_lengths" << YAML::Value << YAML::Flow << c.bundle_lengths;
    o << YAML::Key << "channels" << YAML::Value << YAML::BeginSeq;
    for (auto& ch : c.channels) {
      o << YAML::BeginMap << YAML::Key << "name" << YAML::Value << ch.name;
      o << YAML::Key << "label" << YAML::Value << ch.label << YAML::Key << "config" << YAML::Value;
      emit_channel(o, ch.cfg);
      o << YAML::EndMap;
    }
    o << YAML::EndSeq;
    if (c.clock_factor) {  // only with the factor: earlier campaigns keep their fingerprints
      o << YAML::Key << "clocks" << YAML::Value << YAML::BeginSeq;
      for (auto& k : c.clocks)
        o << YAML::Flow << YAML::BeginMap << YAML::Key << "clock" << YAML::Value << k.clock << YAML::Key << "scale"
          << YAML::Value << k.scale << YAML::EndMap;
      o << YAML::EndSeq;
    }
    o << YAML::EndMap;
    o << YAML::Key << "matrix_order" << YAML::Value
      << (c.clock_factor ? "scenario_set, seed, allocator, bundle_length, channel, clock, trial"
                         : "scenario_set, seed, allocator, bundle_length, channel, trial");
    o << YAML::EndMap;
    std::string def = std::string(o.c_str()) + "\n";
    uint64_t h = fnv1a64(def.data(), def.size());
    h = fnv1a64(&content, sizeof content, h);
    c.fingerprint = hex16(h);
    c.resolved = def;
  }

  // Conditions and runs, in matrix order.
  for (uint32_t si = 0; si < c.sets.size(); ++si) {
    const auto& s = c.sets[si];
    for (uint32_t ei = 0; ei < c.seeds.size(); ++ei)
      for (uint32_t ai = 0; ai < c.allocators.size(); ++ai)
        for (uint32_t bi = 0; bi < c.bundle_lengths.size(); ++bi)
          for (uint32_t ci = 0; ci < c.channels.size(); ++ci)
            for (uint32_t ki = 0; ki < c.clocks.size(); ++ki) {
            RunConfig rc = s.cfg;
            rc.seed.base = c.seeds[ei];
            rc.allocator.name = c.allocators[ai];
            rc.allocator.bundle_length = c.bundle_lengths[bi];
            rc.channel = c.channels[ci].cfg;
            (void)parse_transport(c.transport, rc.testbed.transport);  // checked when parsed
            rc.output_dir = c.output_dir;
            (void)parse_clock(c.clocks[ki].clock, rc.testbed.clock);  // checked when parsed
            rc.testbed.realtime_scale = c.clocks[ki].scale;
            if (rc.testbed.clock == ClockMode::Realtime) {  // the agents decide on arrival (as in a run config)
              rc.channel.decisions = netem::DecisionSource::Local;
              RunConfig chk = rc;  // the transport is checked when the campaign runs (--transport may change it)
              chk.testbed.transport = Transport::Dds;
              if (auto [key, why] = realtime_problem(chk); !key.empty())
                ctx.fail("factors.clocks", "channel '" + c.channels[ci].name + "': " + key + ": " + why);
            }
            rc.event_log = c.event_log;
            rc.plots = c.plots;  // the processes record the event log the picture is drawn from
            const size_t cond = c.conditions.size();
            c.conditions.push_back(std::move(rc));
            const std::string prefix = s.name + "/" + c.allocators[ai] + "/B" + std::to_string(c.bundle_lengths[bi]) +
                                       "/" + c.channels[ci].name + (c.clock_factor ? "/" + c.clocks[ki].name : "") +
                                       "/s" + std::to_string(c.seeds[ei]) + "/trial";
            for (uint32_t ti = 0; ti < s.scenarios.size(); ++ti) {
              Run r;
              r.index = c.runs.size();
              r.set = si, r.seed = ei, r.alloc = ai, r.b = bi, r.channel = ci, r.scenario = ti;
              r.clock = ki;
              r.condition = cond;
              char num[16];
              std::snprintf(num, sizeof num, "%04d", s.scenarios[ti].trial_id);
              r.id = prefix + num;
              c.runs.push_back(std::move(r));
            }
          }
  }
  return c;
}

const RunConfig& run_config(const Campaign& c, const Run& r) { return c.conditions[r.condition]; }

TrialSpec run_spec(const Campaign& c, const Run& r) {
  return make_trial_spec(c.conditions[r.condition], c.sets[r.set].scenarios[r.scenario]);
}

RunMeta run_meta_for(const Campaign& c, const Run& r) {
  RunMeta m = run_meta(c.conditions[r.condition]);
  m.extra = {{"scenario_set", c.sets[r.set].name},
             {"channel", c.channels[r.channel].name},  // the level's name (default: the channel label)
             {"seed_base", std::to_string(c.seeds[r.seed])},
             {"run_id", r.id},
             {"campaign", c.name}};
  // With a clocks factor every row says its clock: realtime rows carry clock and figures from the
  // run itself (append_trial), virtual rows get clock = virtual here. A real-time level is its own
  // channel condition for `mrtb analyze` (which keys rows by set, allocator, B, channel, trial):
  // its `channel` column is "NAME@realtime_xS", so both clocks sit side by side in one analysis.
  if (c.clock_factor && c.clocks[r.clock].clock == "virtual") m.extra.push_back({"clock", "virtual"});
  if (c.clock_factor && c.clocks[r.clock].clock == "realtime") m.extra[1].second += "@" + c.clocks[r.clock].name;
  return m;
}

}  // namespace mrtb::campaign
