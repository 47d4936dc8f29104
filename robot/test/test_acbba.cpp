// Unit tests of the ACBBA allocator's decision rules (model.md §9, 6, 12). Robot states are built by hand;
// the allocator's hooks are called directly with crafted payloads.
#include <gtest/gtest.h>

#include <optional>
#include <vector>

#include "mrtb/robot/acbba.hpp"

namespace mrtb {
namespace {

constexpr int kR = 1;  // the receiver in most tests: robot 0 has a lower id, robots 2 and 3 higher

RobotState make_state(int rid, Cell pos, const std::vector<Cell>& targets, int robots = 4, int side = 19) {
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

AllocatorConfig cfg_b(int b) {
  AllocatorConfig c;
  c.name = "acbba";
  c.bundle_length = b;
  return c;
}

AcbbaEntry msg(int sender, Cell c, std::optional<int> w, double bid, double t) {
  AcbbaEntry e;
  e.sender = sender;
  e.cell = c;
  e.winner = w;
  e.bid = w ? bid : kNoBid;
  e.timestamp = w ? t : kNoTime;
  return e;
}

AcbbaEntry bundle_msg(int sender, Cell c, double bid, double t, const std::vector<Cell>& bundle) {
  AcbbaEntry e = msg(sender, c, sender, bid, t);
  e.has_bundle = true;
  e.bundle_cells = bundle;
  for (size_t i = 0; i < bundle.size(); ++i)
    if (bundle[i] == c) e.order = int(i);
  return e;
}

std::vector<AcbbaEntry> flush(AcbbaAllocator& a, RobotState& st) {
  std::vector<Payload> out;
  a.outbound(st, out);
  std::vector<AcbbaEntry> r;
  for (auto& p : out) r.push_back(std::get<AcbbaEntry>(p));
  return r;
}

void recv(AcbbaAllocator& a, RobotState& st, const AcbbaEntry& e) { a.receive(st, e.sender, Payload{e}); }

void expect_entry(const AcbbaAllocator& a, Cell c, std::optional<int> w, double bid, double t) {
  auto e = a.entry(c);
  EXPECT_EQ(e.winner, w) << to_string(c);
  EXPECT_DOUBLE_EQ(e.bid, bid) << to_string(c);
  EXPECT_DOUBLE_EQ(e.time, t) << to_string(c);
}

void expect_msg(const AcbbaEntry& m, int sender, Cell c, std::optional<int> w, double bid, double t) {
  EXPECT_EQ(m.sender, sender);
  EXPECT_EQ(m.cell, c);
  EXPECT_EQ(m.winner, w);
  EXPECT_DOUBLE_EQ(m.bid, bid);
  EXPECT_DOUBLE_EQ(m.timestamp, t);
}

// Fixture: robot 1 at (0,0) has claimed the single target T = (3,0) with bid 5-3 = 2 at time 1, and has
// already sent that claim (last_sent holds it).
class Claimed : public ::testing::Test {
 protected:
  static constexpr Cell T{3, 0};
  RobotState st = make_state(kR, {0, 0}, {T});
  AcbbaAllocator a{cfg_b(3)};
  void SetUp() override {
    auto g = a.choose_goal(st);
    ASSERT_EQ(g, std::optional<Cell>(T));
    st.current_goal = g;
    auto out = flush(a, st);
    ASSERT_EQ(out.size(), 1u);
    expect_msg(out[0], kR, T, kR, 2.0, 1.0);
    EXPECT_TRUE(out[0].has_bundle);
    expect_entry(a, T, kR, 2.0, 1.0);
  }
  // Make the local entry (r, 2, 9) without sending it, so a LEAVE + RB becomes visible.
  void make_local_unsent() { a.set_entry(st, T, kR, 2.0, 9.0, false); }
};

// Fixture: robot 1 far away, the cell X = (10,10) is a valid task; the local entry is set directly.
class Local : public ::testing::Test {
 protected:
  static constexpr Cell X{10, 10};
  RobotState st = make_state(kR, {0, 0}, {X});
  AcbbaAllocator a{cfg_b(3)};
};

// ----------------------------------------------------------------------------------------------
// A1: winner_in = s, winner_loc = r

TEST_F(Claimed, A1_HigherBidFromSenderUpdatesRebroadcastsAndReleasesPath) {
  recv(a, st, msg(2, T, 2, 3.0, 4.0));
  expect_entry(a, T, 2, 3.0, 4.0);
  EXPECT_TRUE(a.path().empty());
  EXPECT_FALSE(st.current_goal.has_value());  // goal synced
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, T, 2, 3.0, 4.0);  // rebroadcast of the received entry, sender = me
  EXPECT_FALSE(out[0].has_bundle);
}

TEST_F(Claimed, A1_EqualBidLowerSenderIdUpdates) {
  recv(a, st, msg(0, T, 0, 2.0, 7.0));
  expect_entry(a, T, 0, 2.0, 7.0);
  EXPECT_TRUE(a.path().empty());
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, T, 0, 2.0, 7.0);
}

TEST_F(Claimed, A1_LowerBidRefreshesMyTimeAndRebroadcastsWithBundle) {
  recv(a, st, msg(2, T, 2, 1.0, 7.0));
  expect_entry(a, T, kR, 2.0, 2.0);  // time = ++bid_counter
  EXPECT_EQ(a.bid_counter(), 2);
  ASSERT_EQ(a.path().size(), 1u);
  EXPECT_EQ(st.current_goal, std::optional<Cell>(T));
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, T, kR, 2.0, 2.0);
  EXPECT_TRUE(out[0].has_bundle);
  EXPECT_EQ(out[0].order, 0);
  EXPECT_EQ(out[0].bundle_cells, std::vector<Cell>{T});
}

