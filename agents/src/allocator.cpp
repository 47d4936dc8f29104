#include "mrtb/agents/allocator.hpp"

#include <stdexcept>

#include "mrtb/agents/nearest.hpp"
#if __has_include("mrtb/agents/acbba.hpp")
#include "mrtb/agents/acbba.hpp"
#define MRTB_HAS_ACBBA 1
#endif
#if __has_include("mrtb/agents/pi.hpp")
#include "mrtb/agents/pi.hpp"
#define MRTB_HAS_PI 1
#endif
#if __has_include("mrtb/agents/hipc.hpp")
#include "mrtb/agents/hipc.hpp"
#define MRTB_HAS_HIPC 1
#endif

namespace mrtb {

std::vector<std::string> allocator_names() {
  std::vector<std::string> names;
#ifdef MRTB_HAS_ACBBA
  names.push_back("acbba");
#endif
#ifdef MRTB_HAS_PI
  names.push_back("pi");
#endif
#ifdef MRTB_HAS_HIPC
  names.push_back("hipc");
#endif
  names.push_back("nearest");
  return names;
}

std::unique_ptr<Allocator> make_allocator(const AllocatorConfig& cfg) {
  if (cfg.bundle_length < 1)
    throw std::invalid_argument("bundle_length must be >= 1 (got " + std::to_string(cfg.bundle_length) + ")");
#ifdef MRTB_HAS_ACBBA
  if (cfg.name == "acbba") return std::make_unique<AcbbaAllocator>(cfg);
#endif
#ifdef MRTB_HAS_PI
  if (cfg.name == "pi") return std::make_unique<PiAllocator>(cfg);
#endif
#ifdef MRTB_HAS_HIPC
  if (cfg.name == "hipc") return std::make_unique<HipcAllocator>(cfg);
#endif
  if (cfg.name == "nearest") return std::make_unique<NearestAllocator>();
  std::string known;
  for (auto& n : allocator_names()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown allocator '" + cfg.name + "' (known: " + known + ")");
}

}  // namespace mrtb
