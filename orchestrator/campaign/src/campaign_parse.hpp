#pragma once
// The sections of a campaign file, one reader each (campaign_parse.cpp); parse_campaign
// (campaign.cpp) calls them in the order the file's errors are reported in.
#include <yaml-cpp/yaml.h>

#include <string>
#include <vector>

#include "mrtb/campaign/campaign.hpp"
#include "mrtb/description/yaml_util.hpp"

namespace mrtb::campaign::parse {

// What the factors read of `base:` (the run-config schema, minus what the factors and the top level own).
struct Base {
  YAML::Node node;            // base: as written (undefined when absent)
  int grid = 19, robots = 4;  // base.mission.grid_size / robots: a generated set's and a channel's defaults
  // base.allocator.plugin (a library) or base.allocator.module (a Python class): the `plugin` level runs it.
  bool has_plugin = false;
};

// campaign, retries, transport, jobs and output.
void top_level(const yamlx::Ctx& ctx, const YAML::Node& root, Campaign& c);
// base: refuses the keys the factors and the top level own; reads the defaults the factors use.
Base base(const yamlx::Ctx& ctx, const YAML::Node& root);
// factors: a mapping of known factors only.
YAML::Node factors(const yamlx::Ctx& ctx, const YAML::Node& root);
// The factors' levels, each into its list of `c` (clocks and seeds are optional: left empty without).
// A spec level's plugin or Python folder is found relative to `base_dir` (the campaign file's folder).
void allocators(const yamlx::Ctx& ctx, const YAML::Node& factors, const Base& base, const std::string& base_dir,
                Campaign& c);
void bundle_lengths(const yamlx::Ctx& ctx, const YAML::Node& factors, Campaign& c);
void channels(const yamlx::Ctx& ctx, const YAML::Node& factors, const Base& base, Campaign& c);
void clocks(const yamlx::Ctx& ctx, const YAML::Node& factors, const Base& base, Campaign& c);
void seeds(const yamlx::Ctx& ctx, const YAML::Node& factors, Campaign& c);
// Each set's scenarios are loaded and its base config resolved (relative files against `base_dir`).
void scenario_sets(const yamlx::Ctx& ctx, const YAML::Node& factors, const Base& base, const std::string& base_dir,
                   Campaign& c);

// A set's scenarios as the scenario-file CSV text (what a generated set is written as and hashed by).
std::string scenarios_text(const std::vector<Scenario>& sc);

}  // namespace mrtb::campaign::parse
