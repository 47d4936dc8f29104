#pragma once
// A campaign file: a `base:` run config plus `factors:` that expand into a run matrix with stable ids.
//
// Matrix order (the order of rows in the combined tables): scenario set, seed base, allocator, B,
// channel, clock, then scenario (trial) — the trial index varies fastest. Run index = position in that order.
#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <string>
#include <vector>

#include "mrtb/core/hash.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/sim/tables.hpp"

namespace mrtb::campaign {

// Bounds of a campaign's `jobs` (runs at a time; 0 = the number of cores, at most this) and `retries`.
inline constexpr int kMaxJobs = 128;
inline constexpr int kMaxRetries = 100;

struct ScenarioSet {
  std::string name;
  std::string file;  // as written in the campaign file (empty for a generated set)
  std::string path;  // resolved against the campaign file's folder
  bool generated = false;
  int grid = 19, robots = 4, targets = 0, count = 0;  // generator spec (generated sets)
  uint64_t gen_seed = 0;
  std::string source;  // the scenario_file column: the file as written or "generate(...)"
  RunConfig cfg;       // base config resolved for this set (mission fields filled in)
  std::vector<Scenario> scenarios;
};

struct ChannelLevel {
  std::string name;   // used in run ids
  std::string label;  // channel_label(): the `channel` column
  netem::ChannelConfig cfg;
};

// A level of the optional `clocks` factor: virtual, or realtime at a scale (docs/campaigns.md).
struct ClockLevel {
  std::string name;  // used in run ids: "virtual", "realtime_x0.05"
  ClockMode clock = ClockMode::Virtual;
  double scale = 1.0;
};

// A level of the allocators factor (docs/campaigns.md, "Allocator levels"): a bare name (its label is
// the name; a built-in, or `plugin` for base.allocator's plugin) or a spec, a mapping read like a run
// config's allocator section plus its label and optionally `bundle: none`.
struct AllocatorLevel {
  std::string label;        // run ids; with specs also the allocator_label column
  bool spec = false;        // written as a mapping: `cfg` is its resolved allocator section
  bool bound_free = false;  // bundle: none: one run per scenario, channel, seed and clock, at kBoundFreeB
  AllocatorConfig cfg;      // a spec's section (its bundle_length set per run)
};
// The bundle_length of a bound-free level's runs (and the B of their run ids).
inline constexpr int kBoundFreeB = 1;

struct Run {
  size_t index = 0;
  uint32_t set = 0, seed = 0, alloc = 0, b = 0, channel = 0, scenario = 0;  // level indices
  uint32_t clock = 0;                                                       // index into Campaign::clocks
  size_t condition = 0;                                                     // index into Campaign::conditions
  std::string id;  // e.g. t10/acbba/B3/bernoulli_0.25/s0/trial0042
};

struct Campaign {
  std::string name;
  std::string source_file;
  std::vector<ScenarioSet> sets;
  std::vector<std::string> allocators;  // the levels' labels, in factor order
  std::vector<AllocatorLevel> allocator_levels;
  // Some level is a spec mapping: the tables carry allocator_label and bundle columns and the resolved
  // definition lists every level's section. Without one, both are as they were before specs.
  bool allocator_specs = false;
  std::vector<int> bundle_lengths;
  std::vector<ChannelLevel> channels;
  std::vector<uint64_t> seeds;
  // The `clocks` factor; without it one implicit level (the base's testbed.clock), no column, and run
  // ids and fingerprints as before.
  std::vector<ClockLevel> clocks;
  bool clock_factor = false;
  int retries = 2;
  Transport transport = Transport::Dds;
  int jobs = 0;  // 0 = number of cores
  std::string output_dir;
  // output.event_log: keep the runs' event logs in <output dir>/event_logs/<run id>.csv (false by
  // default; failed: only runs whose final attempt failed). docs/observing.md.
  EventLogMode event_log = EventLogMode::Off;
  // output.plots: each run's trajectory picture as <output dir>/plots/<run id>.png (its final attempt;
  // false by default). Like event_log, not part of the campaign's identity.
  bool plots = false;
  // The campaign file's top-level plain keys and its output section (mrtb/core/name_value.hpp); the
  // loader also checks the name's characters and the jobs bound, and reads output.event_log itself.
  template <class A>
  void SerializeTop(A* a) {
    a->Visit(NameValue<std::string>{"campaign", &name});
    a->Visit(MRTB_NVP(retries), Bound::interval_of(0, kMaxRetries));
    a->Visit(MRTB_NVP(transport));
    a->Visit(MRTB_NVP(jobs));
  }
  template <class A>
  void SerializeOutput(A* a) {
    a->Visit(NameValue<std::string>{"dir", &output_dir});
    a->Visit(MRTB_NVP(plots));
  }
  // base.allocator.plugin (the `plugin` level's library): its absolute path and the SHA-256 of the file
  // as loaded, both empty without a plugin. The hash is part of the fingerprint and of the journal's
  // header, so that a resume or a merge can name both builds when they differ.
  std::string plugin_path, plugin_sha256;
  std::string resolved;     // resolved campaign definition (YAML text, every default written out)
  std::string fingerprint;  // 16 hex digits: hash of the resolved definition and the scenario contents

