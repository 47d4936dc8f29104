#pragma once
// The occupancy rule of both clocks (docs/model.md section 3): the world checks every move it applies
// against the other robots' cells and reports each collision it finds. It only observes: no move is
// refused or changed, and nothing draws from a random stream, so a trial's course is the same with it.
// The trial engine applies it to every move (virtual time, and the real-time referee's moves through
// the engine), so both clocks count and log collisions with the one rule.
#include <vector>

#include "mrtb/core/cell.hpp"
#include "mrtb/sim/events.hpp"

namespace mrtb {

class CollisionWatch {
 public:
  // `starts`: every robot's start cell; `crossing_window_s`: how recently a robot must have come from
  // the mover's target cell for the mover to cross it (the scheduler's longest step interval).
  CollisionWatch(const std::vector<Cell>& starts, double crossing_window_s);

  // Robot `rid` moves from `from` to `to` at `t`; `at` is every robot's cell before the move. Appends
  // to `out` a collision with each other robot that holds `to` (swap false), and with each that holds
  // `from`, having come from `to` within the crossing window (swap true: a head-on swap is two
  // events, the first robot's entry into the held cell, then this crossing). Then records the move.
  void move(int rid, Cell from, Cell to, double t, const std::vector<Cell>& at, std::vector<CollisionEvent>& out);

 private:
  std::vector<Cell> prev_cell_;      // the cell each robot came from at its last move (its start before)
  std::vector<double> last_move_t_;  // the time of each robot's last move
  double window_;
};

}  // namespace mrtb
