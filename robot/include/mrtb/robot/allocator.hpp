#pragma once
// The allocator interface of model.md §8. One instance per robot; state lives in the instance.
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "mrtb/core/name_value.hpp"
#include "mrtb/robot/message.hpp"
#include "mrtb/robot/robot_state.hpp"

namespace mrtb {

// Which HIPC stall recovery (model.md §11): mark peers unpredictable (HEAD, 1c47f4a) or only reset the
// plan state (87b9005).
enum class HipcStallRecovery { MarkPeers, ResetOnly };
inline EnumNames<HipcStallRecovery> names_of(HipcStallRecovery) {
  static constexpr std::pair<HipcStallRecovery, const char*> k[] = {{HipcStallRecovery::MarkPeers, "mark_peers"},
                                                                    {HipcStallRecovery::ResetOnly, "reset_only"}};
  return k;
}

// The largest bundle bound a config may give (allocator.bundle_length, a campaign's bundle_lengths).
inline constexpr int kMaxBundleLength = 1000;

struct AllocatorConfig {
  std::string name = "acbba";              // acbba | pi | hipc | nearest | plugin
  int bundle_length = 3;                   // B >= 1
  std::optional<int> max_candidate_cells;  // none = all valid task cells
  HipcStallRecovery hipc_stall_recovery = HipcStallRecovery::MarkPeers;
  // name == "plugin" (docs/writing-an-allocator.md): the plugin library's absolute path and the
  // parameters as the plugin resolved them (defaults filled in). A campaign's base may set them with a
  // built-in name (its `plugin` level uses them); a built-in allocator never reads them.
  std::string plugin;
  std::map<std::string, std::string> params;
  // The plugin's content hash (SHA-256 of the library as loaded). Given in a config
  // (allocator.plugin_sha256, as config_used.yaml records it), a library with another hash is refused.
  std::string plugin_sha256;
  // The trial's seed, filled in by the runners when they build a trial's allocators
  // (trial_allocator(spec) in mrtb/sim/trial.hpp): seeds a plugin's own random stream.
  uint64_t trial_seed = 0;
  // The `allocator:` section's own fields (mrtb/core/name_value.hpp); the loader checks `name` against
  // the allocators it knows and reads the plugin's keys (plugin, plugin_path, plugin_sha256, params,
  // module, class, path) itself (mrtb/description/sections.hpp).
  template <class A>
  void Serialize(A* a) {
    a->Visit(MRTB_NVP(name));
    a->Visit(MRTB_NVP(bundle_length), Bound::range(1, kMaxBundleLength));
    a->Visit(MRTB_NVP(max_candidate_cells), Bound::at_least(1));
    a->Visit(MRTB_NVP(hipc_stall_recovery));
  }
};

// The allocator name that loads `AllocatorConfig::plugin`.
inline constexpr const char* kPluginAllocatorName = "plugin";

class Allocator {
 public:
  virtual ~Allocator() = default;
  // Name written in the tables' `algorithm` column: "ACBBA", "PI", "HIPC", "NEAREST".
  virtual std::string name() const = 0;
  // model.md §5.3 step 3: the current goal is none or inactive. Returns the new goal (an active task) or none.
  virtual std::optional<Cell> choose_goal(RobotState& robot) = 0;
  // Outbound hook: called right after every choose_goal round and right after every move. Appends the
  // payloads to publish, in order.
  virtual void outbound(RobotState& robot, std::vector<Payload>& out) = 0;
  // An allocation payload from a peer that passed the shell's receive filter (model.md §8).
  virtual void receive(RobotState& robot, int sender, const Payload& payload) = 0;
  // model.md §5.10. Returns true if the allocator reset itself (the shell then calls choose_goal again).
  virtual bool recover_stalled(RobotState& robot) = 0;
  // What the robot has claimed, in its allocator's order (ACBBA / HIPC: the bundle, PI: the path), for
  // the event log (docs/observing.md). Read only when the log is on; never part of a decision. Default:
  // none (a plugin or an allocator without a bundle).
  virtual std::vector<Cell> bundle() const { return {}; }
};

// Builds the allocator named in the config (the one factory both runners call); throws
// std::invalid_argument for an unknown name or B < 1, and for a plugin that does not load (a plugin that
// refuses to create its instance makes the robot's first allocator call throw, failing the trial).
std::unique_ptr<Allocator> make_allocator(const AllocatorConfig& cfg);
// The built-in allocators' names (make_allocator also accepts kPluginAllocatorName).
std::vector<std::string> allocator_names();

}  // namespace mrtb
