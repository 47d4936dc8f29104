// Helpers of the HIPC allocator tests (test_hipc_*.cpp): hand-built robot states and crafted messages.
#pragma once

#include <optional>
#include <utility>
#include <variant>
#include <vector>

#include "mrtb/robot/allocator.hpp"
#include "mrtb/robot/hipc.hpp"

#include "robot_test_util.hpp"

namespace mrtb::test {

inline RobotState make_state(int rid, int n, Cell pos, const std::vector<Cell>& targets) {
  return robot_state(rid, pos, targets, n, 19);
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

inline std::vector<HipcEntry> flush(HipcAllocator& a, RobotState& s) { return outbound_entries<HipcEntry>(a, s); }

using Cells = std::vector<Cell>;

}  // namespace mrtb::test
