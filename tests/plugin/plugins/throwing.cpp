// Test plugin: the nearest valid task, throwing from `throw_in` (choose_goal | outbound | create | none) at
// its `throw_at`-th call (1-based) to test that a plugin's exception fails the trial with its reason;
// `oversize` publishes a message over the size bound in outbound (the host refuses it).
#include "mrtb/plugin/allocator_plugin.hpp"

#include <set>
#include <stdexcept>

namespace {
using namespace mrtb::plugin;

Params resolve(const Params& given) {
  for (auto& [k, v] : given)
    if (k != "throw_in" && k != "throw_at") throw std::invalid_argument("params." + k + ": unknown");
  Params p{{"throw_in", param_string(given, "throw_in", "none")}, {"throw_at", param_string(given, "throw_at", "1")}};
  static const std::set<std::string> where{"choose_goal", "outbound", "create", "oversize", "none"};
  if (!where.count(p["throw_in"])) throw std::invalid_argument("params.throw_in: bad value");
  (void)param_double(p, "throw_at", 1);
  return p;
}

class Throwing final : public Allocator {
 public:
  Throwing(const Params& p, int) : in_(p.at("throw_in")), at_(long(param_double(p, "throw_at", 1))) {
    if (in_ == "create") throw std::runtime_error("refusing to create (test)");
  }
  std::optional<Cell> choose_goal(Robot& r) override {
    tick("choose_goal");
    std::optional<Cell> best;
    for (Cell c : r.valid_tasks())
      if (!best || manhattan(r.pos(), c) < manhattan(r.pos(), *best)) best = c;
    return best;
  }
  void outbound(Robot& r) override {
    tick("outbound");
    if (in_ == "oversize") r.publish(MRTB_CHANNEL_ACBBA_ENTRY, std::vector<uint8_t>(MRTB_PLUGIN_MSG_MAX_BYTES + 1, 0));
  }

 private:
  void tick(const std::string& where) {
    if (where == in_ && ++calls_ == at_)
      throw std::runtime_error("test plugin throws in " + where + " at call " + std::to_string(at_));
  }
  std::string in_;
  long at_;
  long calls_ = 0;
};
}  // namespace

MRTB_ALLOCATOR_PLUGIN(Throwing, "THROWING", "0", resolve)