TEST_F(Claimed, A1_EqualBidHigherSenderIdLeavesAndRebroadcastsLocal) {
  make_local_unsent();
  recv(a, st, msg(2, T, 2, 2.0, 7.0));
  expect_entry(a, T, kR, 2.0, 9.0);
  ASSERT_EQ(a.path().size(), 1u);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, T, kR, 2.0, 9.0);
  EXPECT_TRUE(out[0].has_bundle);  // local winner me and the cell is in my path
}

TEST_F(Claimed, A1_LeaveRebroadcastIsSuppressedWhenAlreadySent) {
  recv(a, st, msg(2, T, 2, 2.0, 7.0));
  expect_entry(a, T, kR, 2.0, 1.0);
  EXPECT_TRUE(flush(a, st).empty());
}

// A2: winner_in = s, winner_loc = s
TEST_F(Local, A2_NewerTimeUpdatesWithoutRebroadcast) {
  a.set_entry(st, X, 2, 3.0, 5.0, false);
  recv(a, st, msg(2, X, 2, 1.0, 6.0));
  expect_entry(a, X, 2, 1.0, 6.0);
  EXPECT_TRUE(flush(a, st).empty());
}

TEST_F(Local, A2_SameOrOlderTimeLeavesWithoutRebroadcast) {
  a.set_entry(st, X, 2, 3.0, 5.0, false);
  recv(a, st, msg(2, X, 2, 9.0, 5.0));
  recv(a, st, msg(2, X, 2, 9.0, 4.0));
  expect_entry(a, X, 2, 3.0, 5.0);
  EXPECT_TRUE(flush(a, st).empty());
}

// A3: winner_in = s, winner_loc = none
TEST_F(Local, A3_UnknownCellUpdatesAndRebroadcasts) {
  recv(a, st, msg(2, X, 2, -7.0, 3.0));
  expect_entry(a, X, 2, -7.0, 3.0);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, X, 2, -7.0, 3.0);
}

// A4: winner_in = s, winner_loc = m (3), local (3, bid 3, t 5)
class A4 : public Local {
 protected:
  void SetUp() override { a.set_entry(st, X, 3, 3.0, 5.0, false); }
};

TEST_F(A4, HigherBidNotOlderUpdates) {
  recv(a, st, msg(2, X, 2, 4.0, 5.0));
  expect_entry(a, X, 2, 4.0, 5.0);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, X, 2, 4.0, 5.0);
}

TEST_F(A4, LowerBidNotNewerLeavesAndRebroadcastsLocal) {
  recv(a, st, msg(2, X, 2, 2.0, 5.0));
  expect_entry(a, X, 3, 3.0, 5.0);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, X, 3, 3.0, 5.0);
}

TEST_F(A4, EqualBidLeavesAndRebroadcastsLocal) {
  recv(a, st, msg(2, X, 2, 3.0, 9.0));
  expect_entry(a, X, 3, 3.0, 5.0);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, X, 3, 3.0, 5.0);
}

TEST_F(A4, LowerBidNewerTimeResetsButRebroadcastsReceived) {
  recv(a, st, msg(2, X, 2, 2.0, 6.0));
  expect_entry(a, X, std::nullopt, kNoBid, kNoTime);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, X, 2, 2.0, 6.0);
}

TEST_F(A4, HigherBidOlderTimeResetsButRebroadcastsReceived) {
  recv(a, st, msg(2, X, 2, 4.0, 4.0));
  expect_entry(a, X, std::nullopt, kNoBid, kNoTime);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, X, 2, 4.0, 4.0);
}

TEST_F(A4, BidDifferenceWithinEpsIsEqual) {
  recv(a, st, msg(2, X, 2, 3.0 + 1e-10, 9.0));
  expect_entry(a, X, 3, 3.0, 5.0);
}

// ----------------------------------------------------------------------------------------------
// B: winner_in = r

TEST_F(Claimed, B1_SameTimeQueuesNothing) {
  make_local_unsent();
  recv(a, st, msg(2, T, kR, 2.0, 9.0));
  expect_entry(a, T, kR, 2.0, 9.0);
  EXPECT_TRUE(a.pending_cells().empty());
  EXPECT_FALSE(a.pending_snapshot());
  EXPECT_TRUE(flush(a, st).empty());
}

TEST_F(Claimed, B1_DifferentTimeLeavesAndRebroadcastsLocal) {
  make_local_unsent();
  recv(a, st, msg(2, T, kR, 2.0, 1.0));
  expect_entry(a, T, kR, 2.0, 9.0);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, T, kR, 2.0, 9.0);
  EXPECT_TRUE(out[0].has_bundle);
}

TEST_F(Local, B2_LocalSenderResetsAndRebroadcastsReceived) {
  a.set_entry(st, X, 2, 3.0, 5.0, false);
  recv(a, st, msg(2, X, kR, 1.5, 8.0));
  expect_entry(a, X, std::nullopt, kNoBid, kNoTime);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, X, kR, 1.5, 8.0);
  EXPECT_FALSE(out[0].has_bundle);
}

