#include "mrtb/robot/hipc.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>

namespace mrtb {

namespace {
constexpr int kNone = -1;
}

HipcAllocator::HipcAllocator(const AllocatorConfig& cfg)
    : B_(cfg.bundle_length), max_candidates_(cfg.max_candidate_cells), stall_(cfg.hipc_stall_recovery) {
  if (B_ < 1) throw std::invalid_argument("HIPC bundle_length must be >= 1");
}

void HipcAllocator::ensure(const RobotState& robot) {
  if (init_) return;
  init_ = true;
  rid_ = robot.rid;
  n_ = std::max(robot.robot_count, robot.rid + 1);
  grid_ = robot.grid;
  const size_t cells = size_t(grid_.cells());
  winner_.assign(cells, kNone);
  bid_.assign(cells, kNoBid);
  time_.assign(cells, kNoTime);
  pending_release_.assign(cells, 0);
  assigned_.assign(cells, 0);
  touched_flag_.assign(cells, 0);
  bad_count_.assign(size_t(n_), 0);
  predicted_first_.assign(size_t(n_), std::nullopt);
  seen_.assign(size_t(n_), Signature{});
  plan_.assign(size_t(n_), {});
  endpoint_.assign(size_t(n_), Cell{});
  in_team_.assign(size_t(n_), 0);
}

// ---------------------------------------------------------------- inspection

HipcAllocator::Entry HipcAllocator::entry(Cell c) const {
  Entry e;
  if (!init_ || !grid_.in_bounds(c)) return e;
  const size_t i = size_t(idx(c));
  if (winner_[i] != kNone) e.winner = winner_[i];
  e.bid = bid_[i];
  e.time = time_[i];
  return e;
}

int HipcAllocator::bad_count(int peer) const {
  if (!init_ || peer < 0 || peer >= n_) return 0;
  return bad_count_[size_t(peer)];
}

std::optional<Cell> HipcAllocator::predicted_first(int peer) const {
  if (!init_ || peer < 0 || peer >= n_) return std::nullopt;
  return predicted_first_[size_t(peer)];
}

std::vector<Cell> HipcAllocator::pending_releases() const {
  std::vector<Cell> out;
  if (!init_) return out;
  // grid index is x-major, so ascending index = ascending (x, y)
  for (int i = 0; i < grid_.cells(); ++i)
    if (pending_release_[size_t(i)]) out.push_back(grid_.cell(i));
  return out;
}

void HipcAllocator::set_bad_count(int peer, int n) {
  if (init_ && peer >= 0 && peer < n_) bad_count_[size_t(peer)] = n;
}

// ---------------------------------------------------------------- table helpers

void HipcAllocator::clear_entry(int i) {
  winner_[size_t(i)] = kNone;
  bid_[size_t(i)] = kNoBid;
  time_[size_t(i)] = kNoTime;
}

void HipcAllocator::add_release(Cell c) {
  auto& f = pending_release_[size_t(idx(c))];
  if (!f) {
    f = 1;
    ++pending_release_count_;
  }
}

// model.md §11: suffix release from the first invalid / not-won-by-me path cell.
void HipcAllocator::repair(const RobotState& robot) {
  for (size_t i = 0; i < path_.size(); ++i) {
    const Cell c = path_[i];
    if (!robot.valid_task(c) || !won_by_me(c)) {
      truncate_from(i);
      return;
    }
  }
}

void HipcAllocator::truncate_from(size_t i) {
  if (i >= path_.size()) return;
  for (size_t k = i; k < path_.size(); ++k) {
    const Cell c = path_[k];
    add_release(c);
    if (won_by_me(c)) clear_entry(idx(c));
  }
  path_.resize(i);
  pending_snapshot_ = true;
}

bool HipcAllocator::can_claim(Cell c, double bid) const {
  const size_t i = size_t(idx(c));
  const int w = winner_[i];
  if (w == kNone || w == rid_) return true;
  if (bid > bid_[i] + kEps) return true;
  if (std::abs(bid - bid_[i]) <= kEps) return id_less(rid_, w);
  return false;
}

void HipcAllocator::sync_goal(RobotState& robot) const {
  if (robot.current_goal && path_.empty()) robot.current_goal.reset();
}

// ---------------------------------------------------------------- choose_goal (model.md §11)

std::optional<Cell> HipcAllocator::choose_goal(RobotState& robot) {
  ensure(robot);
  // 1. clear every table entry that is invalid for me, then repair
  for (int i : touched_)
    if (winner_[size_t(i)] != kNone && !robot.valid_task(grid_.cell(i))) clear_entry(i);
  repair(robot);

  // 2. collision trigger (rising edge): release the whole path, not added to pending_releases
  const bool active = robot.collision_avoidance_active;
  const bool fired = active && !last_collision_active_;
  last_collision_active_ = active;
  if (fired && !path_.empty()) {
    for (Cell c : path_)
      if (won_by_me(c)) clear_entry(idx(c));
    path_.clear();
    pending_snapshot_ = true;
  }

  // 3. repair, 4. build
  repair(robot);
  build(robot);

  if (path_.empty()) return std::nullopt;
  return path_.front();
}

// model.md §11-9.6
void HipcAllocator::build(const RobotState& robot) {
  // candidates: valid task cells sorted by (-p, |c - pos|, cell), optionally truncated
  candidates_.clear();
  for (int y = 0; y < grid_.side; ++y)
    for (int x = 0; x < grid_.side; ++x)
      if (robot.valid_task({x, y})) candidates_.push_back({x, y});
  const Cell pos = robot.pos;
  std::sort(candidates_.begin(), candidates_.end(), [&](Cell a, Cell b) {
    const double pa = robot.target_p(a), pb = robot.target_p(b);
    if (pa != pb) return pa > pb;
    const int da = manhattan(a, pos), db = manhattan(b, pos);
    if (da != db) return da < db;
    return a < b;
  });
  if (max_candidates_ && *max_candidates_ > 0 && size_t(*max_candidates_) < candidates_.size())
    candidates_.resize(size_t(*max_candidates_));

  // team: me plus every known peer with bad_count < limit, at its reported cell
  const PeerMap& peers = robot.peers();
  int team_size = 0;
  for (int r = 0; r < n_; ++r) {
    in_team_[size_t(r)] = 0;
    plan_[size_t(r)].clear();
    if (r == rid_) {
      in_team_[size_t(r)] = 1;
      endpoint_[size_t(r)] = pos;
    } else if (size_t(r) < peers.size() && peers[size_t(r)] && bad_count_[size_t(r)] < kBadPredLimit) {
      in_team_[size_t(r)] = 1;
      endpoint_[size_t(r)] = *peers[size_t(r)];
    }
    team_size += in_team_[size_t(r)];
  }

  // greedy team allocation (model.md §11)
  // team_size * B in 64 bits (no signed overflow for a huge B): each step assigns a distinct candidate,
  // so at most candidates_.size() steps run whatever the bound, and the reservation is capped by it.
  const int64_t max_assign = std::max<int64_t>(1, int64_t(team_size) * int64_t(B_));
  std::vector<int> assigned_idx;
  assigned_idx.reserve(size_t(std::min<int64_t>(max_assign, int64_t(candidates_.size()))));
  for (int64_t step = 0; step < max_assign; ++step) {
    int best_r = kNone;
    Cell best_c{};
    double best_s = kNoBid;
    for (int r = 0; r < n_; ++r) {
      if (!in_team_[size_t(r)] || int(plan_[size_t(r)].size()) >= B_) continue;
      const Cell ref = endpoint_[size_t(r)];
      for (Cell c : candidates_) {
        const size_t ci = size_t(idx(c));
        if (assigned_[ci]) continue;
        const int w = winner_[ci];
        if (w != kNone && (w < 0 || w >= n_ || !in_team_[size_t(w)])) continue;  // outsider claim
        const double score = robot.target_p(c) * kRewardFactor - double(manhattan(c, ref));
        if (w != kNone && w != r && score < bid_[ci] - kEps) continue;  // stronger known bidder
        bool better;
        if (best_r == kNone)
          better = true;
        else if (score > best_s + kEps)
          better = true;
        else if (std::abs(score - best_s) <= kEps)
          better = (r != best_r) ? id_less(r, best_r) : (c < best_c);
        else
          better = false;
        if (better) {
          best_r = r;
          best_c = c;
          best_s = score;
        }
      }
    }
    if (best_r == kNone) break;
    plan_[size_t(best_r)].push_back(best_c);
    endpoint_[size_t(best_r)] = best_c;
    const int bi = idx(best_c);
    assigned_[size_t(bi)] = 1;
    assigned_idx.push_back(bi);
  }
  for (int bi : assigned_idx) assigned_[size_t(bi)] = 0;

  // predictions replace the previous ones completely
  for (int r = 0; r < n_; ++r) {
    if (r != rid_ && in_team_[size_t(r)] && !plan_[size_t(r)].empty())
      predicted_first_[size_t(r)] = plan_[size_t(r)].front();
    else
      predicted_first_[size_t(r)].reset();
  }

  std::vector<Cell>& mine = plan_[size_t(rid_)];
  if (int(mine.size()) > B_) mine.resize(size_t(B_));
  replace_if_changed(robot, mine);
}

void HipcAllocator::replace_if_changed(const RobotState& robot, const std::vector<Cell>& fresh) {
  if (fresh == path_) return;
  for (Cell c : path_)
    if (std::find(fresh.begin(), fresh.end(), c) == fresh.end()) add_release(c);
  for (Cell c : path_)
    if (won_by_me(c)) clear_entry(idx(c));
  path_.clear();

  Cell last = robot.pos;  // end of the claimed prefix
  for (Cell c : fresh) {
    if (!robot.valid_task(c)) continue;
    const double bid = robot.target_p(c) * kRewardFactor - std::max(0.0, double(manhattan(last, c)));
    if (!can_claim(c, bid)) continue;
    const size_t i = size_t(idx(c));
    touch(int(i));
    winner_[i] = rid_;
    bid_[i] = bid;
    time_[i] = double(++bid_counter_);
    path_.push_back(c);
    last = c;
  }
  pending_snapshot_ = true;
}

// ---------------------------------------------------------------- outbound (model.md §11)

void HipcAllocator::outbound(RobotState& robot, std::vector<Payload>& out) {
  ensure(robot);
  if (!pending_snapshot_) return;
  sig_scratch_.clear();
  for (Cell c : path_) sig_scratch_.push_back({c, bid_[size_t(idx(c))], time_[size_t(idx(c))]});
  if (last_sent_ && *last_sent_ == sig_scratch_ && pending_release_count_ == 0) {
    pending_snapshot_ = false;
    return;
  }
  if (path_.empty()) {
    for (int i = 0; i < grid_.cells(); ++i) {
      if (!pending_release_[size_t(i)]) continue;
      HipcEntry m;
      m.sender = rid_;
      m.cell = grid_.cell(i);
      m.winner = std::nullopt;
      m.bid = kNoBid;
      m.timestamp = double(++bid_counter_);
      m.order = -1;
      m.has_bundle = true;
      m.removed = true;
      out.emplace_back(std::move(m));
    }
  } else {
    for (size_t k = 0; k < path_.size(); ++k) {
      const Cell c = path_[k];
      if (!won_by_me(c)) continue;
      HipcEntry m;
      m.sender = rid_;
      m.cell = c;
      m.winner = rid_;
      m.bid = bid_[size_t(idx(c))];
      m.timestamp = time_[size_t(idx(c))];
      m.order = int(k);
      m.has_bundle = true;
      m.bundle_cells = path_;
      out.emplace_back(std::move(m));
    }
  }
  pending_snapshot_ = false;
  last_sent_ = sig_scratch_;
  if (pending_release_count_) {
    std::fill(pending_release_.begin(), pending_release_.end(), 0);
    pending_release_count_ = 0;
  }
}

// ---------------------------------------------------------------- receive (model.md §11)

void HipcAllocator::update_prediction_quality(int sender, const HipcEntry& m) {
  if (sender == rid_ || sender < 0 || sender >= n_) return;
  const bool list_nonempty = m.has_bundle && !m.bundle_cells.empty();
  Cell actual;
  if (list_nonempty)
    actual = m.bundle_cells.front();
  else if (m.order == 0)
    actual = m.cell;
  else
    return;

  Signature& seen = seen_[size_t(sender)];
  const bool same = seen.set && (list_nonempty ? (seen.cells_form && seen.cells == m.bundle_cells)
                                               : (!seen.cells_form && seen.cell == m.cell && seen.order == m.order));
  if (same) return;
  seen.set = true;
  seen.cells_form = list_nonempty;
  if (list_nonempty) {
    seen.cells = m.bundle_cells;
  } else {
    seen.cells.clear();
    seen.cell = m.cell;
    seen.order = m.order;
  }

  const auto& pred = predicted_first_[size_t(sender)];
  if (!pred) return;
  int& bad = bad_count_[size_t(sender)];
  if (manhattan(*pred, actual) <= kPredictionToleranceCells)
    bad = std::max(0, bad - 1);
  else
    bad += 1;
}

void HipcAllocator::receive(RobotState& robot, int sender, const Payload& payload) {
  ensure(robot);
  const HipcEntry* m = std::get_if<HipcEntry>(&payload);
  if (!m) return;
  update_prediction_quality(sender, *m);

  // merge: drop the sender's claims that are not in its bundle list
  if (m->has_bundle) {
    for (int i : touched_) {
      if (winner_[size_t(i)] != sender) continue;
      const Cell c = grid_.cell(i);
      if (std::find(m->bundle_cells.begin(), m->bundle_cells.end(), c) == m->bundle_cells.end()) clear_entry(i);
    }
  }
  const Cell c = m->cell;
  if (!grid_.in_bounds(c)) return;
  const size_t i = size_t(idx(c));
  if (!robot.valid_task(c)) {
    clear_entry(int(i));
    repair(robot);
    sync_goal(robot);
    return;
  }

  const int w_loc = winner_[i];
  const double b_loc = bid_[i];
  const double t_loc = time_[i];
  const int w_in = m->winner ? *m->winner : kNone;
  bool update = false;
  if (w_in != kNone && w_in == sender && w_loc == sender) {
    update = m->timestamp >= t_loc - kEps;
  } else if (m->bid > b_loc + kEps) {
    update = true;
  } else if (std::abs(m->bid - b_loc) <= kEps) {
    if (w_loc == kNone || (w_in != kNone && id_less(w_in, w_loc))) update = true;
  }
  if (update) {
    if (w_in != kNone) touch(int(i));
    winner_[i] = w_in;
    bid_[i] = m->bid;
    time_[i] = m->timestamp;
  }
  repair(robot);
  sync_goal(robot);
}

// ---------------------------------------------------------------- stall recovery (model.md §11)

void HipcAllocator::reset_plan_state() {
  std::fill(winner_.begin(), winner_.end(), kNone);
  std::fill(bid_.begin(), bid_.end(), kNoBid);
  std::fill(time_.begin(), time_.end(), kNoTime);
  for (int i : touched_) touched_flag_[size_t(i)] = 0;
  touched_.clear();
  path_.clear();
  bid_counter_ = 0;
  pending_snapshot_ = false;
  last_sent_.reset();
  for (auto& p : predicted_first_) p.reset();
  for (auto& p : plan_) p.clear();
  for (auto& s : seen_) s = Signature{};
  // bad counts, pending releases and last_collision_active survive
}

bool HipcAllocator::recover_stalled(RobotState& robot) {
  ensure(robot);
  if (stall_ == HipcStallRecovery::MarkPeers) {
    const PeerMap& peers = robot.peers();
    for (size_t p = 0; p < peers.size() && p < size_t(n_); ++p)
      if (int(p) != rid_ && peers[p]) bad_count_[p] = std::max(bad_count_[p], kBadPredLimit);
  }
  reset_plan_state();
  return true;
}

}  // namespace mrtb
