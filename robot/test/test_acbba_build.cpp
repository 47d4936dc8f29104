// Unit tests of the ACBBA allocator's decision rules (model.md §9, 6, 12), on its own side: path repair,
// outbound order, the bundle build and its bids, the collision trigger and stall recovery (the receive
// rules are in test_acbba_receive.cpp). Robot states are built by hand; the allocator's hooks are called
// directly with crafted payloads.
#include <gtest/gtest.h>

#include <optional>
#include <vector>

#include "acbba_test_util.hpp"
#include "mrtb/robot/acbba.hpp"

namespace mrtb {
namespace {

using namespace test;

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