TEST_F(Local, B3_LocalNoneLeavesAndRebroadcastsNone) {
  recv(a, st, msg(2, X, kR, 1.5, 8.0));
  expect_entry(a, X, std::nullopt, kNoBid, kNoTime);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, X, std::nullopt, kNoBid, kNoTime);
}

TEST_F(Local, B3_LocalOtherLeavesAndRebroadcastsLocal) {
  a.set_entry(st, X, 3, 3.0, 5.0, false);
  recv(a, st, msg(2, X, kR, 9.0, 8.0));
  expect_entry(a, X, 3, 3.0, 5.0);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, X, 3, 3.0, 5.0);
}

// ----------------------------------------------------------------------------------------------
// C: winner_in = m (a third robot)

TEST_F(Claimed, C1_HigherBidUpdates) {
  recv(a, st, msg(2, T, 3, 2.5, 1.0));
  expect_entry(a, T, 3, 2.5, 1.0);
  EXPECT_TRUE(a.path().empty());
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, T, 3, 2.5, 1.0);
}

TEST_F(Claimed, C1_EqualBidLowerWinnerIdUpdates) {
  recv(a, st, msg(2, T, 0, 2.0, 1.0));
  expect_entry(a, T, 0, 2.0, 1.0);
  EXPECT_TRUE(a.path().empty());
}

TEST_F(Claimed, C1_EqualBidHigherWinnerIdLeaves) {
  make_local_unsent();
  recv(a, st, msg(2, T, 3, 2.0, 1.0));
  expect_entry(a, T, kR, 2.0, 9.0);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, T, kR, 2.0, 9.0);
}

TEST_F(Claimed, C1_LowerBidRefreshesTime) {
  recv(a, st, msg(2, T, 3, -4.0, 1.0));
  expect_entry(a, T, kR, 2.0, 2.0);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, T, kR, 2.0, 2.0);
  EXPECT_TRUE(out[0].has_bundle);
}

TEST_F(Local, C2_LocalSenderNotOlderUpdates) {
  a.set_entry(st, X, 2, 3.0, 5.0, false);
  recv(a, st, msg(2, X, 3, 1.0, 5.0));
  expect_entry(a, X, 3, 1.0, 5.0);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, X, 3, 1.0, 5.0);
}

TEST_F(Local, C2_LocalSenderOlderResets) {
  a.set_entry(st, X, 2, 3.0, 5.0, false);
  recv(a, st, msg(2, X, 3, 9.0, 4.0));
  expect_entry(a, X, std::nullopt, kNoBid, kNoTime);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, X, 3, 9.0, 4.0);
}

TEST_F(Local, C3_SameWinnerNewerUpdatesWithoutRebroadcast) {
  a.set_entry(st, X, 3, 3.0, 5.0, false);
  recv(a, st, msg(2, X, 3, 1.0, 6.0));
  expect_entry(a, X, 3, 1.0, 6.0);
  EXPECT_TRUE(flush(a, st).empty());
}

TEST_F(Local, C3_SameWinnerNotNewerLeavesWithoutRebroadcast) {
  a.set_entry(st, X, 3, 3.0, 5.0, false);
  recv(a, st, msg(2, X, 3, 8.0, 5.0));
  expect_entry(a, X, 3, 3.0, 5.0);
  EXPECT_TRUE(flush(a, st).empty());
}

TEST_F(Local, C4_LocalNoneUpdatesAndRebroadcasts) {
  recv(a, st, msg(2, X, 3, 1.0, 6.0));
  expect_entry(a, X, 3, 1.0, 6.0);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, X, 3, 1.0, 6.0);
}

// C5: winner_in = m (3), local n (0, bid 3, t 5), sender 2
class C5 : public Local {
 protected:
  void SetUp() override { a.set_entry(st, X, 0, 3.0, 5.0, false); }
};

TEST_F(C5, HigherBidNotOlderUpdates) {
  recv(a, st, msg(2, X, 3, 4.0, 6.0));
  expect_entry(a, X, 3, 4.0, 6.0);
}
TEST_F(C5, LowerBidNotNewerLeaves) {
  recv(a, st, msg(2, X, 3, 2.0, 4.0));
  expect_entry(a, X, 0, 3.0, 5.0);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, X, 0, 3.0, 5.0);
}
TEST_F(C5, EqualBidLeaves) {
  recv(a, st, msg(2, X, 3, 3.0, 1.0));
  expect_entry(a, X, 0, 3.0, 5.0);
}
TEST_F(C5, LowerBidNewerResets) {
  recv(a, st, msg(2, X, 3, 2.0, 6.0));
  expect_entry(a, X, std::nullopt, kNoBid, kNoTime);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, X, 3, 2.0, 6.0);
}
TEST_F(C5, HigherBidOlderResets) {
  recv(a, st, msg(2, X, 3, 4.0, 4.0));
  expect_entry(a, X, std::nullopt, kNoBid, kNoTime);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, X, 3, 4.0, 4.0);
}

// ----------------------------------------------------------------------------------------------
// D: winner_in = none

