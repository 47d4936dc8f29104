#include "mrtb/robot/pi.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace mrtb {

namespace {

// max(0, min(v, INF)), with a non-finite value replaced by the fallback first.
inline double finite_nonneg(double v, double fallback) {
  if (!std::isfinite(v)) v = fallback;
  if (!std::isfinite(v)) v = kInf;
  return std::max(0.0, std::min(v, kInf));
}

// Owner equality with "none" semantics (none equals only none).
inline bool same_owner(int a, int b) { return a == b; }  // -1 encodes none on both sides

}  // namespace

PiAllocator::PiAllocator(const AllocatorConfig& cfg) : cfg_(cfg), B_(cfg.bundle_length) {
  if (B_ < 1) throw std::invalid_argument("PI: bundle_length must be >= 1");
  if (cfg_.max_candidate_cells && *cfg_.max_candidate_cells <= 0)
    throw std::invalid_argument("PI: max_candidate_cells must be positive");
}

void PiAllocator::ensure(const RobotState& robot) {
  const int n = robot.grid.cells();
  if (n == cells_) return;
  cells_ = n;
  owner_.assign(size_t(n), -1);
  sig_.assign(size_t(n), kInf);
  time_.assign(size_t(n), kNoTime);
}

bool PiAllocator::in_path(Cell c) const {
  for (const Cell& p : path_)
    if (p == c) return true;
  return false;
}

void PiAllocator::clear_entry(int i) {
  owner_[size_t(i)] = -1;
  sig_[size_t(i)] = kInf;
  time_[size_t(i)] = kNoTime;
}

std::optional<int> PiAllocator::owner(const RobotState& robot, Cell c) const {
  if (cells_ != robot.grid.cells() || !robot.grid.in_bounds(c)) return std::nullopt;
  int o = owner_[size_t(idx(robot, c))];
  if (o < 0) return std::nullopt;
  return o;
}

double PiAllocator::sig(const RobotState& robot, Cell c) const {
  if (cells_ != robot.grid.cells() || !robot.grid.in_bounds(c)) return kInf;
  return sig_[size_t(idx(robot, c))];
}

double PiAllocator::time(const RobotState& robot, Cell c) const {
  if (cells_ != robot.grid.cells() || !robot.grid.in_bounds(c)) return kNoTime;
  return time_[size_t(idx(robot, c))];
}

void PiAllocator::set_entry(const RobotState& robot, Cell c, std::optional<int> o, double s, double t) {
  ensure(robot);
  const int i = idx(robot, c);
  owner_[size_t(i)] = o ? *o : -1;
  sig_[size_t(i)] = s;
  time_[size_t(i)] = t;
}

// ---------------------------------------------------------------------------------------------
// Cost measures (model.md §10)

void PiAllocator::refresh_normalizer(const RobotState& robot) {
  double max_p = 0.0;
  for (int y = 0; y < robot.grid.side; ++y)
    for (int x = 0; x < robot.grid.side; ++x) {
      double p = robot.target_p({x, y});
      if (std::isfinite(p) && p > max_p) max_p = p;
    }
  if (max_p <= kEps || !std::isfinite(max_p)) max_p = 1.0;
  normalizer_ = max_p;
}

double PiAllocator::p_hat(const RobotState& robot, Cell c) const {
  double norm = normalizer_;
  if (norm <= kEps || !std::isfinite(norm)) norm = 1.0;
  double p = robot.target_p(c);
  if (!std::isfinite(p) || p <= 0.0) return 0.0;
  return std::max(0.0, std::min(1.0, p / norm));
}

double PiAllocator::leg_cost(const RobotState& robot, Cell a, Cell b) const {
  const double d = double(manhattan(a, b));
  if (d <= 0.0) return 0.0;
  double denom = 1.0 + kProbGain * p_hat(robot, b);
  if (denom <= 0.0 || !std::isfinite(denom)) denom = 1.0;
  return finite_nonneg(d / denom, kInf);
}

double PiAllocator::route_cost(const RobotState& robot, const Cell* cells, int n) const {
  if (n <= 0) return 0.0;
  Cell cur = robot.pos;
  double total = 0.0;
  for (int i = 0; i < n; ++i) {
    total += leg_cost(robot, cur, cells[i]);
    total += kServiceCost;
    cur = cells[i];
  }
  return finite_nonneg(total, kInf);
}

