#include "mrtb/campaign/campaign.hpp"

#include <cstdio>
#include <filesystem>

#include "campaign_parse.hpp"
#include "mrtb/description/archive.hpp"
#include "mrtb/description/channel_yaml.hpp"
#include "mrtb/description/yaml_util.hpp"
#include "mrtb/orchestrator/runner.hpp"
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

// One scenario set of the resolved definition (c.resolved), its scenarios' hash folded into `content`.
void emit_set(YAML::Emitter& o, const ScenarioSet& s, uint64_t& content) {
  std::string text = parse::scenarios_text(s.scenarios);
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

// The allocator options every level shares (the first set's allocator section, less the factors).
void emit_allocator_options(YAML::Emitter& o, const Campaign& c) {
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

// A spec level's allocator section as the definition records it: resolved params, the plugin by its
// file name, sha256 and declared version, a Python class by module, class and module sha256 (not its
// folder); the bundle length is the factor's.
void emit_spec_section(YAML::Emitter& o, const AllocatorConfig& cfg) {
  YAML::Emitter e;
  emit_allocator(e, cfg);
  YAML::Node a = YAML::Load(e.c_str());
  a.remove("bundle_length");
  if (a["plugin"]) {
    a["plugin"] = fs::path(cfg.plugin).filename().string();
    a["plugin_version"] = load_allocator_plugin(cfg.plugin).version;
    if (a["params"] && a["params"]["python.path"]) a["params"].remove("python.path");
  }
  o << a;
}

// The allocators factor of the definition: with specs every level's label, bundle binding and (a
// spec's) section; without, the list of names as before specs existed.
void emit_allocator_levels(YAML::Emitter& o, const Campaign& c) {
  o << YAML::Key << "allocators" << YAML::Value;
  if (!c.allocator_specs) {
    o << YAML::Flow << c.allocators;
    return;
  }
  o << YAML::BeginSeq;
  for (const auto& lv : c.allocator_levels) {
    o << YAML::BeginMap << YAML::Key << "label" << YAML::Value << lv.label;
    o << YAML::Key << "bundle" << YAML::Value << (lv.bound_free ? "none" : "factor");
    if (lv.spec) {
      o << YAML::Key << "allocator" << YAML::Value;
      emit_spec_section(o, lv.cfg);
    }
    o << YAML::EndMap;
  }
  o << YAML::EndSeq;
}

// Resolved definition and fingerprint (transport, jobs, retries, output folder and the testbed's
// operational settings do not change results
// and are left out of the fingerprint; absolute paths are left out so shards on other machines match).
void resolve_definition(Campaign& c) {
  YAML::Emitter o;
  o << YAML::BeginMap;
  o << YAML::Key << "campaign" << YAML::Value << c.name;
  o << YAML::Key << "factors" << YAML::Value << YAML::BeginMap;
  o << YAML::Key << "scenario_sets" << YAML::Value << YAML::BeginSeq;
  uint64_t content = kFingerprintBasis;
  for (auto& s : c.sets) emit_set(o, s, content);
  o << YAML::EndSeq;
  o << YAML::Key << "seeds" << YAML::Value << YAML::Flow << c.seeds;
  emit_allocator_levels(o, c);
  o << YAML::Key << "allocator_options" << YAML::Value;
  emit_allocator_options(o, c);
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
      o << YAML::Flow << YAML::BeginMap << YAML::Key << "clock" << YAML::Value << clock_name(k.clock) << YAML::Key << "scale"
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

// The condition of set `si` at levels (seed ei, allocator ai, B bi, channel ci, clock ki).
RunConfig condition(const Ctx& ctx, const Campaign& c, uint32_t si, uint32_t ei, uint32_t ai, uint32_t bi,
                    uint32_t ci, uint32_t ki) {
  RunConfig rc = c.sets[si].cfg;
  rc.seed.base = c.seeds[ei];
  const AllocatorLevel& lv = c.allocator_levels[ai];
  if (lv.spec)
    rc.allocator = lv.cfg;  // its own section: base.allocator's options are the bare levels'
  else
    rc.allocator.name = lv.label;
  rc.allocator.bundle_length = lv.bound_free ? kBoundFreeB : c.bundle_lengths[bi];
  rc.channel = c.channels[ci].cfg;
  rc.testbed.transport = c.transport;
  rc.output_dir = c.output_dir;
  rc.testbed.clock = c.clocks[ki].clock;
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
  return rc;
}

// Conditions and runs, in matrix order.
void expand_matrix(const Ctx& ctx, Campaign& c) {
  for (uint32_t si = 0; si < c.sets.size(); ++si) {
    const auto& s = c.sets[si];
    for (uint32_t ei = 0; ei < c.seeds.size(); ++ei)
      for (uint32_t ai = 0; ai < c.allocators.size(); ++ai)
        // A bound-free level runs at one B (kBoundFreeB), not at every level of the B factor.
        for (uint32_t bi = 0; bi < (c.allocator_levels[ai].bound_free ? 1 : c.bundle_lengths.size()); ++bi)
          for (uint32_t ci = 0; ci < c.channels.size(); ++ci)
            for (uint32_t ki = 0; ki < c.clocks.size(); ++ki) {
              const size_t cond = c.conditions.size();
              c.conditions.push_back(condition(ctx, c, si, ei, ai, bi, ci, ki));
              const int b = c.conditions.back().allocator.bundle_length;
              const std::string prefix = s.name + "/" + c.allocators[ai] + "/B" + std::to_string(b) +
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
}

}  // namespace

Campaign load_campaign(const std::string& path) {
  YAML::Node root = yamlx::load_file(path);
  fs::path base = fs::path(path).parent_path();
  return parse_campaign(root, path, base.empty() ? "." : base.string());
}

// The sections in the order their errors are reported, then what the campaign derives from them.
Campaign parse_campaign(const YAML::Node& root, const std::string& file, const std::string& base_dir) {
  Ctx ctx(file, root);
  Campaign c;
  c.source_file = file;
  if (!root || root.IsNull()) throw InputError(file + ": empty campaign file");
  {
    Campaign keys;
    ctx.only_keys(root, "", archive::section_keys([&](auto* a) { keys.SerializeTop(a); }, {"description", "base", "factors", "output"}));
  }
  parse::top_level(ctx, root, c);
  const parse::Base base = parse::base(ctx, root);
  const YAML::Node factors = parse::factors(ctx, root);
  parse::allocators(ctx, factors, base, base_dir, c);
  parse::bundle_lengths(ctx, factors, c);
  parse::channels(ctx, factors, base, c);
  parse::clocks(ctx, factors, base, c);
  parse::seeds(ctx, factors, c);
  parse::scenario_sets(ctx, factors, base, base_dir, c);
  // Without a seeds or clocks factor, one level: the base's.
  if (c.seeds.empty()) c.seeds.push_back(c.sets.front().cfg.seed.base);
  c.plugin_path = c.sets.front().cfg.allocator.plugin;
  c.plugin_sha256 = c.sets.front().cfg.allocator.plugin_sha256;
  if (c.clocks.empty()) {
    const auto& tb = c.sets.front().cfg.testbed;
    c.clocks.push_back(ClockLevel{clock_name(tb.clock), tb.clock, tb.realtime_scale});
  }
  resolve_definition(c);
  expand_matrix(ctx, c);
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
  if (c.clock_factor && c.clocks[r.clock].clock == ClockMode::Virtual) m.extra.push_back({"clock", "virtual"});
  if (c.clock_factor && c.clocks[r.clock].clock == ClockMode::Realtime) m.extra[1].second += "@" + c.clocks[r.clock].name;
  // With allocator specs every row names its level (two specs may run the same algorithm) and whether
  // it ran bound-free (bundle = none; `mrtb analyze` reports those as baselines, not as Q(B) curves).
  if (c.allocator_specs) {
    const AllocatorLevel& lv = c.allocator_levels[r.alloc];
    const RunConfig& rc = c.conditions[r.condition];
    m.condition_id = lv.label + "_h" + std::to_string(rc.allocator.bundle_length) + "_" + channel_label(rc.channel);
    m.extra.push_back({"allocator_label", lv.label});
    m.extra.push_back({"bundle", lv.bound_free ? "none" : "bound"});
  }
  return m;
}

}  // namespace mrtb::campaign