TEST_F(Claimed, D1_LocalMeLeavesAndRebroadcasts) {
  make_local_unsent();
  recv(a, st, msg(2, T, std::nullopt, 0, 0));
  expect_entry(a, T, kR, 2.0, 9.0);
  ASSERT_EQ(a.path().size(), 1u);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, T, kR, 2.0, 9.0);
}

TEST_F(Local, D2_LocalSenderReleaseUpdatesToNoneAndRebroadcastsNone) {
  a.set_entry(st, X, 2, 3.0, 5.0, false);
  recv(a, st, msg(2, X, std::nullopt, 0, 0));
  expect_entry(a, X, std::nullopt, kNoBid, kNoTime);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, X, std::nullopt, kNoBid, kNoTime);
}

TEST_F(Local, D3_BothNoneDoesNothing) {
  recv(a, st, msg(2, X, std::nullopt, 0, 0));
  expect_entry(a, X, std::nullopt, kNoBid, kNoTime);
  EXPECT_TRUE(flush(a, st).empty());
}

TEST_F(Local, D4_LocalOtherLeavesAndRebroadcastsLocal) {
  a.set_entry(st, X, 3, 3.0, 5.0, false);
  recv(a, st, msg(2, X, std::nullopt, 0, 0));
  expect_entry(a, X, 3, 3.0, 5.0);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, X, 3, 3.0, 5.0);
}

TEST_F(Local, MinusOneWinnerMeansNone) {
  a.set_entry(st, X, 2, 3.0, 5.0, false);
  AcbbaEntry e = msg(2, X, -1, kNoBid, kNoTime);
  recv(a, st, e);
  expect_entry(a, X, std::nullopt, kNoBid, kNoTime);  // D2
}

// ----------------------------------------------------------------------------------------------
// Receive pre-steps (7.7)

TEST_F(Local, OwnMessagesAndMissingSenderAreIgnored) {
  recv(a, st, msg(kR, X, 2, 3.0, 5.0));
  AcbbaEntry e = msg(2, X, 2, 3.0, 5.0);
  e.sender = -1;
  a.receive(st, 2, Payload{e});
  expect_entry(a, X, std::nullopt, kNoBid, kNoTime);
  EXPECT_TRUE(flush(a, st).empty());
}

TEST_F(Local, NonAcbbaPayloadIsIgnored) {
  a.receive(st, 2, Payload{PiClearPath{2, 1.0}});
  EXPECT_TRUE(flush(a, st).empty());
}

TEST_F(Local, InvalidCellIsWipedAndQueuedAsNone) {
  a.set_entry(st, X, 3, 3.0, 5.0, false);
  st.temp_invalid_until.push_back({X, 100.0});  // quarantined by me
  recv(a, st, msg(2, X, 2, 4.0, 6.0));
  expect_entry(a, X, std::nullopt, kNoBid, kNoTime);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, X, std::nullopt, kNoBid, kNoTime);
}

TEST(AcbbaReceive, BundleListClearsSenderClaimsNotInIt) {
  const Cell a1{4, 4}, a2{6, 6}, a3{8, 8};
  RobotState st = make_state(kR, {0, 0}, {a1, a2, a3});
  AcbbaAllocator a{cfg_b(3)};
  a.set_entry(st, a1, 2, 1.0, 1.0, false);
  a.set_entry(st, a2, 2, 1.0, 2.0, false);
  a.set_entry(st, a3, 3, 1.0, 2.0, false);
  recv(a, st, bundle_msg(2, a1, 1.0, 1.0, {a1}));
  expect_entry(a, a1, 2, 1.0, 1.0);
  expect_entry(a, a2, std::nullopt, kNoBid, kNoTime);  // stale claim of the sender dropped
  expect_entry(a, a3, 3, 1.0, 2.0);                    // other robots untouched
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);  // a1: A2 with equal time -> no RB; a2: queued release
  expect_msg(out[0], kR, a2, std::nullopt, kNoBid, kNoTime);
}

TEST(AcbbaReceive, BundleListIgnoredWhenWinnerIsNotSender) {
  const Cell a1{4, 4}, a2{6, 6};
  RobotState st = make_state(kR, {0, 0}, {a1, a2});
  AcbbaAllocator a{cfg_b(3)};
  a.set_entry(st, a2, 2, 1.0, 2.0, false);
  AcbbaEntry e = msg(2, a1, 3, 1.0, 1.0);
  e.has_bundle = true;
  e.bundle_cells = {a1};
  recv(a, st, e);
  expect_entry(a, a2, 2, 1.0, 2.0);
}

TEST(AcbbaReceive, BundleListStaleClearRunsEvenForAnInvalidCellAndKeepsMyPath) {
  // The stale clear (step 1) runs before the cell checks and only touches the sender's claims.
  const Cell p{2, 0}, q{4, 0}, z{9, 9};
  RobotState st = make_state(kR, {0, 0}, {p, q, z});
  AcbbaAllocator a{cfg_b(2)};
  st.current_goal = a.choose_goal(st);
  ASSERT_EQ(a.path(), (std::vector<Cell>{p, q}));
  a.set_entry(st, z, 2, 1.0, 1.0, false);
  recv(a, st, bundle_msg(2, {12, 12}, 1.0, 3.0, {{12, 12}}));  // out of my active set: ignored after step 1
  expect_entry(a, z, std::nullopt, kNoBid, kNoTime);
  EXPECT_EQ(a.path(), (std::vector<Cell>{p, q}));
  EXPECT_EQ(st.current_goal, std::optional<Cell>(p));
}

