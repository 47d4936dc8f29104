#include "mrtb/sim/collisions.hpp"

namespace mrtb {

CollisionWatch::CollisionWatch(const std::vector<Cell>& starts, double crossing_window_s)
    : prev_cell_(starts), last_move_t_(starts.size(), -1e300), window_(crossing_window_s) {}

void CollisionWatch::move(int rid, Cell from, Cell to, double t, const std::vector<Cell>& at,
                          std::vector<CollisionEvent>& out) {
  for (int o = 0; o < int(at.size()); ++o) {
    if (o == rid) continue;
    const Cell c = at[size_t(o)];
    const bool same = c == to;
    const bool swap = c == from && prev_cell_[size_t(o)] == to && t - last_move_t_[size_t(o)] < window_;
    if (same || swap) out.push_back(CollisionEvent{t, rid, o, to, swap});
  }
  prev_cell_[size_t(rid)] = from;
  last_move_t_[size_t(rid)] = t;
}

}  // namespace mrtb
