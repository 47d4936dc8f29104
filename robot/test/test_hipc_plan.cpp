// Unit tests of the HIPC decision rules (model.md §11, 6, 12), for planning: basics, team prediction,
// keep / claim, releases and outbound (receive, prediction quality and stall recovery are in
// test_hipc_receive.cpp). Every test builds a RobotState by hand and calls the allocator's hooks directly.
#include <gtest/gtest.h>

#include <vector>

#include "hipc_test_util.hpp"
#include "mrtb/robot/allocator.hpp"
#include "mrtb/robot/hipc.hpp"

namespace mrtb {
namespace {

using namespace test;

// ------------------------------------------------------------------ basics

TEST(HipcBasics, FactoryBuildsHipcWithName) {
  auto a = make_allocator(cfg_b(4));
  ASSERT_NE(dynamic_cast<HipcAllocator*>(a.get()), nullptr);
  EXPECT_EQ(a->name(), "HIPC");
  EXPECT_EQ(dynamic_cast<HipcAllocator*>(a.get())->bundle_length(), 4);
}

TEST(HipcBasics, SoloRobotClaimsNearestChainWithPrefixBidsAndCounterTimes) {
  auto s = make_state(0, 1, {0, 0}, {{0, 6}, {0, 2}, {0, 4}, {9, 9}});
  HipcAllocator a(cfg_b(3));
  auto g = a.choose_goal(s);
  ASSERT_TRUE(g);
  EXPECT_EQ(*g, (Cell{0, 2}));
  EXPECT_EQ(a.path(), (Cells{{0, 2}, {0, 4}, {0, 6}}));
  // bid = 5 - marginal route increase along the claimed prefix; time = ++bid_counter
  EXPECT_DOUBLE_EQ(a.entry({0, 2}).bid, 3.0);
  EXPECT_DOUBLE_EQ(a.entry({0, 4}).bid, 3.0);
  EXPECT_DOUBLE_EQ(a.entry({0, 6}).bid, 3.0);
  EXPECT_DOUBLE_EQ(a.entry({0, 2}).time, 1.0);
  EXPECT_DOUBLE_EQ(a.entry({0, 4}).time, 2.0);
  EXPECT_DOUBLE_EQ(a.entry({0, 6}).time, 3.0);
  EXPECT_EQ(a.entry({0, 6}).winner, 0);
  EXPECT_FALSE(a.entry({9, 9}).winner);
  EXPECT_EQ(a.bid_counter(), 3);
}

TEST(HipcBasics, BundleLengthOneKeepsSingleCell) {
  auto s = make_state(0, 1, {0, 0}, {{0, 2}, {0, 4}, {0, 6}});
  HipcAllocator a(cfg_b(1));
  auto g = a.choose_goal(s);
  ASSERT_TRUE(g);
  EXPECT_EQ(*g, (Cell{0, 2}));
  EXPECT_EQ(a.path(), (Cells{{0, 2}}));
  auto msgs = flush(a, s);
  ASSERT_EQ(msgs.size(), 1u);
  EXPECT_EQ(msgs[0].bundle_cells, (Cells{{0, 2}}));
}

TEST(HipcBasics, BundleLongerThanTargetsClaimsEveryTarget) {
  auto s = make_state(0, 1, {0, 0}, {{3, 0}, {0, 2}, {1, 1}});
  HipcAllocator a(cfg_b(12));
  a.choose_goal(s);
  // greedy from endpoints: (1,1) d2 [tie with (0,2) -> lexicographically smaller cell (0,2)]
  EXPECT_EQ(a.path().size(), 3u);
  EXPECT_EQ(a.path()[0], (Cell{0, 2}));
  EXPECT_EQ(a.path()[1], (Cell{1, 1}));
  EXPECT_EQ(a.path()[2], (Cell{3, 0}));
}

TEST(HipcBasics, BundleLongerThanTargetsSplitsAcrossTeam) {
  auto s = make_state(0, 2, {0, 0}, {{0, 2}, {0, 4}, {18, 16}, {18, 14}});
  s.peer_positions[1] = Cell{18, 18};
  HipcAllocator a(cfg_b(12));
  a.choose_goal(s);
  EXPECT_EQ(a.path(), (Cells{{0, 2}, {0, 4}}));
  EXPECT_EQ(a.team_plan()[1], (Cells{{18, 16}, {18, 14}}));
  EXPECT_EQ(a.predicted_first(1), (Cell{18, 16}));
}

// team_size * B is 64-bit (in int a huge B overflows: undefined behaviour, in practice one greedy step
// and so a different plan): a huge B plans exactly like any B longer than the targets.
TEST(HipcBasics, HugeBundleLengthDoesNotOverflowTheTeamProduct) {
  auto s = make_state(0, 2, {0, 0}, {{0, 2}, {0, 4}, {18, 16}, {18, 14}});
  s.peer_positions[1] = Cell{18, 18};
  HipcAllocator a(cfg_b(1500000000));  // 2 * 1.5e9 > INT_MAX
  a.choose_goal(s);
  EXPECT_EQ(a.path(), (Cells{{0, 2}, {0, 4}}));
  EXPECT_EQ(a.team_plan()[1], (Cells{{18, 16}, {18, 14}}));
}

// ------------------------------------------------------------------ 9.5 team prediction

TEST(HipcTeam, EachMemberCappedAtB) {
  // Both robots sit in the same corner; without the cap robot 0 would take everything.
  auto s = make_state(0, 2, {0, 0}, {{0, 1}, {0, 2}, {0, 3}, {0, 4}, {0, 5}});
  s.peer_positions[1] = Cell{1, 0};
  HipcAllocator a(cfg_b(2));
  a.choose_goal(s);
  EXPECT_EQ(a.team_plan()[0].size(), 2u);
  EXPECT_EQ(a.team_plan()[1].size(), 2u);
  EXPECT_EQ(a.path().size(), 2u);
  // five targets, 2 members x B=2 -> one stays unassigned
  int assigned = int(a.team_plan()[0].size() + a.team_plan()[1].size());
  EXPECT_EQ(assigned, 4);
}

TEST(HipcTeam, OutsiderClaimIsHardConstraint) {
  // peer 2 never sent a state -> outsider; its claim (even with a terrible bid) must be respected.
  auto s = make_state(0, 3, {0, 0}, {{0, 1}, {0, 5}});
  HipcAllocator a(cfg_b(3));
  a.receive(s, 2, claim(2, {0, 1}, -50.0, 1.0, 0, {{0, 1}}));
  ASSERT_EQ(a.entry({0, 1}).winner, 2);
  a.choose_goal(s);
  EXPECT_EQ(a.path(), (Cells{{0, 5}}));
  EXPECT_EQ(a.entry({0, 1}).winner, 2);
}

TEST(HipcTeam, DroppedPeerClaimIsHardConstraint) {
  auto s = make_state(0, 2, {0, 0}, {{0, 1}, {0, 5}});
  s.peer_positions[1] = Cell{18, 18};
  HipcAllocator a(cfg_b(3));
  a.receive(s, 1, claim(1, {0, 1}, -50.0, 1.0, 0, {{0, 1}}));
  a.set_bad_count(1, 3);
  a.choose_goal(s);
  EXPECT_EQ(a.path(), (Cells{{0, 5}}));
  EXPECT_TRUE(a.team_plan()[1].empty());
  EXPECT_FALSE(a.predicted_first(1));
}

TEST(HipcTeam, InTeamPeerWeakClaimCanBeTaken) {
  // same as above but peer 1 is predictable: its weak claim is no hard constraint
  auto s = make_state(0, 2, {0, 0}, {{0, 1}, {0, 5}});
  s.peer_positions[1] = Cell{18, 18};
  HipcAllocator a(cfg_b(3));
  a.receive(s, 1, claim(1, {0, 1}, -50.0, 1.0, 0, {{0, 1}}));
  a.choose_goal(s);
  EXPECT_EQ(a.path().front(), (Cell{0, 1}));
  EXPECT_EQ(a.entry({0, 1}).winner, 0);
}

TEST(HipcTeam, StrongerBidderKeepsItsClaim) {
  // A=(0,2): my score 3 < peer 1's bid 4 -> I may not take it; peer 1 (the winner) may.
  auto s = make_state(0, 2, {0, 0}, {{0, 2}, {0, 5}});
  s.peer_positions[1] = Cell{10, 10};
  HipcAllocator a(cfg_b(1));
  a.receive(s, 1, claim(1, {0, 2}, 4.0, 1.0, 0, {{0, 2}}));
  a.choose_goal(s);
  EXPECT_EQ(a.path(), (Cells{{0, 5}}));
  EXPECT_EQ(a.team_plan()[1], (Cells{{0, 2}}));
  EXPECT_EQ(a.predicted_first(1), (Cell{0, 2}));
}

TEST(HipcTeam, EqualScoreMayChallengeKnownBid) {
  // my score 3 == bid 3 (not < bid - EPS) -> allowed; can_claim tie -> lower id (me, 0) wins
  auto s = make_state(0, 2, {0, 0}, {{0, 2}, {0, 5}});
  s.peer_positions[1] = Cell{10, 10};
  HipcAllocator a(cfg_b(1));
  a.receive(s, 1, claim(1, {0, 2}, 3.0, 1.0, 0, {{0, 2}}));
  a.choose_goal(s);
  EXPECT_EQ(a.path(), (Cells{{0, 2}}));
  EXPECT_EQ(a.entry({0, 2}).winner, 0);
}

TEST(HipcTeam, ScoreTieGoesToSmallerCellForSameRobot) {
  // (5,7) and (7,5) both score 3 for me; (5,7) < (7,5). Then peer 1 gets (7,5) (score 3 > my 1).
  auto s = make_state(0, 2, {5, 5}, {{7, 5}, {5, 7}});
  s.peer_positions[1] = Cell{5, 5};
  HipcAllocator a(cfg_b(3));
  a.choose_goal(s);
  EXPECT_EQ(a.path(), (Cells{{5, 7}}));
  EXPECT_EQ(a.predicted_first(1), (Cell{7, 5}));
}

TEST(HipcTeam, ScoreTieGoesToSmallerRobotId) {
  // I am robot 1; peer 0 is equally far from the only target -> peer 0 is predicted to take it.
  auto s = make_state(1, 2, {5, 3}, {{5, 5}});
  s.peer_positions[0] = Cell{5, 7};
  HipcAllocator a(cfg_b(3));
  auto g = a.choose_goal(s);
  EXPECT_FALSE(g);
  EXPECT_TRUE(a.path().empty());
  EXPECT_EQ(a.predicted_first(0), (Cell{5, 5}));
}

TEST(HipcTeam, RobotIdBeatsCellInTieOrder) {
  // Ties compare (robot id, cell), robot id first. Y=(5,5) is 2 from robot 0, X=(5,3) is 2 from me
  // (robot 1) and 2 from Y. Id-first: robot 0 takes Y, then X from Y (tie with me -> robot 0 again).
  // A cell-first order would have given me X.
  auto s = make_state(1, 2, {3, 3}, {{5, 5}, {5, 3}});
  s.peer_positions[0] = Cell{5, 7};
  HipcAllocator a(cfg_b(2));
  EXPECT_FALSE(a.choose_goal(s));
  EXPECT_EQ(a.team_plan()[0], (Cells{{5, 5}, {5, 3}}));
  EXPECT_TRUE(a.path().empty());
}

TEST(HipcTeam, PeerUsesEndpointOfItsOwnPlan) {
  // peer 1 chains (10,2) -> (10,4); my plan takes only what the team leaves me.
  auto s = make_state(0, 2, {0, 0}, {{10, 2}, {10, 4}, {1, 0}});
  s.peer_positions[1] = Cell{10, 0};
  HipcAllocator a(cfg_b(3));
  a.choose_goal(s);
  EXPECT_EQ(a.path(), (Cells{{1, 0}}));
  EXPECT_EQ(a.team_plan()[1], (Cells{{10, 2}, {10, 4}}));
}

TEST(HipcTeam, UsesPlanningViewNotLivePositions) {
  auto s = make_state(1, 2, {5, 3}, {{5, 5}});
  s.peer_positions[0] = Cell{18, 18};  // live: far away
  PeerMap view(2);
  view[0] = Cell{5, 7};  // view P: equally close, lower id -> wins the tie
  s.peer_view = &view;
  HipcAllocator a(cfg_b(3));
  EXPECT_FALSE(a.choose_goal(s));
  s.peer_view = nullptr;
  HipcAllocator b(cfg_b(3));
  EXPECT_TRUE(b.choose_goal(s));
}

// ------------------------------------------------------------------ 9.6 keep / claim

TEST(HipcClaim, UnchangedPlanKeepsBidsTimesAndSendsNothing) {
  auto s = make_state(0, 1, {0, 0}, {{0, 2}, {0, 4}});
  HipcAllocator a(cfg_b(3));
  a.choose_goal(s);
  auto first = flush(a, s);
  EXPECT_EQ(first.size(), 2u);
  EXPECT_EQ(a.bid_counter(), 2);
  a.choose_goal(s);
  EXPECT_EQ(a.bid_counter(), 2);
  EXPECT_FALSE(a.pending_snapshot());
  EXPECT_DOUBLE_EQ(a.entry({0, 2}).time, 1.0);
  EXPECT_TRUE(flush(a, s).empty());
}

TEST(HipcClaim, ChangedPlanReclaimsWithNewTimesAndReleasesDroppedCells) {
  auto s = make_state(0, 2, {0, 0}, {{0, 2}, {0, 4}});
  HipcAllocator a(cfg_b(3));
  a.choose_goal(s);
  ASSERT_EQ(a.path(), (Cells{{0, 2}, {0, 4}}));
  flush(a, s);
  // peer 1 appears right next to (0,4): the team plan gives it (0,4)
  s.peer_positions[1] = Cell{0, 5};
  a.choose_goal(s);
  EXPECT_EQ(a.path(), (Cells{{0, 2}}));
  EXPECT_DOUBLE_EQ(a.entry({0, 2}).time, 3.0);  // re-claimed
  EXPECT_FALSE(a.entry({0, 4}).winner);
  EXPECT_EQ(a.pending_releases(), (Cells{{0, 4}}));
  auto msgs = flush(a, s);
  ASSERT_EQ(msgs.size(), 1u);  // path non-empty: claims only, the release is implicit
  EXPECT_EQ(msgs[0].cell, (Cell{0, 2}));
  EXPECT_EQ(msgs[0].bundle_cells, (Cells{{0, 2}}));
  EXPECT_TRUE(a.pending_releases().empty());
}

TEST(HipcClaim, CanClaimRejectsTieWithLowerIdWinnerAndBidsFollowClaimedPrefix) {
  // I am robot 1. Peer 0 (in the team, far away) holds A=(0,2) with bid 3. My team score for A is 3
  // (allowed by 9.5), but can_claim's tie goes to the lower id (0). B=(0,4) is then bid from my
  // position (the claimed prefix is empty): 5 - 4 = 1.
  auto s = make_state(1, 2, {0, 0}, {{0, 2}, {0, 4}});
  s.peer_positions[0] = Cell{18, 18};
  HipcAllocator a(cfg_b(2));
  a.receive(s, 0, claim(0, {0, 2}, 3.0, 1.0, 0, {{0, 2}}));
  auto g = a.choose_goal(s);
  EXPECT_EQ(a.team_plan()[1], (Cells{{0, 2}, {0, 4}}));
  ASSERT_TRUE(g);
  EXPECT_EQ(*g, (Cell{0, 4}));
  EXPECT_EQ(a.path(), (Cells{{0, 4}}));
  EXPECT_DOUBLE_EQ(a.entry({0, 4}).bid, 1.0);
  EXPECT_EQ(a.entry({0, 2}).winner, 0);
}

TEST(HipcClaim, CanClaimAcceptsHigherBid) {
  auto s = make_state(1, 2, {0, 0}, {{0, 2}});
  s.peer_positions[0] = Cell{18, 18};
  HipcAllocator a(cfg_b(2));
  a.receive(s, 0, claim(0, {0, 2}, 2.0, 1.0, 0, {{0, 2}}));
  a.choose_goal(s);
  EXPECT_EQ(a.path(), (Cells{{0, 2}}));
  EXPECT_EQ(a.entry({0, 2}).winner, 1);
  EXPECT_DOUBLE_EQ(a.entry({0, 2}).bid, 3.0);
}

// ------------------------------------------------------------------ releases / outbound

TEST(HipcRelease, CompletingGoalReleasesWholePathThenReclaims) {
  auto s = make_state(0, 1, {0, 0}, {{0, 2}, {0, 4}, {0, 6}});
  HipcAllocator a(cfg_b(3));
  a.choose_goal(s);
  flush(a, s);
  s.pos = {0, 2};
  s.searched.insert({0, 2});
  s.active.erase({0, 2});
  a.choose_goal(s);
  EXPECT_EQ(a.path(), (Cells{{0, 4}, {0, 6}}));
  EXPECT_EQ(a.pending_releases(), (Cells{{0, 2}, {0, 4}, {0, 6}}));
  EXPECT_DOUBLE_EQ(a.entry({0, 4}).time, 4.0);
  auto msgs = flush(a, s);
  ASSERT_EQ(msgs.size(), 2u);
  for (auto& m : msgs) {
    EXPECT_FALSE(m.removed);
    EXPECT_EQ(m.winner, 0);
  }
  EXPECT_EQ(msgs[0].order, 0);
  EXPECT_EQ(msgs[1].order, 1);
  EXPECT_EQ(msgs[1].bundle_cells, (Cells{{0, 4}, {0, 6}}));
  EXPECT_TRUE(a.pending_releases().empty());
}

TEST(HipcRelease, ReleaseMessagesOnlyWhenPathEmpty) {
  auto s = make_state(0, 1, {0, 0}, {{0, 2}, {5, 0}});
  HipcAllocator a(cfg_b(3));
  a.choose_goal(s);
  ASSERT_EQ(a.path().size(), 2u);
  flush(a, s);
  // both targets get done by others
  s.active.erase({0, 2});
  s.active.erase({5, 0});
  EXPECT_FALSE(a.choose_goal(s));
  auto msgs = flush(a, s);
  ASSERT_EQ(msgs.size(), 2u);
  EXPECT_EQ(msgs[0].cell, (Cell{0, 2}));  // sorted by cell
  EXPECT_EQ(msgs[1].cell, (Cell{5, 0}));
  for (auto& m : msgs) {
    EXPECT_TRUE(m.removed);
    EXPECT_FALSE(m.winner);
    EXPECT_EQ(m.bid, kNoBid);
    EXPECT_EQ(m.order, -1);
    EXPECT_TRUE(m.has_bundle);
    EXPECT_TRUE(m.bundle_cells.empty());
  }
  EXPECT_DOUBLE_EQ(msgs[0].timestamp, 3.0);  // ++bid_counter per release
  EXPECT_DOUBLE_EQ(msgs[1].timestamp, 4.0);
  EXPECT_TRUE(flush(a, s).empty());
}

TEST(HipcRelease, TriggerReleaseIsNotAPendingRelease) {
  // Path [A]; peer 1 moves next to A. With the collision trigger the path is emptied without
  // recording a release; the rebuild gives A to peer 1 and nothing at all is sent.
  auto s = make_state(0, 2, {0, 0}, {{0, 2}});
  HipcAllocator a(cfg_b(3));
  a.choose_goal(s);
  flush(a, s);
  s.peer_positions[1] = Cell{0, 3};
  s.collision_avoidance_active = true;
  EXPECT_FALSE(a.choose_goal(s));
  EXPECT_TRUE(a.pending_releases().empty());
  EXPECT_FALSE(a.entry({0, 2}).winner);
  EXPECT_TRUE(flush(a, s).empty());
}

TEST(HipcRelease, WithoutTriggerTheSameLossIsReleased) {
  auto s = make_state(0, 2, {0, 0}, {{0, 2}});
  HipcAllocator a(cfg_b(3));
  a.choose_goal(s);
  flush(a, s);
  s.peer_positions[1] = Cell{0, 3};
  EXPECT_FALSE(a.choose_goal(s));
  EXPECT_EQ(a.pending_releases(), (Cells{{0, 2}}));
  auto msgs = flush(a, s);
  ASSERT_EQ(msgs.size(), 1u);
  EXPECT_TRUE(msgs[0].removed);
}

TEST(HipcRelease, TriggerFiresOnlyOnRisingEdge) {
  auto s = make_state(0, 1, {0, 0}, {{0, 2}});
  HipcAllocator a(cfg_b(3));
  s.collision_avoidance_active = true;
  a.choose_goal(s);  // fires with an empty path (no effect)
  flush(a, s);
  double t = a.entry({0, 2}).time;
  a.choose_goal(s);  // still active: no new trigger -> plan unchanged
  EXPECT_DOUBLE_EQ(a.entry({0, 2}).time, t);
  s.collision_avoidance_active = false;
  a.choose_goal(s);
  s.collision_avoidance_active = true;
  a.choose_goal(s);  // rising edge: released and re-claimed with a new time
  EXPECT_GT(a.entry({0, 2}).time, t);
}

TEST(HipcRelease, NothingSentWithoutSnapshot) {
  auto s = make_state(0, 1, {0, 0}, {{0, 2}});
  HipcAllocator a(cfg_b(3));
  EXPECT_TRUE(flush(a, s).empty());
  a.choose_goal(s);
  EXPECT_TRUE(a.pending_snapshot());
  EXPECT_EQ(flush(a, s).size(), 1u);
  EXPECT_FALSE(a.pending_snapshot());
  EXPECT_TRUE(flush(a, s).empty());
}

}  // namespace
}  // namespace mrtb