// ----------------------------------------------------------------------------------------------
// Suffix release (7.3)

TEST(AcbbaRepair, LosingAMiddleCellReleasesItAndTheSuffix) {
  const Cell p{2, 0}, q{4, 0}, r{6, 0};
  RobotState st = make_state(kR, {0, 0}, {p, q, r});
  AcbbaAllocator a{cfg_b(3)};
  st.current_goal = a.choose_goal(st);
  ASSERT_EQ(a.path(), (std::vector<Cell>{p, q, r}));
  flush(a, st);
  recv(a, st, msg(2, q, 2, 10.0, 1.0));  // outbid on q
  EXPECT_EQ(a.path(), (std::vector<Cell>{p}));
  EXPECT_EQ(st.current_goal, std::optional<Cell>(p));
  expect_entry(a, q, 2, 10.0, 1.0);
  expect_entry(a, r, std::nullopt, kNoBid, kNoTime);
  expect_entry(a, p, kR, 3.0, 1.0);
  EXPECT_TRUE(a.pending_snapshot());
  auto out = flush(a, st);
  // p's bundle changed but its (winner, bid, time) did not -> not re-sent; q: rebroadcast; r: release.
  ASSERT_EQ(out.size(), 2u);
  expect_msg(out[0], kR, q, 2, 10.0, 1.0);
  expect_msg(out[1], kR, r, std::nullopt, kNoBid, kNoTime);
}

TEST(AcbbaRepair, LosingTheFirstCellEmptiesPathAndClearsGoal) {
  const Cell p{2, 0}, q{4, 0};
  RobotState st = make_state(kR, {0, 0}, {p, q});
  AcbbaAllocator a{cfg_b(3)};
  st.current_goal = a.choose_goal(st);
  flush(a, st);
  recv(a, st, msg(0, p, 0, 3.0, 1.0));  // equal bid, lower id
  EXPECT_TRUE(a.path().empty());
  EXPECT_FALSE(st.current_goal.has_value());
  expect_entry(a, q, std::nullopt, kNoBid, kNoTime);
}

TEST(AcbbaRepair, CompletedGoalReleasesWholeBundleAndReclaimsWithNewTimes) {
  const Cell p{2, 0}, q{4, 0}, r{6, 0};
  RobotState st = make_state(kR, {0, 0}, {p, q, r});
  AcbbaAllocator a{cfg_b(3)};
  st.current_goal = a.choose_goal(st);
  ASSERT_EQ(a.bid_counter(), 3);
  flush(a, st);
  // The robot walks to p and completes it.
  st.pos = p;
  st.searched.insert(p);
  st.active.erase(p);
  st.current_goal.reset();
  auto g = a.choose_goal(st);
  EXPECT_EQ(g, std::optional<Cell>(q));
  EXPECT_EQ(a.path(), (std::vector<Cell>{q, r}));
  EXPECT_EQ(a.bid_counter(), 5);
  expect_entry(a, q, kR, 3.0, 4.0);
  expect_entry(a, r, kR, 3.0, 5.0);
  expect_entry(a, p, std::nullopt, kNoBid, kNoTime);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 3u);
  expect_msg(out[0], kR, q, kR, 3.0, 4.0);
  expect_msg(out[1], kR, r, kR, 3.0, 5.0);
  expect_msg(out[2], kR, p, std::nullopt, kNoBid, kNoTime);
  EXPECT_TRUE(out[0].has_bundle);
  EXPECT_EQ(out[0].bundle_cells, (std::vector<Cell>{q, r}));
  EXPECT_EQ(out[1].order, 1);
  EXPECT_FALSE(out[2].has_bundle);
}

TEST(AcbbaRepair, ClearInvalidWipesPeerClaimOnQuarantinedCellThenClaimsAfterExpiry) {
  const Cell p{2, 0};
  RobotState st = make_state(kR, {0, 0}, {p});
  AcbbaAllocator a{cfg_b(3)};
  a.set_entry(st, p, 2, 100.0, 5.0, false);
  st.temp_invalid_until.push_back({p, 10.0});
  EXPECT_FALSE(a.choose_goal(st).has_value());
  expect_entry(a, p, std::nullopt, kNoBid, kNoTime);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, p, std::nullopt, kNoBid, kNoTime);
  st.temp_invalid_until.clear();
  EXPECT_EQ(a.choose_goal(st), std::optional<Cell>(p));  // the peer's claim was forgotten
}

