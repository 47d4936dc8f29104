// Helpers shared by the allocator tests: a hand-built robot state and what an allocator sends.
#pragma once

#include <optional>
#include <variant>
#include <vector>

#include "mrtb/robot/allocator.hpp"

namespace mrtb::test {

// Robot `rid` of `robots` at `pos` on a `side` grid, having searched only its cell; `targets` active.
inline RobotState robot_state(int rid, Cell pos, const std::vector<Cell>& targets, int robots, int side) {
  RobotState s;
  s.rid = rid;
  s.robot_count = robots;
  s.grid = Grid{side};
  s.pos = pos;
  s.searched = CellSet(s.grid);
  s.searched.insert(pos);
  s.active = CellSet(s.grid);
  for (Cell t : targets) s.active.insert(t);
  s.targets = targets;
  s.peer_positions.assign(size_t(robots), std::nullopt);
  return s;
}

// The allocator's outbound messages, each of payload type `Entry`.
template <class Entry, class A>
std::vector<Entry> outbound_entries(A& a, RobotState& s) {
  std::vector<Payload> out;
  a.outbound(s, out);
  std::vector<Entry> r;
  for (auto& p : out) r.push_back(std::get<Entry>(p));
  return r;
}

}  // namespace mrtb::test
