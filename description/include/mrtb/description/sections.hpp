#pragma once
// The config sections a trial carries (allocator, timing, planner, shell, caps; the channel is
// channel_yaml.hpp): each parsed strictly from YAML (unknown keys and bad values are InputErrors that
// name the file, the key and the reason) and written out with every default, once, for both the run
// config (mrtb/orchestrator/config.hpp) and the trial description (trial_description.hpp).
#include <yaml-cpp/yaml.h>

#include <string>

#include "mrtb/description/yaml_util.hpp"
#include "mrtb/robot/allocator.hpp"
#include "mrtb/robot/shell.hpp"
#include "mrtb/sim/trial.hpp"

namespace mrtb {

// Upper bounds of sizes (documented in docs/configuration.md); larger values are refused by the loader.
// (kMaxCapEvents, the caps' bound, lives with CapsConfig in mrtb/sim/trial.hpp.)
inline constexpr int kMaxBundleLength = 1000;  // allocator.bundle_length, factors.bundle_lengths

// `allocator:` (`n` may be absent: the defaults). A plugin is found (relative paths against
// `base_dir`, then allocator.plugin_path), loaded, checked against a pinned plugin_sha256 and its
// params resolved here, so a bad plugin is a config error before any process starts.
AllocatorConfig parse_allocator(const yamlx::Ctx& ctx, const YAML::Node& n, const std::string& base_dir);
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

}  // namespace mrtb