double PiAllocator::significance(const RobotState& robot, const std::vector<Cell>& path, int i) const {
  const int n = int(path.size());
  Cell buf[64];
  std::vector<Cell> heap;
  Cell* w = buf;
  if (n > 64) {
    heap.resize(size_t(n));
    w = heap.data();
  }
  int m = 0;
  for (int j = 0; j < n; ++j)
    if (j != i) w[m++] = path[size_t(j)];
  const double full = route_cost(robot, path.data(), n);
  const double without = route_cost(robot, w, m);
  return finite_nonneg(full - without, 0.0);
}

std::pair<int, double> PiAllocator::best_insertion(const RobotState& robot, const std::vector<Cell>& path,
                                                   Cell c) const {
  for (const Cell& p : path)
    if (p == c) return {-1, kInf};
  const int n = int(path.size());
  Cell buf[65];
  std::vector<Cell> heap;
  Cell* w = buf;
  if (n + 1 > 65) {
    heap.resize(size_t(n + 1));
    w = heap.data();
  }
  const double base = route_cost(robot, path.data(), n);
  int best_k = -1;
  double best = kInf;
  for (int k = 0; k <= n; ++k) {
    int m = 0;
    for (int j = 0; j < k; ++j) w[m++] = path[size_t(j)];
    w[m++] = c;
    for (int j = k; j < n; ++j) w[m++] = path[size_t(j)];
    const double delta = finite_nonneg(route_cost(robot, w, m) - base, kInf);
    if (delta < best - kEps) {
      best = delta;
      best_k = k;
    }
  }
  return {best_k, best};
}

// ---------------------------------------------------------------------------------------------
// Table maintenance

void PiAllocator::refresh_own_entries(RobotState& robot) {
  const int n = int(path_.size());
  if (n == 0) return;
  Cell buf[64];
  std::vector<Cell> heap;
  Cell* w = buf;
  if (n > 64) {
    heap.resize(size_t(n));
    w = heap.data();
  }
  const double full = route_cost(robot, path_.data(), n);
  for (int i = 0; i < n; ++i) {
    int m = 0;
    for (int j = 0; j < n; ++j)
      if (j != i) w[m++] = path_[size_t(j)];
    const double s = finite_nonneg(full - route_cost(robot, w, m), 0.0);
    const size_t k = size_t(idx(robot, path_[size_t(i)]));
    const int old_owner = owner_[k];
    const double old_sig = sig_[k];
    owner_[k] = robot.rid;
    sig_[k] = s;
    if (!same_owner(old_owner, robot.rid) || std::abs(old_sig - s) > kEps)
      time_[k] = next_time();
    else if (time_[k] == kNoTime)
      time_[k] = next_time();
  }
}

void PiAllocator::repair(RobotState& robot) {
  if (path_.empty()) return;
  scratch_.clear();  // removed cells
  size_t keep = 0;
  for (size_t i = 0; i < path_.size(); ++i) {
    const Cell c = path_[i];
    if (!robot.valid_task(c) || owner_[size_t(idx(robot, c))] != robot.rid) {
      scratch_.push_back(c);
      continue;
    }
    path_[keep++] = c;
  }
  if (scratch_.empty()) return;
  path_.resize(keep);
  for (const Cell& c : scratch_) {
    const int i = idx(robot, c);
    if (owner_[size_t(i)] == robot.rid) clear_entry(i);
  }
  refresh_own_entries(robot);
  pending_ = true;
}

void PiAllocator::clear_invalid_cells(RobotState& robot) {
  bool changed = false;
  for (int i = 0; i < cells_; ++i) {
    if (owner_[size_t(i)] < 0 && sig_[size_t(i)] == kInf && time_[size_t(i)] == kNoTime) continue;
    if (!robot.valid_task(robot.grid.cell(i))) {
      if (owner_[size_t(i)] >= 0) changed = true;
      clear_entry(i);
    }
  }
  repair(robot);
  if (changed) pending_ = true;
}

void PiAllocator::release_own_path(RobotState& robot) {
  if (path_.empty()) return;
  for (const Cell& c : path_) {
    const int i = idx(robot, c);
    if (owner_[size_t(i)] == robot.rid) clear_entry(i);
  }
  path_.clear();
  pending_ = true;
}

