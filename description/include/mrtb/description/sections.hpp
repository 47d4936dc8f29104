#pragma once
// The config sections a trial carries (allocator, timing, planner, shell, caps; the channel is
// channel_yaml.hpp): each parsed strictly from YAML (unknown keys and bad values are InputErrors that
// name the file, the key and the reason) and written out with every default, once, for both the run
// config (mrtb/orchestrator/config.hpp) and the trial description (trial_description.hpp).
#include <yaml-cpp/yaml.h>

#include <map>
#include <set>
#include <string>

#include "mrtb/description/yaml_util.hpp"
#include "mrtb/robot/allocator.hpp"
#include "mrtb/robot/shell.hpp"
#include "mrtb/sim/trial.hpp"

namespace mrtb {

// `allocator:` (`n` may be absent: the defaults). A plugin is found (relative paths against
// `base_dir`, then allocator.plugin_path), loaded, checked against a pinned plugin_sha256 and its
// params resolved here, so a bad plugin is a config error before any process starts. Errors name the
// keys under `path` (a campaign's allocator level: "factors.allocators[2]"); `more_keys` are keys the
// caller reads itself (accepted here, otherwise ignored).
AllocatorConfig parse_allocator(const yamlx::Ctx& ctx, const YAML::Node& n, const std::string& base_dir,
                                const std::string& path = "allocator", const std::set<std::string>& more_keys = {});
void emit_allocator(YAML::Emitter& o, const AllocatorConfig& a);  // the section's mapping

// `timing:`: the shell's delays and the scheduler's step timing.
void parse_timing(const yamlx::Ctx& ctx, const YAML::Node& n, ShellConfig& shell, SchedulerConfig& scheduler);
void emit_timing(YAML::Emitter& o, const ShellConfig& shell, const SchedulerConfig& scheduler);

// `planner:` (into shell.planner) and `shell:` (the blocked-goal rule).
void parse_planner(const yamlx::Ctx& ctx, const YAML::Node& n, PlannerConfig& planner);
void emit_planner(YAML::Emitter& o, const PlannerConfig& planner);
void parse_shell(const yamlx::Ctx& ctx, const YAML::Node& n, ShellConfig& shell);
void emit_shell(YAML::Emitter& o, const ShellConfig& shell);

// `caps:`.
CapsConfig parse_caps(const yamlx::Ctx& ctx, const YAML::Node& n);
void emit_caps(YAML::Emitter& o, const CapsConfig& caps);

// The keys each settings section accepts, from its field list (allocator also the plugin's keys; the
// channel's keys depend on its model: docs/netem.md).
std::map<std::string, std::set<std::string>> settings_section_keys();

// The six settings sections of mapping `root` (allocator, channel, timing, planner, shell, caps; each
// may be absent: its defaults), for a run config and a trial description alike; `robots` bounds the
// channel's per-robot keys.
inline const std::set<std::string> kSettingsSections = {"allocator", "channel", "timing", "planner", "shell", "caps"};
void parse_settings(const yamlx::Ctx& ctx, const YAML::Node& root, int robots, const std::string& base_dir,
                    TrialSettings& s);
// The six keys and their mappings, into the open mapping of `o`.
void emit_settings(YAML::Emitter& o, const TrialSettings& s);

}  // namespace mrtb
