#include "mrtb/robot/acbba.hpp"

#include <algorithm>
#include <cmath>
#include <tuple>

namespace mrtb {

namespace {

inline std::optional<int> norm_winner(std::optional<int> w) {
  if (w && *w < 0) return std::nullopt;  // -1 and friends mean "none"
  return w;
}
inline bool bid_gt(double a, double b) { return a > b + kEps; }
inline bool bid_lt(double a, double b) { return a < b - kEps; }
inline bool bid_eq(double a, double b) { return std::fabs(a - b) <= kEps; }
inline bool t_gt(double a, double b) { return a > b + kEps; }
inline bool t_lt(double a, double b) { return a < b - kEps; }
inline bool t_eq(double a, double b) { return std::fabs(a - b) <= kEps; }
inline bool t_ge(double a, double b) { return a >= b - kEps; }
inline bool t_le(double a, double b) { return a <= b + kEps; }

}  // namespace

AcbbaAllocator::AcbbaAllocator(const AllocatorConfig& cfg)
    : B_(cfg.bundle_length), max_candidates_(cfg.max_candidate_cells) {}

void AcbbaAllocator::ensure(const RobotState& robot) {
  if (grid_.side == robot.grid.side && !winner_.empty()) return;
  grid_ = robot.grid;
  const size_t n = size_t(grid_.cells());
  winner_.assign(n, -1);
  bid_.assign(n, kNoBid);
  time_.assign(n, kNoTime);
  pend_.assign(n, AcbbaEntry{});
  has_pend_.assign(n, 0);
  in_list_.assign(n, 0);
  pend_list_.clear();
  last_sent_.assign(n, Sig{});
  bundle_mark_.assign(n, 0);
  path_.clear();
}

AcbbaAllocator::Entry AcbbaAllocator::entry(Cell c) const {
  Entry e;
  if (winner_.empty() || !grid_.in_bounds(c)) return e;
  const int i = idx(c);
  if (winner_[size_t(i)] >= 0) e.winner = winner_[size_t(i)];
  e.bid = bid_[size_t(i)];
  e.time = time_[size_t(i)];
  return e;
}

std::vector<Cell> AcbbaAllocator::pending_cells() const {
  std::vector<Cell> out;
  for (int i : pend_list_)
    if (has_pend_[size_t(i)]) out.push_back(grid_.cell(i));
  return out;
}

bool AcbbaAllocator::mine(const RobotState& robot, Cell c) const { return winner_[size_t(idx(c))] == robot.rid; }

bool AcbbaAllocator::in_path(Cell c) const { return std::find(path_.begin(), path_.end(), c) != path_.end(); }

// ---------------------------------------------------------------------------------------------
// Table writes and the outbound queue (model.md §9)

bool AcbbaAllocator::set_entry(RobotState& robot, Cell c, std::optional<int> w, double b, double t, bool queue) {
  ensure(robot);
  w = norm_winner(w);
  if (!w) {
    b = kNoBid;
    t = kNoTime;
  }
  const size_t i = size_t(idx(c));
  const int wi = w ? *w : -1;
  const bool changed = !(winner_[i] == wi && std::fabs(bid_[i] - b) <= kEps && std::fabs(time_[i] - t) <= kEps);
  winner_[i] = wi;
  bid_[i] = b;
  time_[i] = t;
  if (queue && changed) queue_delta(robot, c, w, b, t, false);
  return changed;
}

void AcbbaAllocator::queue_delta(const RobotState& robot, Cell c, std::optional<int> w, double b, double t,
                                 bool with_bundle) {
  w = norm_winner(w);
  if (!w) {
    b = kNoBid;
    t = kNoTime;
  }
  const size_t i = size_t(idx(c));
  const Sig& ls = last_sent_[i];
  if (ls.present && ls.winner == w && std::fabs(ls.bid - b) <= kEps && std::fabs(ls.time - t) <= kEps) {
    has_pend_[i] = 0;  // the same information was already sent: drop any queued entry
    return;
  }
  AcbbaEntry& p = pend_[i];
  p.sender = robot.rid;
  p.cell = c;
  p.winner = w;
  p.bid = b;
  p.timestamp = t;
  p.has_bundle = false;
  p.order = -1;
  p.bundle_cells.clear();
  if (with_bundle && w && *w == robot.rid) {
    auto it = std::find(path_.begin(), path_.end(), c);
    if (it != path_.end()) {
      p.has_bundle = true;
      p.order = int(it - path_.begin());
      p.bundle_cells.assign(path_.begin(), path_.end());
    }
  }
  has_pend_[i] = 1;
  if (!in_list_[i]) {
    in_list_[i] = 1;
    pend_list_.push_back(int(i));
  }
}

void AcbbaAllocator::outbound(RobotState& robot, std::vector<Payload>& out) {
  ensure(robot);
  if (pending_snapshot_) {
    for (Cell c : path_) {
      const size_t i = size_t(idx(c));
      if (winner_[i] != robot.rid) continue;
      queue_delta(robot, c, robot.rid, bid_[i], time_[i], true);
    }
    pending_snapshot_ = false;
  }
  if (pend_list_.empty()) return;
  // Order: path cells (path order), then the rest sorted by cell. Index order = (x, y) order.
  order_scratch_.clear();
  for (Cell c : path_) {
    const int i = idx(c);
    if (has_pend_[size_t(i)]) order_scratch_.push_back(i);
  }
  const size_t n_path = order_scratch_.size();
  for (int i : pend_list_) {
    if (!has_pend_[size_t(i)]) continue;
    if (std::find(order_scratch_.begin(), order_scratch_.begin() + long(n_path), i) !=
        order_scratch_.begin() + long(n_path))
      continue;
    order_scratch_.push_back(i);
  }
  std::sort(order_scratch_.begin() + long(n_path), order_scratch_.end());
  for (int i : order_scratch_) {
    const AcbbaEntry& p = pend_[size_t(i)];
    Sig& ls = last_sent_[size_t(i)];
    if (ls.present && ls.winner == p.winner && std::fabs(ls.bid - p.bid) <= kEps &&
        std::fabs(ls.time - p.timestamp) <= kEps)
      continue;
    out.emplace_back(p);
    ls.present = true;
    ls.winner = p.winner;
    ls.bid = p.bid;
    ls.time = p.timestamp;
  }
  for (int i : pend_list_) {
    has_pend_[size_t(i)] = 0;
    in_list_[size_t(i)] = 0;
  }
  pend_list_.clear();
}

// ---------------------------------------------------------------------------------------------
// Repair (model.md §9)

void AcbbaAllocator::truncate_from(RobotState& robot, size_t i) {
  if (i >= path_.size()) return;
  for (size_t k = i; k < path_.size(); ++k) {
    Cell c = path_[k];
    if (mine(robot, c)) set_entry(robot, c, std::nullopt, kNoBid, kNoTime, true);
  }
  path_.resize(i);
  pending_snapshot_ = true;
}

void AcbbaAllocator::repair(RobotState& robot) {
  for (size_t k = 0; k < path_.size(); ++k) {
    Cell c = path_[k];
    if (!robot.valid_task(c) || !mine(robot, c)) {
      truncate_from(robot, k);
      return;
    }
  }
}

void AcbbaAllocator::clear_invalid(RobotState& robot) {
  const int n = grid_.cells();
  for (int i = 0; i < n; ++i) {
    if (winner_[size_t(i)] < 0) continue;  // a none entry cannot change
    Cell c = grid_.cell(i);
    if (!robot.valid_task(c)) set_entry(robot, c, std::nullopt, kNoBid, kNoTime, true);
  }
  repair(robot);
}

void AcbbaAllocator::sync_goal(RobotState& robot) const {
  if (robot.current_goal && path_.empty()) robot.current_goal.reset();
}

// ---------------------------------------------------------------------------------------------
// choose_goal and the bundle build (model.md §9, 7.4, 7.5)

void AcbbaAllocator::candidates(const RobotState& robot, std::vector<Cell>& out) const {
  out.clear();
  for (int y = 0; y < grid_.side; ++y)
    for (int x = 0; x < grid_.side; ++x)
      if (robot.valid_task({x, y})) out.push_back({x, y});
  if (max_candidates_ && *max_candidates_ < int(out.size())) {
    const Cell o = robot.pos;
    std::sort(out.begin(), out.end(), [&](Cell a, Cell b) {
      const double pa = robot.target_p(a), pb = robot.target_p(b);
      return std::make_tuple(-pa, manhattan(a, o), a.x, a.y) < std::make_tuple(-pb, manhattan(b, o), b.x, b.y);
    });
    out.resize(size_t(std::max(0, *max_candidates_)));
  }
}

void AcbbaAllocator::build(RobotState& robot) {
  candidates(robot, cand_);
  bool changed = false;
  while (int(path_.size()) < B_) {
    bool have = false;
    Cell best_c{};
    size_t best_k = 0;
    double best_bid = kNoBid;
    for (Cell c : cand_) {
      if (in_path(c)) continue;
      if (!robot.valid_task(c)) continue;
      // best insertion: first k with the maximal bid
      const double reward = robot.target_p(c) * kRewardFactor;
      size_t ins_k = 0;
      double ins_bid = kNoBid;
      for (size_t k = 0; k <= path_.size(); ++k) {
        const Cell prev = k == 0 ? robot.pos : path_[k - 1];
        int delta = manhattan(prev, c);
        if (k < path_.size()) delta += manhattan(c, path_[k]) - manhattan(prev, path_[k]);
        const double marginal = std::max(0.0, double(delta));
        const double b = reward - marginal;
        if (b > ins_bid + kEps) {
          ins_k = k;
          ins_bid = b;
        }
      }
      // can_claim
      const size_t i = size_t(idx(c));
      const int w = winner_[i];
      bool claim = w < 0 || w == robot.rid || ins_bid > bid_[i] + kEps ||
                   (std::fabs(ins_bid - bid_[i]) <= kEps && id_less(robot.rid, w));
      if (!claim) continue;
      bool better = !have || ins_bid > best_bid + kEps ||
                    (std::fabs(ins_bid - best_bid) <= kEps && (c != best_c ? c < best_c : ins_k < best_k));
      if (better) {
        have = true;
        best_c = c;
        best_k = ins_k;
        best_bid = ins_bid;
      }
    }
    if (!have) break;
    path_.insert(path_.begin() + long(best_k), best_c);
    const double t = double(++bid_counter_);
    set_entry(robot, best_c, robot.rid, best_bid, t, true);
    changed = true;
  }
  if (changed) pending_snapshot_ = true;
}

std::optional<Cell> AcbbaAllocator::choose_goal(RobotState& robot) {
  ensure(robot);
  clear_invalid(robot);
  const bool active = robot.collision_avoidance_active;
  const bool prev = last_collision_active_;
  last_collision_active_ = active;
  if (active && !prev && !path_.empty()) truncate_from(robot, 0);
  repair(robot);
  build(robot);
  if (path_.empty()) return std::nullopt;
  return path_.front();
}

bool AcbbaAllocator::recover_stalled(RobotState& robot) {
  ensure(robot);
  std::fill(winner_.begin(), winner_.end(), -1);
  std::fill(bid_.begin(), bid_.end(), kNoBid);
  std::fill(time_.begin(), time_.end(), kNoTime);
  path_.clear();
  bid_counter_ = 0;
  pending_snapshot_ = false;
  for (int i : pend_list_) {
    has_pend_[size_t(i)] = 0;
    in_list_[size_t(i)] = 0;
  }
  pend_list_.clear();
  std::fill(last_sent_.begin(), last_sent_.end(), Sig{});
  // last_collision_active_ is deliberately kept (model.md §9).
  return true;
}

// ---------------------------------------------------------------------------------------------
// Receive (model.md §9, 7.8)

bool AcbbaAllocator::act_update_rb(RobotState& robot, Cell c, std::optional<int> w, double b, double t) {
  const bool changed = set_entry(robot, c, w, b, t, false);
  queue_delta(robot, c, w, b, t, false);
  return changed;
}

bool AcbbaAllocator::act_update(RobotState& robot, Cell c, std::optional<int> w, double b, double t) {
  return set_entry(robot, c, w, b, t, false);
}

bool AcbbaAllocator::act_leave_rb(RobotState& robot, Cell c) {
  const size_t i = size_t(idx(c));
  const std::optional<int> w = winner_[i] >= 0 ? std::optional<int>(winner_[i]) : std::nullopt;
  const bool with_bundle = w && *w == robot.rid && in_path(c);
  queue_delta(robot, c, w, bid_[i], time_[i], with_bundle);
  return false;
}

bool AcbbaAllocator::act_reset_rb(RobotState& robot, Cell c, std::optional<int> w, double b, double t) {
  const bool changed = set_entry(robot, c, std::nullopt, kNoBid, kNoTime, false);
  queue_delta(robot, c, w, b, t, false);
  return changed;
}

bool AcbbaAllocator::act_update_time_rb(RobotState& robot, Cell c) {
  const size_t i = size_t(idx(c));
  if (winner_[i] != robot.rid) return act_leave_rb(robot, c);
  const double t = double(++bid_counter_);
  const double prev_t = time_[i];
  time_[i] = t;
  queue_delta(robot, c, robot.rid, bid_[i], t, true);
  return std::fabs(prev_t - t) > kEps;
}

bool AcbbaAllocator::decide(RobotState& robot, Cell c, int s, std::optional<int> w_in, double b_in, double t_in) {
  const size_t i = size_t(idx(c));
  const int wl = winner_[i];  // -1 = none
  const double bl = bid_[i];
  const double tl = time_[i];
  const int r = robot.rid;

  // Rows shared by two winners: A1 = C1 (the incoming winner against my own claim) and A4 = C5
  // (the incoming winner against a third party's claim).
  auto against_my_claim = [&]() {
    if (bid_gt(b_in, bl) || (bid_eq(b_in, bl) && id_less(*w_in, wl))) return act_update_rb(robot, c, w_in, b_in, t_in);
    if (bid_lt(b_in, bl)) return act_update_time_rb(robot, c);
    return act_leave_rb(robot, c);
  };
  auto against_third_party = [&]() {
    if (bid_gt(b_in, bl) && t_ge(t_in, tl)) return act_update_rb(robot, c, w_in, b_in, t_in);
    if (bid_lt(b_in, bl) && t_le(t_in, tl)) return act_leave_rb(robot, c);
    if (bid_eq(b_in, bl)) return act_leave_rb(robot, c);
    if (bid_lt(b_in, bl) && t_gt(t_in, tl)) return act_reset_rb(robot, c, w_in, b_in, t_in);
    if (bid_gt(b_in, bl) && t_lt(t_in, tl)) return act_reset_rb(robot, c, w_in, b_in, t_in);
    return act_leave_rb(robot, c);
  };

  if (w_in && *w_in == s) {
    if (wl == r) return against_my_claim();  // A1
    if (wl == s) {                           // A2
      if (t_gt(t_in, tl)) return act_update(robot, c, w_in, b_in, t_in);
      return false;
    }
    if (wl < 0) return act_update_rb(robot, c, w_in, b_in, t_in);  // A3
    return against_third_party();                                  // A4: local winner m
  }

  if (w_in && *w_in == r) {
    if (wl == r) {  // B1
      if (t_eq(t_in, tl)) return false;
      return act_leave_rb(robot, c);
    }
    if (wl == s) return act_reset_rb(robot, c, w_in, b_in, t_in);  // B2
    return act_leave_rb(robot, c);                                 // B3
  }

  if (w_in) {
    const int m = *w_in;
    if (wl == r) return against_my_claim();  // C1
    if (wl == s) {                           // C2
      if (t_ge(t_in, tl)) return act_update_rb(robot, c, w_in, b_in, t_in);
      if (t_lt(t_in, tl)) return act_reset_rb(robot, c, w_in, b_in, t_in);
      return act_leave_rb(robot, c);
    }
    if (wl == m) {  // C3
      if (t_gt(t_in, tl)) return act_update(robot, c, w_in, b_in, t_in);
      return false;
    }
    if (wl < 0) return act_update_rb(robot, c, w_in, b_in, t_in);  // C4
    return against_third_party();                                  // C5: local winner n
  }

  // D: received winner none
  if (wl == r) return act_leave_rb(robot, c);                            // D1
  if (wl == s) return act_update_rb(robot, c, w_in, b_in, t_in);         // D2
  if (wl < 0) return false;                                              // D3
  if (t_gt(t_in, tl)) return act_update_rb(robot, c, w_in, b_in, t_in);  // D4
  return act_leave_rb(robot, c);
}

void AcbbaAllocator::receive(RobotState& robot, int /*envelope sender*/, const Payload& payload) {
  const AcbbaEntry* e = std::get_if<AcbbaEntry>(&payload);
  if (!e) return;
  const int s = e->sender;
  if (s < 0 || s == robot.rid) return;
  ensure(robot);
  const std::optional<int> w_in = norm_winner(e->winner);
  const Cell c = e->cell;

  // 1. Stale claims of the sender that are not in its announced bundle.
  if (e->has_bundle && w_in && *w_in == s) {
    for (Cell b : e->bundle_cells)
      if (grid_.in_bounds(b)) bundle_mark_[size_t(idx(b))] = 1;
    bool stale_changed = false;
    const int n = grid_.cells();
    for (int i = 0; i < n; ++i) {
      if (winner_[size_t(i)] != s || bundle_mark_[size_t(i)]) continue;
      stale_changed = set_entry(robot, grid_.cell(i), std::nullopt, kNoBid, kNoTime, true) || stale_changed;
    }
    for (Cell b : e->bundle_cells)
      if (grid_.in_bounds(b)) bundle_mark_[size_t(idx(b))] = 0;
    if (stale_changed) {
      repair(robot);
      sync_goal(robot);
    }
  }
  // 2.
  if (!grid_.in_bounds(c)) return;
  // 3.
  if (!robot.valid_task(c)) {
    if (set_entry(robot, c, std::nullopt, kNoBid, kNoTime, true)) repair(robot);
    sync_goal(robot);
    return;
  }
  // 4.
  // The raw received bid/time feed the comparisons (the reference does not normalise them here).
  if (decide(robot, c, s, w_in, e->bid, e->timestamp)) repair(robot);
  sync_goal(robot);
}

}  // namespace mrtb
