#include "mrtb/robot/message.hpp"

namespace mrtb {

const char* category_name(Category c) {
  switch (c) {
    case Category::State: return "state";
    case Category::CollisionIntent: return "collision_intent";
    case Category::AcbbaEntry: return "acbba_entry";
    case Category::PiEntry: return "pi_entry";
    case Category::PiClearPath: return "pi_clear_path";
    case Category::HipcEntry: return "hipc_entry";
    default: break;
  }
  return is_plugin(c) ? "plugin" : "?";
}

std::optional<Category> category_from_name(const std::string& s) {
  for (int i = 0; i <= int(Category::Plugin); ++i)
    if (s == category_name(static_cast<Category>(i))) return static_cast<Category>(i);
  return std::nullopt;
}

std::optional<Cell> payload_cell(const Payload& p) {
  if (auto* a = std::get_if<AcbbaEntry>(&p)) return a->cell;
  if (auto* q = std::get_if<PiEntry>(&p)) return q->cell;
  if (auto* h = std::get_if<HipcEntry>(&p)) return h->cell;
  return std::nullopt;
}

uint32_t payload_bytes(const Message& m) {
  constexpr uint32_t kHeader = 4 + 8 + 4 + 8 + 1, kCell = 8, kBool = 1, kInt = 4, kDouble = 8, kSeqLen = 4;
  auto cells = [](const std::vector<Cell>& v) { return kSeqLen + kCell * uint32_t(v.size()); };
  struct Size {
    decltype(cells) seq;
    uint32_t operator()(const StateMsg&) const { return kCell; }
    uint32_t operator()(const IntentMsg&) const { return kCell + kBool + kCell; }
    uint32_t operator()(const AcbbaEntry& e) const {
      return kInt + kCell + kBool + kInt + kDouble + kDouble + kBool + kInt + seq(e.bundle_cells);
    }
    uint32_t operator()(const PiEntry& e) const {
      return kInt + kCell + kBool + kInt + kDouble + kDouble + kInt + kBool + seq(e.path_cells);
    }
    uint32_t operator()(const PiClearPath&) const { return kInt + kDouble; }
    uint32_t operator()(const HipcEntry& e) const {
      return kInt + kCell + kBool + kInt + kDouble + kDouble + kInt + kBool + seq(e.bundle_cells) + kBool;
    }
    uint32_t operator()(const PluginMsg& p) const { return kSeqLen + uint32_t(p.data.size()); }
  };
  return kHeader + std::visit(Size{cells}, m.payload);
}

bool payload_removed(const Payload& p) {
  if (auto* h = std::get_if<HipcEntry>(&p)) return h->removed;
  return false;
}

}  // namespace mrtb
