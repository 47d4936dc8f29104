// Unit tests of the ACBBA allocator's decision rules (model.md §9, 6, 12), on receive: the decision
// table A1-D4, the receive pre-steps and the bundle list (path repair, outbound, build, trigger and stall
// are in test_acbba_build.cpp). Robot states are built by hand; the allocator's hooks are called directly
// with crafted payloads.
#include <gtest/gtest.h>

#include <optional>
#include <vector>

#include "acbba_test_util.hpp"
#include "mrtb/robot/acbba.hpp"

namespace mrtb {
namespace {

using namespace test;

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

}  // namespace
}  // namespace mrtb
