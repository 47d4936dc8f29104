#include "mrtb/robot/nearest.hpp"

namespace mrtb {

std::optional<Cell> NearestAllocator::choose_goal(RobotState& robot) {
  std::optional<Cell> best;
  int best_d = 0;
  for (Cell c : robot.valid_tasks_ymajor()) {
    int d = manhattan(robot.pos, c);
    if (!best || d < best_d || (d == best_d && c < *best)) {
      best = c;
      best_d = d;
    }
  }
  return best;
}

}  // namespace mrtb
