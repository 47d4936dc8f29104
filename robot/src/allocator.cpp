#include "mrtb/robot/allocator.hpp"

#include <stdexcept>

#include "mrtb/robot/acbba.hpp"
#include "mrtb/robot/hipc.hpp"
#include "mrtb/robot/nearest.hpp"
#include "mrtb/robot/pi.hpp"
#include "mrtb/robot/plugin_allocator.hpp"

namespace mrtb {

namespace {
struct Entry {
  const char* name;
  std::unique_ptr<Allocator> (*make)(const AllocatorConfig&);
};
// Implementations chosen by name in the config.
const Entry kAllocators[] = {
    {"acbba",
     [](const AllocatorConfig& c) -> std::unique_ptr<Allocator> { return std::make_unique<AcbbaAllocator>(c); }},
    {"pi", [](const AllocatorConfig& c) -> std::unique_ptr<Allocator> { return std::make_unique<PiAllocator>(c); }},
    {"hipc", [](const AllocatorConfig& c) -> std::unique_ptr<Allocator> { return std::make_unique<HipcAllocator>(c); }},
    {"nearest",
     [](const AllocatorConfig&) -> std::unique_ptr<Allocator> { return std::make_unique<NearestAllocator>(); }},
};
}  // namespace

std::vector<std::string> allocator_names() {
  std::vector<std::string> names;
  for (auto& e : kAllocators) names.push_back(e.name);
  return names;
}

std::unique_ptr<Allocator> make_allocator(const AllocatorConfig& cfg) {
  if (cfg.bundle_length < 1)
    throw std::invalid_argument("bundle_length must be >= 1 (got " + std::to_string(cfg.bundle_length) + ")");
  for (auto& e : kAllocators)
    if (cfg.name == e.name) return e.make(cfg);
  if (cfg.name == kPluginAllocatorName) return make_plugin_allocator(cfg);
  std::string known;
  for (auto& n : allocator_names()) known += (known.empty() ? "" : ", ") + n;
  known += std::string(", ") + kPluginAllocatorName;
  throw std::invalid_argument("unknown allocator '" + cfg.name + "' (known: " + known + ")");
}

}  // namespace mrtb