TEST(AcbbaRepair, RepairAfterStaleClearDropsPathCellThatBecameInvalid) {
  // p was completed by a peer (the shell removed it from my active set without telling the
  // allocator). A bundle message from robot 2 whose stale-claim clear changes the table triggers a
  // repair in step 1, which releases my now-invalid path even though step 4 changes nothing.
  const Cell p{2, 0}, q{4, 0}, w{8, 8}, z{9, 9};
  RobotState st = make_state(kR, {0, 0}, {p, q, w, z});
  AcbbaAllocator a{cfg_b(2)};
  st.current_goal = a.choose_goal(st);
  ASSERT_EQ(a.path(), (std::vector<Cell>{p, q}));
  flush(a, st);
  a.set_entry(st, w, 2, 1.0, 4.0, false);
  a.set_entry(st, z, 2, 1.0, 5.0, false);
  st.active.erase(p);
  recv(a, st, bundle_msg(2, z, 1.0, 5.0, {z}));  // A2 with equal time: no change in step 4
  EXPECT_TRUE(a.path().empty());
  EXPECT_FALSE(st.current_goal.has_value());
  expect_entry(a, p, std::nullopt, kNoBid, kNoTime);
  expect_entry(a, q, std::nullopt, kNoBid, kNoTime);
  expect_entry(a, w, std::nullopt, kNoBid, kNoTime);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 3u);  // releases of p, q (mine) and w (stale claim), sorted by cell
  EXPECT_EQ(out[0].cell, p);
  EXPECT_EQ(out[1].cell, q);
  EXPECT_EQ(out[2].cell, w);
  for (auto& m : out) EXPECT_FALSE(m.winner.has_value());
}

TEST(AcbbaRepair, NoStaleChangeMeansNoStepOneRepair) {
  const Cell p{2, 0}, z{9, 9};
  RobotState st = make_state(kR, {0, 0}, {p, z});
  AcbbaAllocator a{cfg_b(1)};
  st.current_goal = a.choose_goal(st);
  a.set_entry(st, z, 2, 1.0, 5.0, false);
  st.active.erase(p);
  recv(a, st, bundle_msg(2, z, 1.0, 5.0, {z}));  // nothing stale, A2 leaves: no repair at all
  EXPECT_EQ(a.path(), (std::vector<Cell>{p}));
  EXPECT_EQ(st.current_goal, std::optional<Cell>(p));
}

// ----------------------------------------------------------------------------------------------
// Outbound ordering and last-sent dedup (7.1, 7.6)

TEST(AcbbaOutbound, PathCellsFirstInPathOrderThenOthersByCell) {
  const Cell near{5, 7}, far{2, 5}, o1{9, 9}, o2{0, 9};
  RobotState st = make_state(kR, {5, 5}, {near, far, o1, o2});
  AcbbaAllocator a{cfg_b(2)};
  recv(a, st, msg(2, o1, 2, 100.0, 1.0));  // rebroadcasts queued before the build
  recv(a, st, msg(2, o2, 2, 100.0, 2.0));
  st.current_goal = a.choose_goal(st);
  ASSERT_EQ(a.path(), (std::vector<Cell>{near, far}));  // path order differs from cell order
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[0].cell, near);
  EXPECT_EQ(out[1].cell, far);
  EXPECT_EQ(out[2].cell, o2);
  EXPECT_EQ(out[3].cell, o1);
  EXPECT_EQ(out[1].order, 1);
  EXPECT_DOUBLE_EQ(out[1].bid, 0.0);  // 5 - marginal detour 5 at the best insertion (k = 1)
}

TEST(AcbbaOutbound, NothingIsResentWithoutChange) {
  RobotState st = make_state(kR, {0, 0}, {{3, 0}});
  AcbbaAllocator a{cfg_b(3)};
  a.choose_goal(st);
  EXPECT_EQ(flush(a, st).size(), 1u);
  EXPECT_TRUE(flush(a, st).empty());
  a.choose_goal(st);  // same path, nothing new
  EXPECT_TRUE(flush(a, st).empty());
}

TEST(AcbbaOutbound, QueueingTheLastSentSignatureDropsAPendingEntry) {
  const Cell x{10, 10};
  RobotState st = make_state(kR, {0, 0}, {x});
  AcbbaAllocator a{cfg_b(3)};
  a.set_entry(st, x, 3, 3.0, 5.0, true);
  ASSERT_EQ(flush(a, st).size(), 1u);
  a.set_entry(st, x, 3, 4.0, 6.0, true);  // queued ...
  ASSERT_EQ(a.pending_cells().size(), 1u);
  a.set_entry(st, x, 3, 3.0, 5.0, true);  // ... back to what was sent: pending entry removed
  EXPECT_TRUE(a.pending_cells().empty());
  EXPECT_TRUE(flush(a, st).empty());
}

TEST(AcbbaOutbound, NewerPendingEntryOverwritesOlder) {
  const Cell x{10, 10};
  RobotState st = make_state(kR, {0, 0}, {x});
  AcbbaAllocator a{cfg_b(3)};
  a.set_entry(st, x, 3, 3.0, 5.0, true);
  a.set_entry(st, x, 2, 4.0, 6.0, true);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, x, 2, 4.0, 6.0);
}

// ----------------------------------------------------------------------------------------------
// Bundle build, bids and can_claim (7.4, 7.5)

TEST(AcbbaBuild, BidIsFiveMinusManhattanAndCanBeNegative) {
  RobotState st = make_state(kR, {0, 0}, {{9, 9}});
  AcbbaAllocator a{cfg_b(3)};
  EXPECT_EQ(a.choose_goal(st), std::optional<Cell>(Cell{9, 9}));
  expect_entry(a, {9, 9}, kR, 5.0 - 18.0, 1.0);
}

