// Helpers of the HIPC allocator tests (test_hipc_*.cpp): hand-built robot states and crafted messages.
#pragma once

#include <optional>
#include <utility>
#include <variant>
#include <vector>

#include "mrtb/robot/allocator.hpp"
#include "mrtb/robot/hipc.hpp"

namespace mrtb::test {

inline RobotState make_state(int rid, int n, Cell pos, const std::vector<Cell>& targets) {
  RobotState s;
  s.rid = rid;
  s.robot_count = n;
  s.grid = Grid{19};
  s.pos = pos;
  s.searched = CellSet(s.grid);
  s.searched.insert(pos);
  s.active = CellSet(s.grid);
  for (Cell c : targets) s.active.insert(c);
  s.targets = targets;
  s.peer_positions.assign(size_t(n), std::nullopt);
  return s;
}

inline AllocatorConfig cfg_b(int b, HipcStallRecovery st = HipcStallRecovery::MarkPeers) {
  AllocatorConfig c;
  c.name = "hipc";
  c.bundle_length = b;
  c.hipc_stall_recovery = st;
  return c;
}

inline HipcEntry claim(int sender, Cell c, double bid, double t, int order, std::vector<Cell> bundle) {
  HipcEntry m;
  m.sender = sender;
  m.cell = c;
  m.winner = sender;
  m.bid = bid;
  m.timestamp = t;
  m.order = order;
  m.has_bundle = true;
  m.bundle_cells = std::move(bundle);
  return m;
}

inline HipcEntry release(int sender, Cell c, double t) {
  HipcEntry m;
  m.sender = sender;
  m.cell = c;
  m.winner = std::nullopt;
  m.bid = kNoBid;
  m.timestamp = t;
  m.order = -1;
  m.has_bundle = true;
  m.removed = true;
  return m;
}

inline std::vector<HipcEntry> flush(HipcAllocator& a, RobotState& s) {
  std::vector<Payload> out;
  a.outbound(s, out);
  std::vector<HipcEntry> msgs;
  for (auto& p : out) msgs.push_back(std::get<HipcEntry>(p));
  return msgs;
}

using Cells = std::vector<Cell>;

}  // namespace mrtb::test
