// Unit tests of the PI allocator's decision rules (model.md §10, 6, 12), for its own path: identity,
// cost measures, the includable rule and its tie-break order, and the refresh of its own entries (messages
// and reactions are in test_pi_messages.cpp). Every test builds a RobotState by hand and calls the
// allocator's hooks directly.
#include <gtest/gtest.h>

#include "mrtb/robot/allocator.hpp"
#include "mrtb/robot/pi.hpp"
#include "pi_test_util.hpp"

namespace mrtb {
namespace {

using namespace test;

// ------------------------------------------------------------------ identity / factory

TEST(PiAllocator, NameAndFactory) {
  PiAllocator a(cfg_b(3));
  EXPECT_EQ(a.name(), "PI");
  EXPECT_EQ(a.bundle_length(), 3);
  auto made = make_allocator(cfg_b(5));
  ASSERT_NE(made, nullptr);
  EXPECT_EQ(made->name(), "PI");
}

// ------------------------------------------------------------------ 8.2 cost measures

TEST(PiCost, LegIntoActiveTaskIsManhattanOverSix) {
  auto s = make_state(0, {0, 0}, {{3, 3}});
  PiAllocator a(cfg_b(3));
  EXPECT_DOUBLE_EQ(a.leg_cost(s, {0, 0}, {3, 3}), 1.0);
  EXPECT_EQ(a.leg_cost(s, {0, 0}, {3, 3}), 6.0 / 6.0);
}

TEST(PiCost, LegIntoInactiveCellIsPlainManhattan) {
  auto s = make_state(0, {0, 0}, {{3, 3}});
  PiAllocator a(cfg_b(3));
  EXPECT_EQ(a.leg_cost(s, {0, 0}, {2, 5}), 7.0);
}

TEST(PiCost, ZeroLengthLegCostsNothing) {
  auto s = make_state(0, {0, 0}, {{3, 3}});
  PiAllocator a(cfg_b(3));
  EXPECT_EQ(a.leg_cost(s, {3, 3}, {3, 3}), 0.0);
}

TEST(PiCost, RouteCostDividesEachLegBeforeSumming) {
  // legs of 1 and 4 cells: 1/6 + 4/6 = 0.8333333333333333, while 5/6 = 0.8333333333333334.
  auto s = make_state(0, {0, 0}, {{1, 0}, {5, 0}});
  PiAllocator a(cfg_b(3));
  const double c = a.route_cost(s, Path{{1, 0}, {5, 0}});
  EXPECT_EQ(c, 1.0 / 6.0 + 4.0 / 6.0);
  EXPECT_NE(c, 5.0 / 6.0);
}

TEST(PiCost, RouteCostSumsLegsInPathOrderFromThePosition) {
  // legs 1, 1, 3 summed left to right: 0.8333333333333333, not 5/6 = 0.8333333333333334.
  auto s = make_state(0, {0, 0}, {{1, 0}, {2, 0}, {5, 0}});
  PiAllocator a(cfg_b(3));
  double expect = 0.0;
  expect += 1.0 / 6.0;
  expect += 1.0 / 6.0;
  expect += 3.0 / 6.0;
  EXPECT_EQ(a.route_cost(s, Path{{1, 0}, {2, 0}, {5, 0}}), expect);
  EXPECT_NE(expect, 5.0 / 6.0);
  EXPECT_EQ(a.route_cost(s, Path{}), 0.0);
}

TEST(PiCost, SignificanceOfCollinearCellIsZero) {
  auto s = make_state(0, {0, 0}, {{2, 0}, {4, 0}});
  PiAllocator a(cfg_b(3));
  Path p{{2, 0}, {4, 0}};
  EXPECT_EQ(a.significance(s, p, 0), 0.0);
  EXPECT_DOUBLE_EQ(a.significance(s, p, 1), 2.0 / 6.0);
}

TEST(PiCost, SignificanceOfDetourCellIsItsExtraCost) {
  // pos (0,0) -> (0,3) -> (3,0): 3/6 + 6/6; without (0,3): 3/6.
  auto s = make_state(0, {0, 0}, {{0, 3}, {3, 0}});
  PiAllocator a(cfg_b(3));
  Path p{{0, 3}, {3, 0}};
  const double full = 3.0 / 6.0 + 6.0 / 6.0;
  EXPECT_EQ(a.significance(s, p, 0), full - 3.0 / 6.0);
  EXPECT_EQ(a.significance(s, p, 1), full - 3.0 / 6.0);
}

TEST(PiCost, SignificanceIsClampedAtZero) {
  // (1,0) is on the way: C = 1/6 + 4/6 + 2/6 = 1.1666666666666665 and C without it =
  // 5/6 + 2/6 = 1.1666666666666667, so the raw difference is -2.2e-16; it must come out as 0.
  auto s = make_state(0, {0, 0}, {{1, 0}, {5, 0}, {3, 0}});
  PiAllocator a(cfg_b(3));
  Path p{{1, 0}, {5, 0}, {3, 0}};
  EXPECT_LT(a.route_cost(s, p) - a.route_cost(s, Path{{5, 0}, {3, 0}}), 0.0);
  EXPECT_EQ(a.significance(s, p, 0), 0.0);
}

TEST(PiCost, InclusionCostFirstIndexWinsOnTies) {
  // pos (0,0), path [(2,0)], candidate (1,1): both k=0 and k=1 cost 2/6 more.
  auto s = make_state(0, {0, 0}, {{2, 0}, {1, 1}});
  PiAllocator a(cfg_b(3));
  auto [k, mc] = a.best_insertion(s, Path{{2, 0}}, {1, 1});
  EXPECT_EQ(k, 0);
  EXPECT_NEAR(mc, 2.0 / 6.0, 1e-12);
}

TEST(PiCost, InclusionCostPicksStrictlyCheaperLaterIndex) {
  // pos (0,0), path [(2,0)], candidate (6,0): k=0 costs 6/6+4/6-2/6, k=1 costs 4/6.
  auto s = make_state(0, {0, 0}, {{2, 0}, {6, 0}});
  PiAllocator a(cfg_b(3));
  auto [k, mc] = a.best_insertion(s, Path{{2, 0}}, {6, 0});
  EXPECT_EQ(k, 1);
  EXPECT_EQ(mc, (2.0 / 6.0 + 4.0 / 6.0) - 2.0 / 6.0);
}

TEST(PiCost, InclusionCostOfOnTheWayCellIsZeroAtItsPosition) {
  auto s = make_state(0, {0, 0}, {{4, 0}, {2, 0}});
  PiAllocator a(cfg_b(3));
  auto [k, mc] = a.best_insertion(s, Path{{4, 0}}, {2, 0});
  EXPECT_EQ(k, 0);
  EXPECT_EQ(mc, 0.0);
}

TEST(PiCost, InclusionOfCellAlreadyInPathIsRejected) {
  auto s = make_state(0, {0, 0}, {{4, 0}});
  PiAllocator a(cfg_b(3));
  auto [k, mc] = a.best_insertion(s, Path{{4, 0}}, {4, 0});
  EXPECT_EQ(k, -1);
  EXPECT_EQ(mc, kInf);
}

// ------------------------------------------------------------------ 8.5 includable rule

TEST(PiBuild, UnownedTaskIsIncluded) {
  auto s = make_state(1, {0, 0}, {{5, 5}});
  PiAllocator a(cfg_b(1));
  EXPECT_EQ(a.choose_goal(s), (Cell{5, 5}));
}

TEST(PiBuild, PeerOwnedTaskWithHigherSignificanceIsStolen) {
  auto s = make_state(1, {0, 0}, {{0, 3}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {0, 3}, 2, 3.0 / 6.0 + 1e-6, 7.0);  // mc = 3/6 < S - EPS
  EXPECT_EQ(a.choose_goal(s), (Cell{0, 3}));
  EXPECT_EQ(a.owner(s, {0, 3}), 1);
}

TEST(PiBuild, PeerOwnedTaskWithLowerSignificanceIsNotIncluded) {
  auto s = make_state(1, {0, 0}, {{0, 3}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {0, 3}, 2, 0.25, 7.0);  // mc = 0.5 > S
  EXPECT_EQ(a.choose_goal(s), std::nullopt);
  EXPECT_EQ(a.owner(s, {0, 3}), 2);
  EXPECT_TRUE(a.path().empty());
}

TEST(PiBuild, EqualSignificanceTieGoesToLowerId) {
  auto s = make_state(1, {0, 0}, {{0, 3}});
  {
    PiAllocator a(cfg_b(1));
    a.set_entry(s, {0, 3}, 2, 0.5, 7.0);  // tie, my id 1 < 2
    EXPECT_EQ(a.choose_goal(s), (Cell{0, 3}));
  }
  {
    PiAllocator a(cfg_b(1));
    a.set_entry(s, {0, 3}, 0, 0.5, 7.0);  // tie, my id 1 > 0
    EXPECT_EQ(a.choose_goal(s), std::nullopt);
  }
}

TEST(PiBuild, ZeroSignificanceTaskTakenByLowerIdWhenFree) {
  // model.md §10: robot 00 takes a 0-significance task from a higher id when it costs it nothing.
  auto s = make_state(0, {0, 0}, {{4, 0}, {2, 0}});
  PiAllocator a(cfg_b(2));
  a.set_entry(s, {2, 0}, 3, 0.0, 4.0);
  auto g = a.choose_goal(s);
  ASSERT_EQ(a.path().size(), 2u);
  EXPECT_EQ(a.path()[0], (Cell{2, 0}));
  EXPECT_EQ(a.path()[1], (Cell{4, 0}));
  EXPECT_EQ(g, (Cell{2, 0}));
}

// ------------------------------------------------------------------ 8.5 tie-break order

TEST(PiBuild, UnownedBeatsStealEvenWhenFarther) {
  auto s = make_state(1, {0, 0}, {{1, 0}, {10, 10}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {1, 0}, 2, 5.0, 3.0);  // steal improvement 5 - 1/6, finite
  EXPECT_EQ(a.choose_goal(s), (Cell{10, 10}));
}

TEST(PiBuild, LargerStealImprovementWinsOverSmallerMarginalCost) {
  auto s = make_state(1, {0, 0}, {{1, 0}, {0, 6}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {1, 0}, 2, 0.5, 3.0);  // improvement 0.5 - 1/6 = 0.333
  a.set_entry(s, {0, 6}, 3, 3.0, 3.0);  // improvement 3 - 1 = 2 (larger, though mc larger)
  EXPECT_EQ(a.choose_goal(s), (Cell{0, 6}));
}

TEST(PiBuild, AmongUnownedSmallerMarginalCostWins) {
  auto s = make_state(1, {5, 5}, {{0, 0}, {5, 8}, {9, 9}});
  PiAllocator a(cfg_b(1));
  EXPECT_EQ(a.choose_goal(s), (Cell{5, 8}));
}

TEST(PiBuild, EqualFiniteImprovementThenSmallerMarginalCostWins) {
  // improvements: (2/6 + 0.5) - 2/6 and 1.5 - 1 are both 0.5 (equal within EPS); the smaller mc
  // (2,0) must win although (0,6) is the lower cell and the insertion indices are equal.
  auto s = make_state(1, {0, 0}, {{2, 0}, {0, 6}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {2, 0}, 2, 2.0 / 6.0 + 0.5, 3.0);
  a.set_entry(s, {0, 6}, 3, 1.0 + 0.5, 3.0);
  EXPECT_EQ(a.choose_goal(s), (Cell{2, 0}));
}

TEST(PiBuild, EqualMarginalCostThenSmallerInsertionIndexWins) {
  // Path [(0,6)] from (0,0), B = 2. Candidate (1,3) inserts at k=0 with mc 4/6+4/6-6/6 = 2/6;
  // candidate (0,8) inserts at k=1 with mc 6/6+2/6-6/6 = 2/6. (0,8) is the lower cell, but (1,3)
  // has the smaller insertion index and must win.
  auto s1 = make_state(1, {0, 0}, {{0, 6}});
  PiAllocator b(cfg_b(2));
  ASSERT_EQ(b.choose_goal(s1), (Cell{0, 6}));
  s1.active.insert({1, 3});
  s1.active.insert({0, 8});
  // the path has 1 cell < B = 2: the next choose_goal adds one more.
  b.choose_goal(s1);
  ASSERT_EQ(b.path().size(), 2u);
  EXPECT_EQ(b.path()[0], (Cell{1, 3}));
  EXPECT_EQ(b.path()[1], (Cell{0, 6}));
}

TEST(PiBuild, FullTieGoesToLowerCell) {
  // pos (5,5): (3,5), (5,3), (5,7), (7,5) all at distance 2; the lower cell (x first) is (3,5).
  auto s = make_state(1, {5, 5}, {{7, 5}, {5, 7}, {5, 3}, {3, 5}});
  PiAllocator a(cfg_b(1));
  EXPECT_EQ(a.choose_goal(s), (Cell{3, 5}));
  // without (3,5): (5,3) < (5,7) < (7,5)
  auto s2 = make_state(1, {5, 5}, {{7, 5}, {5, 7}, {5, 3}});
  PiAllocator b(cfg_b(1));
  EXPECT_EQ(b.choose_goal(s2), (Cell{5, 3}));
}

TEST(PiBuild, GreedyInsertionBuildsCheapestOrder) {
  auto s = make_state(0, {0, 0}, {{6, 0}, {3, 0}, {9, 0}});
  PiAllocator a(cfg_b(3));
  EXPECT_EQ(a.choose_goal(s), (Cell{3, 0}));
  EXPECT_EQ(a.path(), (Path{{3, 0}, {6, 0}, {9, 0}}));
}

TEST(PiBuild, QuarantinedAndSearchedCellsAreNotCandidates) {
  auto s = make_state(0, {0, 0}, {{1, 0}, {2, 0}, {9, 9}});
  s.temp_invalid_until.push_back({{1, 0}, 10.0});
  s.searched.insert({2, 0});
  PiAllocator a(cfg_b(3));
  a.choose_goal(s);
  EXPECT_EQ(a.path(), (Path{{9, 9}}));
}

TEST(PiBuild, BundleLengthOneKeepsOneCell) {
  auto s = make_state(0, {0, 0}, {{1, 0}, {2, 0}, {3, 0}});
  PiAllocator a(cfg_b(1));
  EXPECT_EQ(a.choose_goal(s), (Cell{1, 0}));
  EXPECT_EQ(a.path().size(), 1u);
  EXPECT_EQ(a.owner(s, {2, 0}), std::nullopt);
}

TEST(PiBuild, BundleLongerThanTaskCountTakesAllTasks) {
  auto s = make_state(0, {0, 0}, {{1, 0}, {5, 5}, {2, 0}});
  PiAllocator a(cfg_b(12));
  a.choose_goal(s);
  EXPECT_EQ(a.path().size(), 3u);
  for (Cell c : {Cell{1, 0}, Cell{5, 5}, Cell{2, 0}}) EXPECT_EQ(a.owner(s, c), 0);
}

TEST(PiBuild, StaleOwnEntryOutsidePathIsDroppedAndAnnounced) {
  auto s = make_state(0, {0, 0}, {{1, 0}, {7, 7}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {7, 7}, 0, 2.0, 5.0);  // mine, not in path
  a.choose_goal(s);
  EXPECT_EQ(a.path(), (Path{{1, 0}}));
  EXPECT_EQ(a.owner(s, {7, 7}), std::nullopt);
  EXPECT_EQ(a.sig(s, {7, 7}), kInf);
  EXPECT_EQ(a.time(s, {7, 7}), kNoTime);
}

// ------------------------------------------------------------------ refresh of own entries

TEST(PiRefresh, InsertionSetsOwnerSignificanceAndFreshTimes) {
  auto s = make_state(0, {0, 0}, {{3, 0}, {6, 0}});
  PiAllocator a(cfg_b(2));
  a.choose_goal(s);
  // First insertion (3,0): sig 3/6, time 1. Second insertion (6,0) at k=1; the refresh runs in path
  // order: (3,0)'s sig drops to 0 (changed -> time 2), then (6,0) is new (time 3).
  EXPECT_EQ(a.path(), (Path{{3, 0}, {6, 0}}));
  EXPECT_EQ(a.sig(s, {3, 0}), 0.0);
  EXPECT_EQ(a.sig(s, {6, 0}), 3.0 / 6.0 + 3.0 / 6.0 - 3.0 / 6.0);
  EXPECT_EQ(a.time(s, {3, 0}), 2.0);
  EXPECT_EQ(a.time(s, {6, 0}), 3.0);
  EXPECT_EQ(a.time_counter(), 3);
}

TEST(PiRefresh, UnchangedSignificanceKeepsTimestamp) {
  // A second choose_goal without changes re-scores nothing and bumps no time.
  auto s = make_state(0, {0, 0}, {{3, 0}, {6, 0}});
  PiAllocator a(cfg_b(2));
  a.choose_goal(s);
  const double t1 = a.time(s, {3, 0}), t2 = a.time(s, {6, 0});
  const long ctr = a.time_counter();
  a.choose_goal(s);
  EXPECT_EQ(a.time(s, {3, 0}), t1);
  EXPECT_EQ(a.time(s, {6, 0}), t2);
  EXPECT_EQ(a.time_counter(), ctr);
}

TEST(PiRefresh, RepairBumpsOnlyChangedSignificances) {
  // pos (0,0), path [(0,3),(3,3),(6,3)] (B=3); then (6,3) completes and is repaired away.
  // (0,3): sig 0 before (1.5 - 1.5) and after (1 - 1): unchanged -> time kept.
  // (3,3): sig 0 before (1.5 - 1.5), 3/6 after (1 - 3/6): changed -> time bumped.
  auto s = make_state(0, {0, 0}, {{0, 3}, {3, 3}, {6, 3}});
  PiAllocator a(cfg_b(3));
  a.choose_goal(s);
  ASSERT_EQ(a.path(), (Path{{0, 3}, {3, 3}, {6, 3}}));
  const double t03 = a.time(s, {0, 3});
  const double t33 = a.time(s, {3, 3});
  const long ctr = a.time_counter();
  s.active.erase({6, 3});
  s.current_goal = Cell{0, 3};
  // a peer clear-path triggers a repair without a rebuild
  a.receive(s, 2, clear_path(2));
  EXPECT_EQ(a.path(), (Path{{0, 3}, {3, 3}}));
  EXPECT_EQ(a.time(s, {0, 3}), t03);
  EXPECT_NE(a.time(s, {3, 3}), t33);
  EXPECT_EQ(a.time(s, {3, 3}), double(ctr + 1));
  EXPECT_EQ(a.sig(s, {3, 3}), 3.0 / 6.0);
  EXPECT_TRUE(a.pending_snapshot());
}

TEST(PiRefresh, SignificancesAreNotRefreshedWhenTheRobotMoves) {
  auto s = make_state(0, {0, 0}, {{0, 3}, {3, 0}});
  PiAllocator a(cfg_b(2));
  a.choose_goal(s);
  const double s1 = a.sig(s, {0, 3});
  s.pos = {0, 1};
  std::vector<Payload> out;
  a.outbound(s, out);
  a.outbound(s, out);
  EXPECT_EQ(a.sig(s, {0, 3}), s1);
}

}  // namespace
}  // namespace mrtb