TEST(AcbbaBuild, TieGoesToLowerCellNotEnumerationOrder) {
  // (8,4) is enumerated first (y-major) but (4,8) is the lower cell; both are 4 away.
  RobotState st = make_state(kR, {5, 5}, {{8, 4}, {4, 8}});
  AcbbaAllocator a{cfg_b(1)};
  EXPECT_EQ(a.choose_goal(st), std::optional<Cell>(Cell{4, 8}));
}

TEST(AcbbaBuild, InsertionTieGoesToLowerIndex) {
  // (1,1) and (2,0) are both 2 away: (1,1) wins (lower cell). Inserting (2,0) at k=0 or k=1 both cost
  // a detour of 2: the lower k (front) wins.
  RobotState st = make_state(kR, {0, 0}, {{1, 1}, {2, 0}});
  AcbbaAllocator a{cfg_b(2)};
  EXPECT_EQ(a.choose_goal(st), std::optional<Cell>(Cell{2, 0}));
  EXPECT_EQ(a.path(), (std::vector<Cell>{{2, 0}, {1, 1}}));
  expect_entry(a, {1, 1}, kR, 3.0, 1.0);
  expect_entry(a, {2, 0}, kR, 3.0, 2.0);
}

TEST(AcbbaBuild, StoredBidIsMarginalAtInsertionTime) {
  RobotState st = make_state(kR, {0, 0}, {{2, 0}, {5, 0}});
  AcbbaAllocator a{cfg_b(2)};
  a.choose_goal(st);
  expect_entry(a, {2, 0}, kR, 3.0, 1.0);
  expect_entry(a, {5, 0}, kR, 2.0, 2.0);  // detour 3 after (2,0)
  st.pos = {1, 0};                        // moving does not refresh bids
  st.current_goal = Cell{2, 0};
  a.choose_goal(st);
  expect_entry(a, {2, 0}, kR, 3.0, 1.0);
}

TEST(AcbbaBuild, CannotClaimAgainstHigherPeerBid) {
  RobotState st = make_state(kR, {0, 0}, {{3, 0}});
  AcbbaAllocator a{cfg_b(3)};
  a.set_entry(st, {3, 0}, 2, 2.5, 1.0, false);
  EXPECT_FALSE(a.choose_goal(st).has_value());
}

TEST(AcbbaBuild, ClaimsAgainstLowerPeerBid) {
  RobotState st = make_state(kR, {0, 0}, {{3, 0}});
  AcbbaAllocator a{cfg_b(3)};
  a.set_entry(st, {3, 0}, 0, 1.5, 1.0, false);
  EXPECT_EQ(a.choose_goal(st), std::optional<Cell>(Cell{3, 0}));
  expect_entry(a, {3, 0}, kR, 2.0, 1.0);
}

TEST(AcbbaBuild, EqualBidTieGoesToLowerRobotId) {
  RobotState st = make_state(kR, {0, 0}, {{3, 0}});
  AcbbaAllocator a{cfg_b(3)};
  a.set_entry(st, {3, 0}, 2, 2.0 + 1e-10, 1.0, false);  // within EPS, my id 1 < 2
  EXPECT_EQ(a.choose_goal(st), std::optional<Cell>(Cell{3, 0}));
  AcbbaAllocator b{cfg_b(3)};
  RobotState st2 = make_state(kR, {0, 0}, {{3, 0}});
  b.set_entry(st2, {3, 0}, 0, 2.0 - 1e-10, 1.0, false);  // within EPS, 0 < my id
  EXPECT_FALSE(b.choose_goal(st2).has_value());
}

TEST(AcbbaBuild, OwnEntryOutsidePathIsClaimable) {
  RobotState st = make_state(kR, {0, 0}, {{3, 0}});
  AcbbaAllocator a{cfg_b(3)};
  a.set_entry(st, {3, 0}, kR, 100.0, 7.0, false);
  EXPECT_EQ(a.choose_goal(st), std::optional<Cell>(Cell{3, 0}));
  expect_entry(a, {3, 0}, kR, 2.0, 1.0);
}

TEST(AcbbaBuild, LosingClaimOnOneCellFallsBackToNext) {
  RobotState st = make_state(kR, {0, 0}, {{3, 0}, {0, 6}});
  AcbbaAllocator a{cfg_b(1)};
  a.set_entry(st, {3, 0}, 0, 9.0, 1.0, false);
  EXPECT_EQ(a.choose_goal(st), std::optional<Cell>(Cell{0, 6}));
}

TEST(AcbbaBuild, BundleLengthOneClaimsOneCell) {
  RobotState st = make_state(kR, {0, 0}, {{2, 0}, {4, 0}, {6, 0}});
  AcbbaAllocator a{cfg_b(1)};
  EXPECT_EQ(a.bundle_length(), 1);
  EXPECT_EQ(a.choose_goal(st), std::optional<Cell>(Cell{2, 0}));
  EXPECT_EQ(a.path().size(), 1u);
  expect_entry(a, {4, 0}, std::nullopt, kNoBid, kNoTime);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].bundle_cells, (std::vector<Cell>{Cell{2, 0}}));
  // complete it: the next cell is claimed from the new position
  st.pos = {2, 0};
  st.searched.insert({2, 0});
  st.active.erase({2, 0});
  EXPECT_EQ(a.choose_goal(st), std::optional<Cell>(Cell{4, 0}));
  EXPECT_EQ(a.path().size(), 1u);
  expect_entry(a, {4, 0}, kR, 3.0, 2.0);
}