void PiAllocator::clear_sender_not_in(RobotState& robot, int sender, const std::vector<Cell>& keep) {
  for (int i = 0; i < cells_; ++i) {
    if (owner_[size_t(i)] != sender) continue;
    const Cell c = robot.grid.cell(i);
    bool kept = false;
    for (const Cell& k : keep)
      if (k == c) {
        kept = true;
        break;
      }
    if (!kept) clear_entry(i);
  }
}

void PiAllocator::sync_goal(RobotState& robot) {
  if (robot.current_goal && path_.empty()) robot.current_goal.reset();
}

// ---------------------------------------------------------------------------------------------
// Build (model.md §10)

void PiAllocator::collect_candidates(const RobotState& robot) {
  cand_.clear();
  for (int y = 0; y < robot.grid.side; ++y)
    for (int x = 0; x < robot.grid.side; ++x)
      if (robot.valid_task({x, y})) cand_.push_back({x, y});
  if (cfg_.max_candidate_cells && size_t(*cfg_.max_candidate_cells) < cand_.size()) {
    const Cell origin = robot.pos;
    auto key = [&](Cell c) {
      double p = robot.target_p(c);
      if (!std::isfinite(p)) p = 0.0;
      p = std::max(0.0, p);
      return std::make_tuple(-p, manhattan(c, origin), c.x, c.y);
    };
    std::sort(cand_.begin(), cand_.end(), [&](Cell a, Cell b) { return key(a) < key(b); });
    cand_.resize(size_t(*cfg_.max_candidate_cells));
  }
}

void PiAllocator::build(RobotState& robot) {
  // 1. drop my entries that are not in my path
  bool cleared = false;
  for (int i = 0; i < cells_; ++i) {
    if (owner_[size_t(i)] == robot.rid && !in_path(robot.grid.cell(i))) {
      clear_entry(i);
      cleared = true;
    }
  }
  if (cleared) pending_ = true;

  collect_candidates(robot);  // validity and the robot position do not change during the build
  bool changed = false;
  while (int(path_.size()) < B_) {
    bool have = false;
    Cell b_cell{};
    int b_k = 0;
    double b_mc = 0.0, b_imp = 0.0;
    for (const Cell c : cand_) {
      if (in_path(c)) continue;
      auto [k, mc] = best_insertion(robot, path_, c);
      if (k < 0) continue;
      const size_t i = size_t(idx(robot, c));
      const int o = owner_[i];
      const double S = sig_[i];
      bool includable;
      if (o < 0 || o == robot.rid)
        includable = true;
      else if (mc < S - kEps)
        includable = true;
      else if (std::abs(mc - S) <= kEps)
        includable = id_less(robot.rid, o);
      else
        includable = false;
      if (!includable) continue;
      const double Sn = finite_nonneg(S, kInf);
      const double mcn = finite_nonneg(mc, kInf);
      const double imp = Sn >= kInf / 2 ? kInf : Sn - mcn;

      bool better;
      if (!have) {
        better = true;
      } else {
        const bool ci = imp >= kInf / 2, bi = b_imp >= kInf / 2;
        if (ci != bi) {
          better = ci;
        } else if (!ci && imp > b_imp + kEps) {
          better = true;
        } else if (!ci && imp < b_imp - kEps) {
          better = false;
        } else if (mc < b_mc - kEps) {
          better = true;
        } else if (mc > b_mc + kEps) {
          better = false;
        } else {
          const double p = robot.target_p(c), bp = robot.target_p(b_cell);
          if (p > bp + kEps)
            better = true;
          else if (p < bp - kEps)
            better = false;
          else if (k != b_k)
            better = k < b_k;
          else
            better = c < b_cell;
        }
      }
      if (better) {
        have = true;
        b_cell = c;
        b_k = k;
        b_mc = mc;
        b_imp = imp;
      }
    }
    if (!have) break;
    const int at = std::max(0, std::min(b_k, int(path_.size())));
    path_.insert(path_.begin() + at, b_cell);
    refresh_own_entries(robot);
    pending_ = true;
    changed = true;
  }
  if (changed) pending_ = true;
}

// ---------------------------------------------------------------------------------------------
// Hooks

