#pragma once
// Robot-to-robot message payloads (model.md §7.1, 11). Plain structs; the DDS adapters map them to IDL.
#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "mrtb/core/cell.hpp"

namespace mrtb {

enum class Category : uint8_t { State = 0, CollisionIntent, AcbbaEntry, PiEntry, PiClearPath, HipcEntry, Plugin };
// The channel's categories (what channel.protected names and the loss models see) are the first six. A
// plugin message (PluginMsg) travels as Category(Plugin + k), k = the channel category its plugin chose
// for it, so the world, which sees only (sender, seq, category), applies that category's protection.
inline constexpr int kChannelCategoryCount = 6;
inline constexpr int kCategoryCount = kChannelCategoryCount * 2;
inline constexpr uint32_t kPluginMsgMaxBytes = 1024;  // = MRTB_PLUGIN_MSG_MAX_BYTES
inline bool is_plugin(Category c) { return uint8_t(c) >= uint8_t(Category::Plugin); }
// The channel category of a message category (identity for the built-in payloads).
inline int channel_category(Category c) { return is_plugin(c) ? int(c) - int(Category::Plugin) : int(c); }

const char* category_name(Category c);  // "state", "collision_intent", "acbba_entry", ..., "plugin"
std::optional<Category> category_from_name(const std::string& s);
inline bool is_allocation(Category c) { return c != Category::State && c != Category::CollisionIntent; }

// Sentinels shared by the allocators (model.md §9, 8, 9).
inline constexpr double kNoBid = -1e18;
inline constexpr double kNoTime = -1e18;
inline constexpr double kInf = 1e18;
inline constexpr double kEps = 1e-9;

struct StateMsg {
  Cell loc;
};

struct IntentMsg {
  Cell loc;
  std::optional<Cell> intent;  // none = "no intent"
};

// acbba_entry: own claims, releases and rebroadcasts (model.md §9, 11).
struct AcbbaEntry {
  int sender = -1;
  Cell cell;
  std::optional<int> winner;  // none => bid NO_BID, timestamp NO_TIME
  double bid = kNoBid;
  double timestamp = kNoTime;
  bool has_bundle = false;  // order / bundle_cells / bundle_size present
  int order = -1;
  std::vector<Cell> bundle_cells;
};

// pi_entry (model.md §10).
struct PiEntry {
  int sender = -1;
  Cell cell;
  std::optional<int> owner;
  double significance = kInf;
  double timestamp = kNoTime;
  int order = -1;
  bool has_path = true;
  std::vector<Cell> path_cells;
};

// pi_clear_path (model.md §10): no x/y, passes the shell's receive filter.
struct PiClearPath {
  int sender = -1;
  double timestamp = kNoTime;
};

// hipc_entry claim or release (model.md §11).
struct HipcEntry {
  int sender = -1;
  Cell cell;
  std::optional<int> winner;
  double bid = kNoBid;
  double timestamp = kNoTime;
  int order = -1;
  bool has_bundle = true;
  std::vector<Cell> bundle_cells;
  bool removed = false;
};

// An allocator plugin's message: opaque bytes (at most kPluginMsgMaxBytes) and the channel category
// (0 .. kChannelCategoryCount-1) whose protection rule and loss decisions apply to it.
struct PluginMsg {
  uint8_t channel_category = uint8_t(Category::AcbbaEntry);
  std::vector<uint8_t> data;
};

using Payload = std::variant<StateMsg, IntentMsg, AcbbaEntry, PiEntry, PiClearPath, HipcEntry, PluginMsg>;

inline Category category_of(const Payload& p) {
  if (auto* m = std::get_if<PluginMsg>(&p)) return static_cast<Category>(int(Category::Plugin) + m->channel_category);
  return static_cast<Category>(p.index());
}

// A published message: sender, per-sender sequence number (1, 2, ...), payload.
struct Message {
  int sender = -1;
  uint32_t seq = 0;
  double sent_at = 0.0;
  Payload payload;
  Category category() const { return category_of(payload); }
};

// Size of a message on the wire in bytes, used by the channel's rate model (docs/netem.md, "Rate"):
// the fields of the IDL DataMsg packed without alignment padding. Header: sender 4 + run id 8 +
// seq 4 + sent_at 8 + payload discriminator 1 = 25; then per field: cell 8 (two int32), bool 1,
// int 4, double 8, a cell sequence 4 + 8 per cell. Every field of the payload struct counts, present
// or not (the IDL struct always carries it). One definition for in-process and DDS runs.
uint32_t payload_bytes(const Message& m);

// The cell an allocation payload is about, if it has one (used by the shell's receive filter).
std::optional<Cell> payload_cell(const Payload& p);
bool payload_removed(const Payload& p);

}  // namespace mrtb
