// Test plugin: the nearest valid task, crashing in `crash_in` (choose_goal | outbound | receive | none)
// at its `crash_at`-th such call (1-based) with `crash_how` (segv: a write to an unmapped address; abort;
// stack: unbounded recursion). With `crash_target_x` >= 0 it crashes only in scenarios whose first
// target has that x coordinate, so a campaign can hold crashing and healthy runs of the same plugin.
#include <set>
#include <stdexcept>

#include "../../support/crash.hpp"
#include "mrtb/plugin/allocator_plugin.hpp"

namespace {
using namespace mrtb::plugin;

Params resolve(const Params& given) {
  static const std::set<std::string> keys{"crash_in", "crash_at", "crash_how", "crash_target_x"};
  for (auto& [k, v] : given)
    if (!keys.count(k)) throw std::invalid_argument("params." + k + ": unknown");
  Params p{{"crash_in", param_string(given, "crash_in", "none")},
           {"crash_at", param_string(given, "crash_at", "1")},
           {"crash_how", param_string(given, "crash_how", "segv")},
           {"crash_target_x", param_string(given, "crash_target_x", "-1")}};
  static const std::set<std::string> in{"choose_goal", "outbound", "receive", "none"}, how{"segv", "abort", "stack"};
  if (!in.count(p["crash_in"])) throw std::invalid_argument("params.crash_in: bad value");
  if (!how.count(p["crash_how"])) throw std::invalid_argument("params.crash_how: bad value");
  (void)param_double(p, "crash_at", 1);
  (void)param_double(p, "crash_target_x", -1);
  return p;
}

class Crashing final : public Allocator {
 public:
  Crashing(const Params& p, int)
      : in_(p.at("crash_in")),
        how_(p.at("crash_how")),
        at_(long(param_double(p, "crash_at", 1))),
        target_x_(int(param_double(p, "crash_target_x", -1))) {}
  std::optional<Cell> choose_goal(Robot& r) override {
    tick("choose_goal", r);
    std::optional<Cell> best;
    for (Cell c : r.valid_tasks())
      if (!best || manhattan(r.pos(), c) < manhattan(r.pos(), *best)) best = c;
    return best;
  }
  void outbound(Robot& r) override {
    tick("outbound", r);
    r.publish(MRTB_CHANNEL_STATE, Writer().i32(r.rid()).bytes());
  }
  void receive(Robot& r, const Message&) override { tick("receive", r); }

 private:
  void tick(const std::string& where, Robot& r) {
    if (where != in_ || ++calls_ != at_) return;
    if (target_x_ >= 0 && (r.targets().empty() || r.targets().front().x != target_x_)) return;
    mrtb::test::crash(how_);
  }
  std::string in_, how_;
  long at_;
  int target_x_;
  long calls_ = 0;
};
}  // namespace

MRTB_ALLOCATOR_PLUGIN(Crashing, "CRASHING", "0.1", resolve)
