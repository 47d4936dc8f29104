#pragma once
// What an allocator may see of its robot (model.md §8, "everything an allocator needs"). The shell owns
// the object; allocators read it and may clear current_goal from a message handler.
#include <algorithm>
#include <optional>
#include <vector>

#include "mrtb/core/cell.hpp"

namespace mrtb {

// Membership set over the cells of a grid (dense bitmap).
class CellSet {
 public:
  CellSet() = default;
  explicit CellSet(Grid g) : grid_(g), bits_(size_t(g.cells()), 0) {}
  bool contains(Cell c) const { return grid_.in_bounds(c) && bits_[size_t(grid_.index(c))]; }
  bool insert(Cell c) {  // true if newly inserted
    auto& b = bits_[size_t(grid_.index(c))];
    if (b) return false;
    b = 1;
    ++count_;
    return true;
  }
  bool erase(Cell c) {
    if (!contains(c)) return false;
    bits_[size_t(grid_.index(c))] = 0;
    --count_;
    return true;
  }
  void clear() {
    std::fill(bits_.begin(), bits_.end(), 0);
    count_ = 0;
  }
  // Adds every cell of `o` (a set over the same grid).
  void merge(const CellSet& o) {
    for (size_t i = 0; i < bits_.size(); ++i)
      if (o.bits_[i] && !bits_[i]) {
        bits_[i] = 1;
        ++count_;
      }
  }
  int size() const { return count_; }
  bool empty() const { return count_ == 0; }

 private:
  Grid grid_{};
  std::vector<char> bits_;
  int count_ = 0;
};

using PeerMap = std::vector<std::optional<Cell>>;  // index = robot id; none = never heard

struct RobotState {
  int rid = 0;
  int robot_count = 1;
  Grid grid{};
  Cell pos{};
  Cell heading{1, 0};
  CellSet searched;           // cells this robot itself occupied (start included)
  CellSet active;             // tasks believed still to need a visit
  std::vector<Cell> targets;  // every scenario target, scenario order
  std::optional<Cell> current_goal;
  std::optional<Cell> last_goal;
  bool collision_avoidance_active = false;
  double now = 0.0;
  PeerMap peer_positions;                                   // live knowledge from `state` messages
  const PeerMap* peer_view = nullptr;                       // the planning view P while choose_goal runs
  std::vector<std::pair<Cell, double>> temp_invalid_until;  // quarantined cell -> expiry

  // The allocator's peer_positions: the view P during choose_goal, live otherwise.
  const PeerMap& peers() const { return peer_view ? *peer_view : peer_positions; }
  bool is_active(Cell c) const { return active.contains(c); }
  bool is_quarantined(Cell c) const {
    for (auto& [q, t] : temp_invalid_until)
      if (q == c) return true;
    return false;
  }
  double target_p(Cell c) const { return is_active(c) ? 1.0 : 0.0; }
  // Valid task cell (model.md §8): active, in bounds, not searched by me, not quarantined.
  bool valid_task(Cell c) const {
    return grid.in_bounds(c) && is_active(c) && !searched.contains(c) && !is_quarantined(c);
  }
  // Every valid task cell, enumerated y-major (for y, for x).
  std::vector<Cell> valid_tasks_ymajor() const {
    std::vector<Cell> out;
    for (int y = 0; y < grid.side; ++y)
      for (int x = 0; x < grid.side; ++x)
        if (valid_task({x, y})) out.push_back({x, y});
    return out;
  }
};

// "Lower ID wins": robot ids are integers here, so integer comparison.
inline bool id_less(int a, int b) { return a < b; }

}  // namespace mrtb
