// Test plugin: the nearest valid task, ties kept by `<` (the first in y-major order) or, built with
// MRTB_TEST_VARIANT_LE, by `<=` (the last). The two builds differ in that one comparison, have the same
// name and version, and give different results in some trials: two builds a campaign must not mix.
#include "mrtb/plugin/allocator_plugin.hpp"

namespace {
using namespace mrtb::plugin;

Params resolve(const Params& given) {
  if (!given.empty()) throw std::invalid_argument("params." + given.begin()->first + ": unknown");
  return {};
}

class Variant final : public Allocator {
 public:
  Variant(const Params&, int) {}
  std::optional<Cell> choose_goal(Robot& r) override {
    std::optional<Cell> best;
    for (Cell c : r.valid_tasks()) {
#ifdef MRTB_TEST_VARIANT_LE
      if (!best || manhattan(r.pos(), c) <= manhattan(r.pos(), *best)) best = c;
#else
      if (!best || manhattan(r.pos(), c) < manhattan(r.pos(), *best)) best = c;
#endif
    }
    return best;
  }
};
}  // namespace

MRTB_ALLOCATOR_PLUGIN(Variant, "VARIANT", "1.0", resolve)