TEST(AcbbaBuild, BundleLongerThanTargetsClaimsAllAndStops) {
  RobotState st = make_state(kR, {0, 0}, {{2, 0}, {4, 0}, {6, 0}});
  AcbbaAllocator a{cfg_b(12)};
  EXPECT_EQ(a.choose_goal(st), std::optional<Cell>(Cell{2, 0}));
  EXPECT_EQ(a.path(), (std::vector<Cell>{{2, 0}, {4, 0}, {6, 0}}));
  EXPECT_EQ(a.bid_counter(), 3);
  auto out = flush(a, st);
  EXPECT_EQ(out.size(), 3u);
  for (auto& m : out) EXPECT_EQ(m.bundle_cells.size(), 3u);
}

TEST(AcbbaBuild, NoValidTasksGivesNoGoal) {
  RobotState st = make_state(kR, {0, 0}, {});
  AcbbaAllocator a{cfg_b(3)};
  EXPECT_FALSE(a.choose_goal(st).has_value());
  EXPECT_TRUE(flush(a, st).empty());
}

TEST(AcbbaBuild, CandidateLimitKeepsNearest) {
  AllocatorConfig c = cfg_b(3);
  c.max_candidate_cells = 1;
  RobotState st = make_state(kR, {0, 0}, {{9, 0}, {0, 4}});
  AcbbaAllocator a{c};
  a.choose_goal(st);
  EXPECT_EQ(a.path(), (std::vector<Cell>{Cell{0, 4}}));
}

// ----------------------------------------------------------------------------------------------
// Collision trigger (6): rising edge releases the whole path

TEST(AcbbaTrigger, RisingEdgeReleasesWholePathAndRebids) {
  RobotState st = make_state(kR, {0, 0}, {{2, 0}, {4, 0}});
  AcbbaAllocator a{cfg_b(2)};
  a.choose_goal(st);
  flush(a, st);
  ASSERT_EQ(a.bid_counter(), 2);
  st.collision_avoidance_active = true;
  a.choose_goal(st);
  EXPECT_TRUE(a.last_collision_active());
  EXPECT_EQ(a.bid_counter(), 4);  // released and re-claimed with new times
  expect_entry(a, {2, 0}, kR, 3.0, 3.0);
  expect_entry(a, {4, 0}, kR, 3.0, 4.0);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 2u);  // the releases were overwritten by the new claims
  expect_msg(out[0], kR, {2, 0}, kR, 3.0, 3.0);
  // still active at the next choose_goal: no new trigger
  a.choose_goal(st);
  EXPECT_EQ(a.bid_counter(), 4);
  // falls, then rises again: triggers again
  st.collision_avoidance_active = false;
  a.choose_goal(st);
  EXPECT_EQ(a.bid_counter(), 4);
  st.collision_avoidance_active = true;
  a.choose_goal(st);
  EXPECT_EQ(a.bid_counter(), 6);
}

TEST(AcbbaTrigger, InactiveFlagDoesNotRelease) {
  RobotState st = make_state(kR, {0, 0}, {{2, 0}});
  AcbbaAllocator a{cfg_b(2)};
  a.choose_goal(st);
  a.choose_goal(st);
  EXPECT_EQ(a.bid_counter(), 1);
  EXPECT_FALSE(a.last_collision_active());
}

// ----------------------------------------------------------------------------------------------
// Stall recovery (7.9)

TEST(AcbbaStall, ResetClearsTablesPathCounterAndSentButKeepsCollisionFlag) {
  const Cell p{2, 0}, x{10, 10};
  RobotState st = make_state(kR, {0, 0}, {p, x});
  AcbbaAllocator a{cfg_b(1)};
  a.set_entry(st, x, 2, 100.0, 3.0, false);
  st.collision_avoidance_active = true;
  a.choose_goal(st);
  auto first = flush(a, st);
  ASSERT_EQ(first.size(), 1u);
  expect_msg(first[0], kR, p, kR, 3.0, 1.0);
  a.set_entry(st, x, 3, 100.0, 4.0, true);  // something pending
  EXPECT_TRUE(a.recover_stalled(st));
  EXPECT_TRUE(a.path().empty());
  EXPECT_EQ(a.bid_counter(), 0);
  EXPECT_FALSE(a.pending_snapshot());
  EXPECT_TRUE(a.pending_cells().empty());
  expect_entry(a, x, std::nullopt, kNoBid, kNoTime);
  expect_entry(a, p, std::nullopt, kNoBid, kNoTime);
  EXPECT_TRUE(a.last_collision_active());
  // The re-claim has the same signature as before (time restarts at 1) but last_sent was reset.
  a.choose_goal(st);
  expect_entry(a, p, kR, 3.0, 1.0);
  auto out = flush(a, st);
  ASSERT_EQ(out.size(), 1u);
  expect_msg(out[0], kR, p, kR, 3.0, 1.0);
}

TEST(AcbbaStall, NameAndFactoryConfig) {
  AcbbaAllocator a{cfg_b(5)};
  EXPECT_EQ(a.name(), "ACBBA");
  EXPECT_EQ(a.bundle_length(), 5);
  auto m = make_allocator(cfg_b(5));
  EXPECT_EQ(m->name(), "ACBBA");
}

}  // namespace
}  // namespace mrtb
