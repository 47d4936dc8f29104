// GREEDY: a greedy marginal-cost allocator with claims, as an mrtb allocator plugin.
//
// Each robot goes to the valid task nearest to it (Manhattan distance) that no peer has claimed more
// cheaply, and announces its choice as a claim (cell, cost, time). A robot that hears a cheaper claim
// (or an equally cheap one from a lower robot id) on its own goal drops the goal and chooses again.
// Claims older than claim_timeout_s of virtual time are forgotten. Deterministic: it reads only the
// view, the bytes it receives and, with tie_break: random, the stream the host hands it.
//
// params:
//   claim_timeout_s  > 0, default 60     how long a peer's claim counts (virtual seconds)
//   tie_break        lower_cell | random  between equally near tasks: the first in y-major order, or a
//                                         uniform pick from the robot's plugin stream
//   protect_claims   false | true         claims travel as acbba_entry (lossy under the channel) or
//                                         as collision_intent (protected by default)
#include <mrtb/plugin/allocator_plugin.hpp>

#include <algorithm>
#include <optional>
#include <set>
#include <stdexcept>
#include <vector>

namespace {

using namespace mrtb::plugin;

Params resolve(const Params& given) {
  static const std::set<std::string> known{"claim_timeout_s", "tie_break", "protect_claims"};
  for (auto& [k, v] : given)
    if (!known.count(k))
      throw std::invalid_argument("params." + k + ": unknown (known: claim_timeout_s, tie_break, protect_claims)");
  Params out;
  const double t = param_double(given, "claim_timeout_s", 60.0);
  if (!(t > 0)) throw std::invalid_argument("params.claim_timeout_s: must be > 0");
  out["claim_timeout_s"] = given.count("claim_timeout_s") ? given.at("claim_timeout_s") : "60";
  const std::string tb = param_string(given, "tie_break", "lower_cell");
  if (tb != "lower_cell" && tb != "random")
    throw std::invalid_argument("params.tie_break: must be lower_cell or random (got '" + tb + "')");
  out["tie_break"] = tb;
  const std::string pc = param_string(given, "protect_claims", "false");
  if (pc != "true" && pc != "false")
    throw std::invalid_argument("params.protect_claims: must be true or false (got '" + pc + "')");
  out["protect_claims"] = pc;
  return out;
}

struct Claim {
  Cell cell;
  double cost = 0;
  double time = 0;
};

class GreedyClaim final : public Allocator {
 public:
  GreedyClaim(const Params& p, int /*bundle_length: unused, one task at a time*/)
      : timeout_(param_double(p, "claim_timeout_s", 60.0)),
        random_tie_(param_string(p, "tie_break", "lower_cell") == "random"),
        category_(param_string(p, "protect_claims", "false") == "true" ? MRTB_CHANNEL_COLLISION_INTENT
                                                                       : MRTB_CHANNEL_ACBBA_ENTRY) {}

  std::optional<Cell> choose_goal(Robot& r) override {
    if (peers_.empty()) peers_.resize(size_t(r.robot_count()));
    std::vector<Cell> best;
    int best_cost = 0;
    for (Cell c : r.valid_tasks()) {  // y-major
      const int cost = manhattan(r.pos(), c);
      if (beaten(r, c, cost)) continue;
      if (best.empty() || cost < best_cost) {
        best.assign(1, c);
        best_cost = cost;
      } else if (cost == best_cost) {
        best.push_back(c);
      }
    }
    if (best.empty()) {
      mine_.reset();
      return std::nullopt;
    }
    size_t pick = 0;
    if (random_tie_ && best.size() > 1) pick = std::min(best.size() - 1, size_t(r.random() * double(best.size())));
    mine_ = Claim{best[pick], double(best_cost), r.now()};
    announce_ = true;
    return best[pick];
  }

  void outbound(Robot& r) override {
    if (!announce_ || !mine_) return;
    announce_ = false;
    Writer w;
    w.u8(1).i32(mine_->cell.x).i32(mine_->cell.y).f64(mine_->cost).f64(mine_->time);
    r.publish(category_, w.bytes());
  }

  void receive(Robot& r, const Message& m) override {
    if (peers_.empty()) peers_.resize(size_t(r.robot_count()));
    Reader rd(m.data, m.size);
    if (rd.u8() != 1) throw std::runtime_error("unknown GREEDY message kind");
    Claim c;
    c.cell.x = rd.i32();
    c.cell.y = rd.i32();
    c.cost = rd.f64();
    c.time = rd.f64();
    if (!rd.done()) throw std::runtime_error("GREEDY claim with trailing bytes");
    if (m.sender < 0 || size_t(m.sender) >= peers_.size()) return;
    peers_[size_t(m.sender)] = c;
    auto goal = r.current_goal();
    if (goal && mine_ && *goal == c.cell && better(c.cost, m.sender, mine_->cost, r.rid())) {
      r.clear_current_goal();
      mine_.reset();
    }
  }

  bool recover_stalled(Robot&) override {
    bool any = false;
    for (auto& p : peers_) any = any || p.has_value(), p.reset();
    return any;
  }

 private:
  static bool better(double cost_a, int id_a, double cost_b, int id_b) {
    return cost_a < cost_b || (cost_a == cost_b && id_a < id_b);
  }
  bool beaten(const Robot& r, Cell c, int cost) const {
    for (size_t j = 0; j < peers_.size(); ++j) {
      const auto& p = peers_[j];
      if (p && p->cell == c && r.now() - p->time <= timeout_ && better(p->cost, int(j), double(cost), r.rid()))
        return true;
    }
    return false;
  }

  double timeout_;
  bool random_tie_;
  uint32_t category_;
  std::vector<std::optional<Claim>> peers_;
  std::optional<Claim> mine_;
  bool announce_ = false;
};

}  // namespace

MRTB_ALLOCATOR_PLUGIN(GreedyClaim, "GREEDY", "1.0.0", resolve)
