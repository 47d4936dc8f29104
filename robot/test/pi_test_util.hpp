// Helpers of the PI allocator tests (test_pi_*.cpp): hand-built robot states and crafted messages.
#pragma once

#include <initializer_list>
#include <optional>
#include <utility>
#include <vector>

#include "mrtb/robot/allocator.hpp"
#include "mrtb/robot/pi.hpp"

#include "robot_test_util.hpp"

namespace mrtb::test {

inline RobotState make_state(int rid, Cell pos, std::initializer_list<Cell> tasks, int robots = 4, int side = 19) {
  return robot_state(rid, pos, std::vector<Cell>(tasks), robots, side);
}

inline AllocatorConfig cfg_b(int b) {
  AllocatorConfig c;
  c.name = "pi";
  c.bundle_length = b;
  return c;
}

inline PiEntry entry(int sender, Cell c, double sig, double t, std::vector<Cell> path_cells) {
  PiEntry e;
  e.sender = sender;
  e.cell = c;
  e.owner = sender;
  e.significance = sig;
  e.timestamp = t;
  e.order = 0;
  e.has_path = true;
  e.path_cells = std::move(path_cells);
  return e;
}

inline PiClearPath clear_path(int sender, double t = 1.0) {
  PiClearPath m;
  m.sender = sender;
  m.timestamp = t;
  return m;
}

using Path = std::vector<Cell>;

}  // namespace mrtb::test
