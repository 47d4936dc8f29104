// Helpers of the PI allocator tests (test_pi_*.cpp): hand-built robot states and crafted messages.
#pragma once

#include <initializer_list>
#include <optional>
#include <utility>
#include <vector>

#include "mrtb/robot/allocator.hpp"
#include "mrtb/robot/pi.hpp"

namespace mrtb::test {

inline RobotState make_state(int rid, Cell pos, std::initializer_list<Cell> tasks, int robots = 4, int side = 19) {
  RobotState s;
  s.rid = rid;
  s.robot_count = robots;
  s.grid = Grid{side};
  s.pos = pos;
  s.searched = CellSet(s.grid);
  s.searched.insert(pos);
  s.active = CellSet(s.grid);
  for (Cell c : tasks) {
    s.active.insert(c);
    s.targets.push_back(c);
  }
  s.peer_positions.assign(size_t(robots), std::nullopt);
  return s;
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
