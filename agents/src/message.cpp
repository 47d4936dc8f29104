#include "mrtb/agents/message.hpp"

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

bool payload_removed(const Payload& p) {
  if (auto* h = std::get_if<HipcEntry>(&p)) return h->removed;
  return false;
}

}  // namespace mrtb