  // One RunConfig per (set, seed, allocator, B, channel), in matrix order.
  std::vector<RunConfig> conditions;
  std::vector<Run> runs;
  size_t size() const { return runs.size(); }
};

// Loads and validates a campaign file (InputError naming the file, key and reason on any problem).
Campaign load_campaign(const std::string& path);
Campaign parse_campaign(const YAML::Node& root, const std::string& source_name, const std::string& base_dir);

// The RunConfig of one run (its condition) and its TrialSpec.
const RunConfig& run_config(const Campaign& c, const Run& r);
TrialSpec run_spec(const Campaign& c, const Run& r);
// Factor columns appended to every table row: campaign, run_id, scenario_set, channel, seed_base.
RunMeta run_meta_for(const Campaign& c, const Run& r);

// Shards hold whole scenarios: every run of one (scenario set, trial) -- all seeds, allocators, B,
// channels and clocks of it -- is in the same shard, so a shard is analysable alone. The scenarios are
// numbered in matrix order (the sets' scenarios one after another: the scenario ordinal) and shard I of
// N (1-based) holds the scenarios whose ordinal mod N == I - 1.
//
// The scenario counts of the sets, in set order: with the run count, what the shards are cut by.
std::vector<size_t> set_sizes(const Campaign& c);
// The scenario ordinal of the run at `index` of a matrix of `total` runs whose sets hold `sizes`
// scenarios (the matrix is set-major, the trial varies fastest, and every set has total / sum(sizes)
// runs per scenario).
size_t scenario_ordinal(size_t index, size_t total, const std::vector<size_t>& sizes);
// The shard (1-based, of N) holding the run at `index`.
int shard_of(size_t index, size_t total, const std::vector<size_t>& sizes, int shard_n);
// Whether shard I of N holds run `index` of the campaign.
bool in_shard(const Campaign& c, size_t index, int shard_i, int shard_n);
// The number of scenarios of the campaign (what bounds the shards that hold a run).
size_t scenario_count(const Campaign& c);

// The fingerprint's FNV-1a basis: FNV's standard offset basis with its last digit dropped, as in the
// first release; kept so that existing journals keep resuming (changing it changes every fingerprint).
inline constexpr uint64_t kFingerprintBasis = 1469598103934665603ULL;
inline uint64_t fnv1a64(const void* data, size_t n, uint64_t h = kFingerprintBasis) {
  return mrtb::fnv1a64(data, n, h);
}
std::string hex16(uint64_t v);

}  // namespace mrtb::campaign
