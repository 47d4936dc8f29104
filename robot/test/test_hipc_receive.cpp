// Unit tests of the HIPC decision rules (model.md §11, 6, 12), on receive: the receive rules, prediction
// quality and stall recovery (planning is in test_hipc_plan.cpp). Every test builds a RobotState by hand
// and calls the allocator's hooks directly.
#include <gtest/gtest.h>

#include <vector>

#include "hipc_test_util.hpp"
#include "mrtb/robot/allocator.hpp"
#include "mrtb/robot/hipc.hpp"

namespace mrtb {
namespace {

using namespace test;

// ------------------------------------------------------------------ 9.8 receive

TEST(HipcReceive, BundleListClearsSenderClaimsNotInIt) {
  auto s = make_state(0, 2, {0, 0}, {{5, 5}, {6, 6}, {7, 7}});
  HipcAllocator a(cfg_b(3));
  a.receive(s, 1, claim(1, {5, 5}, 1.0, 1.0, 0, {{5, 5}, {6, 6}}));
  a.receive(s, 1, claim(1, {6, 6}, 1.0, 2.0, 1, {{5, 5}, {6, 6}}));
  EXPECT_EQ(a.entry({5, 5}).winner, 1);
  EXPECT_EQ(a.entry({6, 6}).winner, 1);
  a.receive(s, 1, claim(1, {7, 7}, 1.0, 3.0, 0, {{7, 7}}));
  EXPECT_FALSE(a.entry({5, 5}).winner);
  EXPECT_FALSE(a.entry({6, 6}).winner);
  EXPECT_EQ(a.entry({7, 7}).winner, 1);
}

TEST(HipcReceive, ReleaseMessageClearsAllSenderClaims) {
  auto s = make_state(0, 3, {0, 0}, {{5, 5}, {6, 6}});
  HipcAllocator a(cfg_b(3));
  a.receive(s, 1, claim(1, {5, 5}, 1.0, 1.0, 0, {{5, 5}, {6, 6}}));
  a.receive(s, 1, claim(1, {6, 6}, 1.0, 2.0, 1, {{5, 5}, {6, 6}}));
  a.receive(s, 2, claim(2, {0, 0}, 1.0, 1.0, 0, {{0, 0}}));  // out-of-table noise from another peer
  a.receive(s, 1, release(1, {6, 6}, 3.0));
  EXPECT_FALSE(a.entry({5, 5}).winner);
  EXPECT_FALSE(a.entry({6, 6}).winner);
}

TEST(HipcReceive, HigherBidTakesMyCellAndSyncsGoal) {
  auto s = make_state(0, 2, {0, 0}, {{0, 4}});
  HipcAllocator a(cfg_b(3));
  s.current_goal = a.choose_goal(s);
  ASSERT_EQ(a.path(), (Cells{{0, 4}}));
  a.receive(s, 1, claim(1, {0, 4}, 2.0, 1.0, 0, {{0, 4}}));
  EXPECT_EQ(a.entry({0, 4}).winner, 1);
  EXPECT_TRUE(a.path().empty());
  EXPECT_FALSE(s.current_goal);
  EXPECT_EQ(a.pending_releases(), (Cells{{0, 4}}));
}

TEST(HipcReceive, LowerBidDoesNotTakeMyCell) {
  auto s = make_state(0, 2, {0, 0}, {{0, 4}});
  HipcAllocator a(cfg_b(3));
  s.current_goal = a.choose_goal(s);
  a.receive(s, 1, claim(1, {0, 4}, 0.5, 9.0, 0, {{0, 4}}));
  EXPECT_EQ(a.entry({0, 4}).winner, 0);
  EXPECT_EQ(a.path(), (Cells{{0, 4}}));
  EXPECT_TRUE(s.current_goal);
}

TEST(HipcReceive, EqualBidLowerIdWinsHigherIdLoses) {
  // I am robot 1 with bid 1 on (0,4): robot 0's equal bid wins, robot 2's does not.
  auto s = make_state(1, 3, {0, 0}, {{0, 4}});
  HipcAllocator a(cfg_b(3));
  s.current_goal = a.choose_goal(s);
  a.receive(s, 2, claim(2, {0, 4}, 1.0, 5.0, 0, {{0, 4}}));
  EXPECT_EQ(a.entry({0, 4}).winner, 1);
  a.receive(s, 0, claim(0, {0, 4}, 1.0, 5.0, 0, {{0, 4}}));
  EXPECT_EQ(a.entry({0, 4}).winner, 0);
  EXPECT_TRUE(a.path().empty());
  EXPECT_FALSE(s.current_goal);
}

TEST(HipcReceive, EqualBidOnUnclaimedCellIsTaken) {
  auto s = make_state(0, 3, {0, 0}, {{0, 4}});
  HipcAllocator a(cfg_b(3));
  a.receive(s, 2, claim(2, {0, 4}, kNoBid, 1.0, 0, {{0, 4}}));
  EXPECT_EQ(a.entry({0, 4}).winner, 2);
}

TEST(HipcReceive, SameSenderRuleUsesTimestampNotBid) {
  auto s = make_state(0, 2, {0, 0}, {{0, 4}});
  HipcAllocator a(cfg_b(3));
  a.receive(s, 1, claim(1, {0, 4}, 3.0, 5.0, 0, {{0, 4}}));
  a.receive(s, 1, claim(1, {0, 4}, 4.0, 4.0, 0, {{0, 4}}));  // older time, higher bid: ignored
  EXPECT_DOUBLE_EQ(a.entry({0, 4}).bid, 3.0);
  a.receive(s, 1, claim(1, {0, 4}, -2.0, 5.0, 0, {{0, 4}}));  // same time, lower bid: accepted
  EXPECT_DOUBLE_EQ(a.entry({0, 4}).bid, -2.0);
  a.receive(s, 1, claim(1, {0, 4}, -7.0, 6.0, 0, {{0, 4}}));
  EXPECT_DOUBLE_EQ(a.entry({0, 4}).bid, -7.0);
  EXPECT_DOUBLE_EQ(a.entry({0, 4}).time, 6.0);
}

TEST(HipcReceive, InvalidCellClearsEntryRepairsAndSyncsGoal) {
  auto s = make_state(0, 2, {0, 0}, {{0, 4}, {0, 6}});
  HipcAllocator a(cfg_b(3));
  s.current_goal = a.choose_goal(s);
  ASSERT_EQ(a.path(), (Cells{{0, 4}, {0, 6}}));
  s.temp_invalid_until.push_back({{0, 4}, 99.0});  // I quarantined (0,4)
  a.receive(s, 1, claim(1, {0, 4}, -9.0, 1.0, 0, {{0, 4}}));
  EXPECT_FALSE(a.entry({0, 4}).winner);
  EXPECT_TRUE(a.path().empty());
  EXPECT_FALSE(s.current_goal);
  EXPECT_EQ(a.pending_releases(), (Cells{{0, 4}, {0, 6}}));
}

TEST(HipcReceive, ReleaseOfDoneCellClearsEvenThirdPartyClaim) {
  auto s = make_state(0, 3, {0, 0}, {{0, 4}});
  HipcAllocator a(cfg_b(3));
  a.receive(s, 2, claim(2, {0, 4}, 1.0, 1.0, 0, {{0, 4}}));
  ASSERT_EQ(a.entry({0, 4}).winner, 2);
  s.active.erase({0, 4});
  a.receive(s, 1, release(1, {0, 4}, 2.0));  // invalid for me: the entry is wiped whoever won it
  EXPECT_FALSE(a.entry({0, 4}).winner);
}

TEST(HipcReceive, OutOfBoundsCellStopsAfterBundleClear) {
  auto s = make_state(0, 2, {0, 0}, {{0, 4}});
  HipcAllocator a(cfg_b(3));
  a.receive(s, 1, claim(1, {0, 4}, 1.0, 1.0, 0, {{0, 4}}));
  a.receive(s, 1, claim(1, {40, 4}, 9.0, 2.0, 0, {{40, 4}}));
  EXPECT_FALSE(a.entry({0, 4}).winner);
}

// ------------------------------------------------------------------ prediction quality

// Sets up me (0) and peer 1 so that my team plan predicts peer 1's first task = (10,2).
struct PredFixture {
  RobotState s = make_state(0, 2, {0, 0}, {{10, 2}, {10, 8}, {1, 0}, {2, 0}, {3, 0}, {4, 0}});
  HipcAllocator a{cfg_b(1)};
  PredFixture() {
    s.peer_positions[1] = Cell{10, 0};
    a.choose_goal(s);
  }
};

TEST(HipcPrediction, GoodPredictionDecrementsBadPrediction_Increments) {
  PredFixture f;
  ASSERT_EQ(f.a.predicted_first(1), (Cell{10, 2}));
  f.a.receive(f.s, 1, claim(1, {10, 8}, 1.0, 1.0, 0, {{10, 8}}));
  EXPECT_EQ(f.a.bad_count(1), 1);
  f.a.receive(f.s, 1, claim(1, {10, 2}, 1.0, 2.0, 0, {{10, 2}}));
  EXPECT_EQ(f.a.bad_count(1), 0);
  f.a.receive(f.s, 1, claim(1, {10, 2}, 1.0, 3.0, 0, {{10, 2}, {10, 8}}));
  EXPECT_EQ(f.a.bad_count(1), 0);  // floor at 0
}

TEST(HipcPrediction, SameSnapshotScoredOnce) {
  PredFixture f;
  Cells bundle{{10, 8}, {10, 2}};
  f.a.receive(f.s, 1, claim(1, {10, 8}, 1.0, 1.0, 0, bundle));
  f.a.receive(f.s, 1, claim(1, {10, 2}, 1.0, 2.0, 1, bundle));
  EXPECT_EQ(f.a.bad_count(1), 1);
}

TEST(HipcPrediction, ReleaseMessagesAreNotScored) {
  PredFixture f;
  f.a.receive(f.s, 1, release(1, {10, 8}, 1.0));
  f.a.receive(f.s, 1, release(1, {3, 0}, 2.0));
  EXPECT_EQ(f.a.bad_count(1), 0);
}

TEST(HipcPrediction, OrderZeroFallbackWithoutBundleList) {
  PredFixture f;
  HipcEntry m = claim(1, {10, 8}, 1.0, 1.0, 0, {});
  m.has_bundle = false;
  f.a.receive(f.s, 1, m);
  EXPECT_EQ(f.a.bad_count(1), 1);
  m.order = 1;
  m.cell = {10, 2};
  f.a.receive(f.s, 1, m);  // order != 0: nothing checked
  EXPECT_EQ(f.a.bad_count(1), 1);
}

TEST(HipcPrediction, NoPredictionNoScore) {
  auto s = make_state(0, 2, {0, 0}, {{10, 2}});
  HipcAllocator a(cfg_b(1));
  a.receive(s, 1, claim(1, {10, 2}, 1.0, 1.0, 0, {{10, 2}}));
  EXPECT_EQ(a.bad_count(1), 0);
}

TEST(HipcPrediction, ThreeWrongPredictionsDropPeerAndGoodOnesRecoverIt) {
  PredFixture f;
  ASSERT_EQ(f.a.team_plan()[1], (Cells{{10, 2}}));
  f.a.receive(f.s, 1, claim(1, {10, 8}, 1.0, 1.0, 0, {{10, 8}}));
  f.a.receive(f.s, 1, claim(1, {3, 0}, 1.0, 2.0, 0, {{3, 0}}));
  f.a.receive(f.s, 1, claim(1, {4, 0}, 1.0, 3.0, 0, {{4, 0}}));
  EXPECT_EQ(f.a.bad_count(1), 3);
  // dropped: no team plan, no prediction; its claim on (4,0) becomes a hard constraint
  f.a.choose_goal(f.s);
  EXPECT_TRUE(f.a.team_plan()[1].empty());
  EXPECT_FALSE(f.a.predicted_first(1));
  EXPECT_EQ(f.a.team_plan()[0].size(), 1u);
  // while dropped, nothing can be scored
  f.a.receive(f.s, 1, claim(1, {10, 2}, 1.0, 4.0, 0, {{10, 2}}));
  EXPECT_EQ(f.a.bad_count(1), 3);
}

TEST(HipcPrediction, GoodPredictionBeforeNextBuildBringsPeerBack) {
  PredFixture f;
  f.a.receive(f.s, 1, claim(1, {10, 8}, 1.0, 1.0, 0, {{10, 8}}));
  f.a.receive(f.s, 1, claim(1, {3, 0}, 1.0, 2.0, 0, {{3, 0}}));
  f.a.receive(f.s, 1, claim(1, {4, 0}, 1.0, 3.0, 0, {{4, 0}}));
  ASSERT_EQ(f.a.bad_count(1), 3);
  // the prediction from the last build still stands: a correct snapshot recovers one step
  f.a.receive(f.s, 1, claim(1, {10, 2}, 1.0, 4.0, 0, {{10, 2}}));
  EXPECT_EQ(f.a.bad_count(1), 2);
  f.a.choose_goal(f.s);
  EXPECT_FALSE(f.a.team_plan()[1].empty());
  EXPECT_TRUE(f.a.predicted_first(1));
}

// ------------------------------------------------------------------ 9.9 stall recovery

TEST(HipcStall, MarkPeersMarksLivePeersAndResetsPlanState) {
  auto s = make_state(0, 3, {0, 0}, {{0, 2}, {0, 4}, {9, 9}});
  s.peer_positions[1] = Cell{18, 18};
  HipcAllocator a(cfg_b(3, HipcStallRecovery::MarkPeers));
  a.choose_goal(s);
  flush(a, s);
  a.receive(s, 2, claim(2, {9, 9}, 9.0, 1.0, 0, {{9, 9}}));
  s.active.erase({0, 2});  // makes (0,2),(0,4) pending releases at the next choose_goal ...
  a.choose_goal(s);
  // ... and make sure there are some left before the recovery
  s.temp_invalid_until.push_back({{0, 4}, 1e9});
  a.choose_goal(s);
  ASSERT_FALSE(a.pending_releases().empty());
  auto releases = a.pending_releases();
  a.set_bad_count(1, 1);
  EXPECT_TRUE(a.recover_stalled(s));
  EXPECT_EQ(a.bad_count(1), 3);               // live peer marked
  EXPECT_EQ(a.bad_count(2), 0);               // peer 2 has no live position
  EXPECT_EQ(a.pending_releases(), releases);  // survive
  EXPECT_TRUE(a.path().empty());
  EXPECT_EQ(a.bid_counter(), 0);
  EXPECT_FALSE(a.entry({9, 9}).winner);
  EXPECT_FALSE(a.pending_snapshot());
  EXPECT_FALSE(a.predicted_first(1));
}

TEST(HipcStall, MarkPeersKeepsHigherBadCount) {
  auto s = make_state(0, 2, {0, 0}, {{0, 2}});
  s.peer_positions[1] = Cell{18, 18};
  HipcAllocator a(cfg_b(3, HipcStallRecovery::MarkPeers));
  a.choose_goal(s);
  a.set_bad_count(1, 5);
  a.recover_stalled(s);
  EXPECT_EQ(a.bad_count(1), 5);
}

TEST(HipcStall, MarkPeersDropsPeerFromTeamAfterRecovery) {
  // I am robot 1; peer 0 is equally near -> predicted to take the target, I stall.
  auto s = make_state(1, 2, {5, 3}, {{5, 5}});
  s.peer_positions[0] = Cell{5, 7};
  HipcAllocator a(cfg_b(3, HipcStallRecovery::MarkPeers));
  EXPECT_FALSE(a.choose_goal(s));
  EXPECT_TRUE(a.recover_stalled(s));
  auto g = a.choose_goal(s);
  ASSERT_TRUE(g);
  EXPECT_EQ(*g, (Cell{5, 5}));
  EXPECT_DOUBLE_EQ(a.entry({5, 5}).time, 1.0);  // bid counter restarted
}

TEST(HipcStall, ResetOnlyKeepsPeersPredictable) {
  auto s = make_state(1, 2, {5, 3}, {{5, 5}});
  s.peer_positions[0] = Cell{5, 7};
  HipcAllocator a(cfg_b(3, HipcStallRecovery::ResetOnly));
  EXPECT_FALSE(a.choose_goal(s));
  a.set_bad_count(0, 1);
  EXPECT_TRUE(a.recover_stalled(s));
  EXPECT_EQ(a.bad_count(0), 1);    // not marked, but kept
  EXPECT_FALSE(a.choose_goal(s));  // peer 0 still predicted to take the target
  EXPECT_EQ(a.predicted_first(0), (Cell{5, 5}));
}

TEST(HipcStall, ResetOnlyResetsPlanStateButKeepsPendingReleases) {
  auto s = make_state(0, 2, {0, 0}, {{0, 2}, {0, 4}});
  HipcAllocator a(cfg_b(3, HipcStallRecovery::ResetOnly));
  a.choose_goal(s);
  flush(a, s);
  s.temp_invalid_until.push_back({{0, 2}, 1e9});
  s.temp_invalid_until.push_back({{0, 4}, 1e9});
  a.choose_goal(s);
  ASSERT_EQ(a.pending_releases(), (Cells{{0, 2}, {0, 4}}));
  EXPECT_TRUE(a.recover_stalled(s));
  EXPECT_EQ(a.pending_releases(), (Cells{{0, 2}, {0, 4}}));
  EXPECT_EQ(a.bid_counter(), 0);
  EXPECT_FALSE(a.pending_snapshot());
  EXPECT_TRUE(a.path().empty());
}

}  // namespace
}  // namespace mrtb
