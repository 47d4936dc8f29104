// Helpers of the ACBBA allocator tests (test_acbba_*.cpp): hand-built robot states, crafted
// messages, and checks of the allocator's table and of what it sends.
#pragma once

#include <gtest/gtest.h>

#include <optional>
#include <vector>

#include "mrtb/robot/acbba.hpp"

namespace mrtb::test {

constexpr int kR = 1;  // the receiver in most tests: robot 0 has a lower id, robots 2 and 3 higher

inline RobotState make_state(int rid, Cell pos, const std::vector<Cell>& targets, int robots = 4, int side = 19) {
  RobotState st;
  st.rid = rid;
  st.robot_count = robots;
  st.grid = Grid{side};
  st.pos = pos;
  st.searched = CellSet(st.grid);
  st.searched.insert(pos);
  st.active = CellSet(st.grid);
  for (Cell t : targets) st.active.insert(t);
  st.targets = targets;
  st.peer_positions.assign(size_t(robots), std::nullopt);
  return st;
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

inline std::vector<AcbbaEntry> flush(AcbbaAllocator& a, RobotState& st) {
  std::vector<Payload> out;
  a.outbound(st, out);
  std::vector<AcbbaEntry> r;
  for (auto& p : out) r.push_back(std::get<AcbbaEntry>(p));
  return r;
}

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