std::optional<Cell> PiAllocator::choose_goal(RobotState& robot) {
  ensure(robot);
  refresh_normalizer(robot);
  clear_invalid_cells(robot);

  const bool active = robot.collision_avoidance_active;
  const bool prev = last_collision_active_;
  last_collision_active_ = active;
  if (active && !prev) release_own_path(robot);

  repair(robot);
  build(robot);
  if (path_.empty()) return std::nullopt;
  return path_.front();
}

void PiAllocator::outbound(RobotState& robot, std::vector<Payload>& out) {
  ensure(robot);
  if (!pending_) return;
  sig_scratch_.clear();
  for (const Cell& c : path_) {
    const size_t i = size_t(idx(robot, c));
    sig_scratch_.emplace_back(c, sig_[i], time_[i]);
  }
  if (last_sent_ && *last_sent_ == sig_scratch_) {
    pending_ = false;
    return;
  }
  if (path_.empty()) {
    PiClearPath m;
    m.sender = robot.rid;
    m.timestamp = next_time();
    out.emplace_back(m);
  } else {
    for (size_t order = 0; order < path_.size(); ++order) {
      const Cell c = path_[order];
      const size_t i = size_t(idx(robot, c));
      if (owner_[i] != robot.rid) continue;
      PiEntry e;
      e.sender = robot.rid;
      e.cell = c;
      e.owner = robot.rid;
      e.significance = sig_[i];
      e.timestamp = time_[i];
      e.order = int(order);
      e.has_path = true;
      e.path_cells = path_;
      out.emplace_back(std::move(e));
    }
  }
  pending_ = false;
  last_sent_ = sig_scratch_;
}

void PiAllocator::receive(RobotState& robot, int sender_env, const Payload& payload) {
  ensure(robot);
  if (const auto* cp = std::get_if<PiClearPath>(&payload)) {
    const int sender = cp->sender >= 0 ? cp->sender : sender_env;
    if (sender < 0 || sender == robot.rid) return;
    static const std::vector<Cell> kNone;
    clear_sender_not_in(robot, sender, kNone);
    repair(robot);
    sync_goal(robot);
    return;
  }
  const auto* pe = std::get_if<PiEntry>(&payload);
  if (!pe) return;
  const int sender = pe->sender >= 0 ? pe->sender : sender_env;
  if (sender < 0 || sender == robot.rid) return;

  const int o_in = (pe->owner && *pe->owner >= 0) ? *pe->owner : -1;
  double s_in = pe->significance;
  if (!std::isfinite(s_in)) s_in = kInf;
  s_in = finite_nonneg(s_in, kInf);
  const double t_in = pe->timestamp;

  if (pe->has_path) clear_sender_not_in(robot, sender, pe->path_cells);

  const Cell c = pe->cell;
  if (!robot.grid.in_bounds(c)) {
    repair(robot);
    sync_goal(robot);
    return;
  }
  const size_t i = size_t(idx(robot, c));
  if (!robot.valid_task(c)) {
    if (same_owner(owner_[i], o_in)) clear_entry(int(i));
    repair(robot);
    sync_goal(robot);
    return;
  }

  const int o_loc = owner_[i];
  const double s_loc = sig_[i];
  const double t_loc = time_[i];
  bool update = false;
  if (same_owner(o_in, o_loc))
    update = t_in >= t_loc - kEps;
  else if (o_loc < 0)
    update = true;
  else if (s_in < s_loc - kEps)
    update = true;
  else if (std::abs(s_in - s_loc) <= kEps)
    update = o_in >= 0 && id_less(o_in, o_loc);
  if (update) {
    owner_[i] = o_in;
    sig_[i] = s_in;
    time_[i] = t_in;
  }
  repair(robot);
  sync_goal(robot);
}

bool PiAllocator::recover_stalled(RobotState& robot) {
  ensure(robot);
  std::fill(owner_.begin(), owner_.end(), -1);
  std::fill(sig_.begin(), sig_.end(), kInf);
  std::fill(time_.begin(), time_.end(), kNoTime);
  path_.clear();
  time_counter_ = 0;
  pending_ = false;
  last_sent_.reset();
  normalizer_ = 1.0;
  // last_collision_active_ is kept (model.md §10)
  return true;
}

}  // namespace mrtb
