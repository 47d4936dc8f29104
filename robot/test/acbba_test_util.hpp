// Helpers of the ACBBA allocator tests (test_acbba_*.cpp): hand-built robot states, crafted
// messages, and checks of the allocator's table and of what it sends.
#pragma once

#include <gtest/gtest.h>

#include <optional>
#include <vector>

#include "mrtb/robot/acbba.hpp"

#include "robot_test_util.hpp"

namespace mrtb::test {

constexpr int kR = 1;  // the receiver in most tests: robot 0 has a lower id, robots 2 and 3 higher

inline RobotState make_state(int rid, Cell pos, const std::vector<Cell>& targets, int robots = 4, int side = 19) {
  return robot_state(rid, pos, targets, robots, side);
}

inline AllocatorConfig cfg_b(int b) {
  AllocatorConfig c;
  c.name = "acbba";
  c.bundle_length = b;
  return c;
}

inline AcbbaEntry msg(int sender, Cell c, std::optional<int> w, double bid, double t) {
  AcbbaEntry e;
  e.sender = sender;
  e.cell = c;
  e.winner = w;
  e.bid = w ? bid : kNoBid;
  e.timestamp = w ? t : kNoTime;
  return e;
}

inline AcbbaEntry bundle_msg(int sender, Cell c, double bid, double t, const std::vector<Cell>& bundle) {
  AcbbaEntry e = msg(sender, c, sender, bid, t);
  e.has_bundle = true;
  e.bundle_cells = bundle;
  for (size_t i = 0; i < bundle.size(); ++i)
    if (bundle[i] == c) e.order = int(i);
  return e;
}

inline std::vector<AcbbaEntry> flush(AcbbaAllocator& a, RobotState& st) { return outbound_entries<AcbbaEntry>(a, st); }

inline void recv(AcbbaAllocator& a, RobotState& st, const AcbbaEntry& e) { a.receive(st, e.sender, Payload{e}); }

inline void expect_entry(const AcbbaAllocator& a, Cell c, std::optional<int> w, double bid, double t) {
  auto e = a.entry(c);
  EXPECT_EQ(e.winner, w) << to_string(c);
  EXPECT_DOUBLE_EQ(e.bid, bid) << to_string(c);
  EXPECT_DOUBLE_EQ(e.time, t) << to_string(c);
}

inline void expect_msg(const AcbbaEntry& m, int sender, Cell c, std::optional<int> w, double bid, double t) {
  EXPECT_EQ(m.sender, sender);
  EXPECT_EQ(m.cell, c);
  EXPECT_EQ(m.winner, w);
  EXPECT_DOUBLE_EQ(m.bid, bid);
  EXPECT_DOUBLE_EQ(m.timestamp, t);
}

}  // namespace mrtb::test
