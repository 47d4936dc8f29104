// Unit tests of the PI allocator's decision rules (model.md §10, 6, 12). Every test builds a RobotState by
// hand and calls the allocator's hooks directly.
#include <gtest/gtest.h>

#include <initializer_list>
#include <limits>

#include "mrtb/robot/allocator.hpp"
#include "mrtb/robot/pi.hpp"

namespace mrtb {
namespace {

RobotState make_state(int rid, Cell pos, std::initializer_list<Cell> tasks, int robots = 4, int side = 19) {
  RobotState s;
  s.rid = rid;
  s.robot_count = robots;
  s.grid = Grid{side};
  s.pos = pos;
  s.searched = CellSet(s.grid);
  s.searched.insert(pos);
  s.active = CellSet(s.grid);
  for (Cell c : tasks) {
    s.active.insert(c);
    s.targets.push_back(c);
  }
  s.peer_positions.assign(size_t(robots), std::nullopt);
  return s;
}

AllocatorConfig cfg_b(int b) {
  AllocatorConfig c;
  c.name = "pi";
  c.bundle_length = b;
  return c;
}

PiEntry entry(int sender, Cell c, double sig, double t, std::vector<Cell> path_cells) {
  PiEntry e;
  e.sender = sender;
  e.cell = c;
  e.owner = sender;
  e.significance = sig;
  e.timestamp = t;
  e.order = 0;
  e.has_path = true;
  e.path_cells = std::move(path_cells);
  return e;
}

PiClearPath clear_path(int sender, double t = 1.0) {
  PiClearPath m;
  m.sender = sender;
  m.timestamp = t;
  return m;
}

using Path = std::vector<Cell>;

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

// ------------------------------------------------------------------ 8.4 repair

TEST(PiRepair, CompletingFirstCellKeepsTheRestOfThePath) {
  auto s = make_state(0, {0, 0}, {{2, 0}, {4, 0}, {9, 9}});
  PiAllocator a(cfg_b(2));
  ASSERT_EQ(a.choose_goal(s), (Cell{2, 0}));
  ASSERT_EQ(a.path(), (Path{{2, 0}, {4, 0}}));
  const double t40 = a.time(s, {4, 0});
  // the robot reaches (2,0): searched, completed
  s.pos = {2, 0};
  s.searched.insert({2, 0});
  s.active.erase({2, 0});
  s.current_goal.reset();
  auto g = a.choose_goal(s);
  EXPECT_EQ(g, (Cell{4, 0}));
  ASSERT_EQ(a.path().size(), 2u);
  EXPECT_EQ(a.path()[0], (Cell{4, 0}));
  EXPECT_EQ(a.path()[1], (Cell{9, 9}));
  EXPECT_EQ(a.owner(s, {2, 0}), std::nullopt);
  // (4,0) is re-scored from the new position: 2/6 alone (unchanged), then 0 once (9,9) follows it
  EXPECT_NEAR(a.sig(s, {4, 0}), 0.0, 1e-12);
  EXPECT_NE(a.time(s, {4, 0}), t40);
}

TEST(PiRepair, LosingAMiddleCellRemovesOnlyThatCell) {
  auto s = make_state(1, {0, 0}, {{0, 3}, {3, 3}, {6, 3}});
  PiAllocator a(cfg_b(3));
  a.choose_goal(s);
  ASSERT_EQ(a.path(), (Path{{0, 3}, {3, 3}, {6, 3}}));
  s.current_goal = Cell{0, 3};
  a.receive(s, 0, entry(0, {3, 3}, 0.0, 1.0, {{3, 3}}));  // lower id, sig 0 <= mine (0) tie
  EXPECT_EQ(a.owner(s, {3, 3}), 0);
  EXPECT_EQ(a.path(), (Path{{0, 3}, {6, 3}}));
  EXPECT_EQ(a.owner(s, {0, 3}), 1);
  EXPECT_EQ(a.owner(s, {6, 3}), 1);
  EXPECT_EQ(s.current_goal, (Cell{0, 3}));
}

TEST(PiRepair, InvalidatedCellIsClearedAtChooseGoal) {
  auto s = make_state(0, {0, 0}, {{1, 0}, {5, 0}});
  PiAllocator a(cfg_b(2));
  a.choose_goal(s);
  std::vector<Payload> out;
  a.outbound(s, out);
  ASSERT_FALSE(a.pending_snapshot());
  s.temp_invalid_until.push_back({{5, 0}, 99.0});
  a.choose_goal(s);
  EXPECT_EQ(a.path(), (Path{{1, 0}}));
  EXPECT_EQ(a.owner(s, {5, 0}), std::nullopt);
  EXPECT_TRUE(a.pending_snapshot());
}

TEST(PiRepair, InvalidPeerEntriesAreClearedAtChooseGoal) {
  auto s = make_state(0, {0, 0}, {{1, 0}, {5, 0}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {5, 0}, 2, 0.1, 3.0);
  s.active.erase({5, 0});
  a.choose_goal(s);
  EXPECT_EQ(a.owner(s, {5, 0}), std::nullopt);
  EXPECT_EQ(a.sig(s, {5, 0}), kInf);
}

// ------------------------------------------------------------------ 8.6 outbound

TEST(PiOutbound, SendsOneEntryPerPathCellWithPathList) {
  auto s = make_state(2, {0, 0}, {{3, 0}, {6, 0}});
  PiAllocator a(cfg_b(2));
  a.choose_goal(s);
  std::vector<Payload> out;
  a.outbound(s, out);
  ASSERT_EQ(out.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const auto& e = std::get<PiEntry>(out[i]);
    EXPECT_EQ(e.sender, 2);
    EXPECT_EQ(e.owner, 2);
    EXPECT_EQ(e.order, int(i));
    EXPECT_EQ(e.cell, a.path()[i]);
    EXPECT_EQ(e.significance, a.sig(s, e.cell));
    EXPECT_EQ(e.timestamp, a.time(s, e.cell));
    EXPECT_TRUE(e.has_path);
    EXPECT_EQ(e.path_cells, a.path());
  }
  EXPECT_FALSE(a.pending_snapshot());
}

TEST(PiOutbound, NothingWithoutPendingSnapshot) {
  auto s = make_state(2, {0, 0}, {{3, 0}});
  PiAllocator a(cfg_b(2));
  a.choose_goal(s);
  std::vector<Payload> out;
  a.outbound(s, out);
  out.clear();
  a.outbound(s, out);  // after a move: not pending
  EXPECT_TRUE(out.empty());
}

TEST(PiOutbound, EqualSignatureSuppressesAndClearsPending) {
  auto s = make_state(2, {0, 0}, {{3, 0}, {9, 9}});
  PiAllocator a(cfg_b(1));
  a.choose_goal(s);
  std::vector<Payload> out;
  a.outbound(s, out);
  ASSERT_EQ(out.size(), 1u);
  // A stale own entry outside the path sets pending again without changing the path signature.
  a.set_entry(s, {9, 9}, 2, 1.0, 50.0);
  a.choose_goal(s);
  EXPECT_TRUE(a.pending_snapshot());
  out.clear();
  a.outbound(s, out);
  EXPECT_TRUE(out.empty());
  EXPECT_FALSE(a.pending_snapshot());
}

TEST(PiOutbound, EmptyPathSendsClearPathWithIncrementedCounter) {
  auto s = make_state(2, {0, 0}, {});
  PiAllocator a(cfg_b(3));
  EXPECT_EQ(a.choose_goal(s), std::nullopt);
  // nothing changed: not pending, nothing sent
  std::vector<Payload> out;
  a.outbound(s, out);
  EXPECT_TRUE(out.empty());

  auto s2 = make_state(2, {0, 0}, {{4, 4}});
  PiAllocator b(cfg_b(3));
  b.choose_goal(s2);
  b.outbound(s2, out);
  ASSERT_EQ(out.size(), 1u);
  const long before = b.time_counter();
  s2.active.erase({4, 4});
  b.choose_goal(s2);  // path becomes empty -> pending
  out.clear();
  b.outbound(s2, out);
  ASSERT_EQ(out.size(), 1u);
  const auto& cp = std::get<PiClearPath>(out[0]);
  EXPECT_EQ(cp.sender, 2);
  EXPECT_EQ(cp.timestamp, double(before + 1));
  EXPECT_EQ(b.time_counter(), before + 1);
  // a second empty-path round with pending set is suppressed by the (empty) signature
  b.set_entry(s2, {1, 1}, 2, 0.0, 1.0);  // stale own entry (also invalid) -> pending again
  b.choose_goal(s2);
  out.clear();
  b.outbound(s2, out);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(b.time_counter(), before + 1);
}

TEST(PiOutbound, FirstEmptyPathAnnouncementIsSentAfterAReleaseOfNothing) {
  // The very first signature comparison is against "none": an empty path with pending set sends
  // one clear-path even though nothing was ever announced.
  auto s = make_state(1, {0, 0}, {{4, 4}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {4, 4}, 0, 0.0, 1.0);  // peer 0 owns it with sig 0: cannot include
  a.set_entry(s, {8, 8}, 1, 0.0, 1.0);  // stale invalid own entry -> pending
  EXPECT_EQ(a.choose_goal(s), std::nullopt);
  std::vector<Payload> out;
  a.outbound(s, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(std::holds_alternative<PiClearPath>(out[0]));
  EXPECT_EQ(std::get<PiClearPath>(out[0]).timestamp, 1.0);
}

TEST(PiOutbound, CounterIncrementsAcrossInsertionsAndClearPaths) {
  auto s = make_state(0, {0, 0}, {{4, 4}});
  PiAllocator a(cfg_b(1));
  a.choose_goal(s);
  EXPECT_EQ(a.time_counter(), 1);
  std::vector<Payload> out;
  a.outbound(s, out);
  s.active.erase({4, 4});
  a.choose_goal(s);
  a.outbound(s, out);
  EXPECT_EQ(a.time_counter(), 2);
  s.active.insert({5, 5});
  a.choose_goal(s);
  EXPECT_EQ(a.time(s, {5, 5}), 3.0);
}

// ------------------------------------------------------------------ 8.7 receive

TEST(PiReceive, ClearPathClearsAllOfTheSendersEntries) {
  auto s = make_state(0, {0, 0}, {{1, 1}, {2, 2}, {3, 3}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {1, 1}, 2, 0.5, 1.0);
  a.set_entry(s, {2, 2}, 2, 0.5, 2.0);
  a.set_entry(s, {3, 3}, 3, 0.5, 2.0);
  a.receive(s, 2, clear_path(2));
  EXPECT_EQ(a.owner(s, {1, 1}), std::nullopt);
  EXPECT_EQ(a.owner(s, {2, 2}), std::nullopt);
  EXPECT_EQ(a.time(s, {2, 2}), kNoTime);
  EXPECT_EQ(a.owner(s, {3, 3}), 3);
}

TEST(PiReceive, OwnMessagesAreIgnored) {
  auto s = make_state(2, {0, 0}, {{1, 1}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {1, 1}, 2, 0.5, 1.0);
  a.receive(s, 2, clear_path(2));
  EXPECT_EQ(a.owner(s, {1, 1}), 2);
  a.receive(s, 2, entry(2, {1, 1}, 0.0, 9.0, {}));
  EXPECT_EQ(a.time(s, {1, 1}), 1.0);
}

TEST(PiReceive, SendersEntriesNotInPathCellsAreCleared) {
  auto s = make_state(0, {0, 0}, {{1, 1}, {2, 2}, {3, 3}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {1, 1}, 2, 0.5, 1.0);
  a.set_entry(s, {2, 2}, 2, 0.5, 2.0);
  a.set_entry(s, {3, 3}, 1, 0.5, 2.0);
  a.receive(s, 2, entry(2, {2, 2}, 0.25, 5.0, {{2, 2}}));
  EXPECT_EQ(a.owner(s, {1, 1}), std::nullopt);  // not in path_cells
  EXPECT_EQ(a.owner(s, {2, 2}), 2);
  EXPECT_EQ(a.sig(s, {2, 2}), 0.25);
  EXPECT_EQ(a.owner(s, {3, 3}), 1);  // another robot's entry untouched
}

TEST(PiReceive, EntryWithoutPathListClearsNothingElse) {
  auto s = make_state(0, {0, 0}, {{1, 1}, {2, 2}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {1, 1}, 2, 0.5, 1.0);
  auto e = entry(2, {2, 2}, 0.25, 5.0, {});
  e.has_path = false;
  a.receive(s, 2, e);
  EXPECT_EQ(a.owner(s, {1, 1}), 2);
  EXPECT_EQ(a.owner(s, {2, 2}), 2);
}

TEST(PiReceive, SameOwnerAcceptsNewerOrEqualTimeOnly) {
  auto s = make_state(0, {0, 0}, {{2, 2}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {2, 2}, 2, 0.5, 5.0);
  a.receive(s, 2, entry(2, {2, 2}, 0.9, 4.0, {{2, 2}}));  // older: rejected even if different sig
  EXPECT_EQ(a.sig(s, {2, 2}), 0.5);
  a.receive(s, 2, entry(2, {2, 2}, 0.9, 5.0, {{2, 2}}));  // equal time: accepted (higher sig too)
  EXPECT_EQ(a.sig(s, {2, 2}), 0.9);
  a.receive(s, 2, entry(2, {2, 2}, 1.5, 7.0, {{2, 2}}));
  EXPECT_EQ(a.sig(s, {2, 2}), 1.5);
  EXPECT_EQ(a.time(s, {2, 2}), 7.0);
}

TEST(PiReceive, UnownedLocalAcceptsAnything) {
  auto s = make_state(0, {0, 0}, {{2, 2}});
  PiAllocator a(cfg_b(1));
  a.receive(s, 3, entry(3, {2, 2}, 4.0, -3.0, {{2, 2}}));
  EXPECT_EQ(a.owner(s, {2, 2}), 3);
  EXPECT_EQ(a.sig(s, {2, 2}), 4.0);
  EXPECT_EQ(a.time(s, {2, 2}), -3.0);
}

TEST(PiReceive, DifferentOwnerNeedsLowerSignificanceOrTieWithLowerId) {
  auto s = make_state(0, {0, 0}, {{2, 2}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {2, 2}, 2, 0.5, 5.0);
  a.receive(s, 3, entry(3, {2, 2}, 0.6, 99.0, {{2, 2}}));  // higher sig: rejected
  EXPECT_EQ(a.owner(s, {2, 2}), 2);
  a.receive(s, 3, entry(3, {2, 2}, 0.5, 99.0, {{2, 2}}));  // tie, id 3 > 2: rejected
  EXPECT_EQ(a.owner(s, {2, 2}), 2);
  a.receive(s, 1, entry(1, {2, 2}, 0.5 + 1e-10, 1.0, {{2, 2}}));  // tie within EPS, id 1 < 2
  EXPECT_EQ(a.owner(s, {2, 2}), 1);
  a.receive(s, 3, entry(3, {2, 2}, 0.1, 1.0, {{2, 2}}));  // strictly lower sig: accepted
  EXPECT_EQ(a.owner(s, {2, 2}), 3);
  EXPECT_EQ(a.sig(s, {2, 2}), 0.1);
}

TEST(PiReceive, NonFiniteSignificanceBecomesInfinite) {
  auto s = make_state(0, {0, 0}, {{2, 2}});
  PiAllocator a(cfg_b(1));
  a.receive(s, 3, entry(3, {2, 2}, std::numeric_limits<double>::quiet_NaN(), 1.0, {{2, 2}}));
  EXPECT_EQ(a.sig(s, {2, 2}), kInf);
  a.receive(s, 3, entry(3, {2, 2}, -4.0, 2.0, {{2, 2}}));  // clamped to 0
  EXPECT_EQ(a.sig(s, {2, 2}), 0.0);
}

TEST(PiReceive, InvalidCellClearsOnlyAMatchingOwner) {
  auto s = make_state(0, {0, 0}, {{2, 2}, {4, 4}});
  s.temp_invalid_until.push_back({{2, 2}, 50.0});
  s.temp_invalid_until.push_back({{4, 4}, 50.0});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {2, 2}, 3, 0.5, 5.0);
  a.set_entry(s, {4, 4}, 1, 0.5, 5.0);
  auto e = entry(3, {2, 2}, 0.1, 6.0, {{2, 2}, {4, 4}});
  a.receive(s, 3, e);
  EXPECT_EQ(a.owner(s, {2, 2}), std::nullopt);  // same owner -> cleared, not updated
  auto e2 = entry(3, {4, 4}, 0.1, 6.0, {{2, 2}, {4, 4}});
  a.receive(s, 3, e2);
  EXPECT_EQ(a.owner(s, {4, 4}), 1);  // different owner -> untouched
}

TEST(PiReceive, LosingMyCellRemovesItFromMyPath) {
  auto s = make_state(1, {0, 0}, {{0, 3}});
  PiAllocator a(cfg_b(1));
  ASSERT_EQ(a.choose_goal(s), (Cell{0, 3}));
  s.current_goal = Cell{0, 3};
  a.receive(s, 2, entry(2, {0, 3}, 0.1, 1.0, {{0, 3}}));
  EXPECT_TRUE(a.path().empty());
  EXPECT_EQ(a.owner(s, {0, 3}), 2);
  EXPECT_EQ(s.current_goal, std::nullopt);  // path empty -> goal synced to none
  EXPECT_TRUE(a.pending_snapshot());
}

TEST(PiReceive, NeverRepliesFromReceive) {
  auto s = make_state(1, {0, 0}, {{0, 3}, {5, 5}});
  PiAllocator a(cfg_b(2));
  a.choose_goal(s);
  std::vector<Payload> out;
  a.outbound(s, out);
  out.clear();
  a.receive(s, 2, entry(2, {5, 5}, 0.0, 1.0, {{5, 5}}));
  // receive itself produces nothing; the loss is announced at the next outbound
  EXPECT_TRUE(a.pending_snapshot());
  a.outbound(s, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(std::get<PiEntry>(out[0]).cell, (Cell{0, 3}));
}

// ------------------------------------------------------------------ 8.8 lost goal

TEST(PiLostGoal, GoalKeptWhileOtherPathCellsRemain) {
  auto s = make_state(1, {0, 0}, {{2, 0}, {4, 0}});
  PiAllocator a(cfg_b(2));
  ASSERT_EQ(a.choose_goal(s), (Cell{2, 0}));
  s.current_goal = Cell{2, 0};
  a.receive(s, 0, entry(0, {2, 0}, 0.0, 1.0, {{2, 0}}));  // lower id steals the 0-sig cell
  EXPECT_EQ(a.path(), (Path{{4, 0}}));
  EXPECT_EQ(s.current_goal, (Cell{2, 0}));  // still driving to the lost cell
  a.receive(s, 0, entry(0, {4, 0}, 0.0, 2.0, {{2, 0}, {4, 0}}));
  EXPECT_TRUE(a.path().empty());
  EXPECT_EQ(s.current_goal, std::nullopt);
}

TEST(PiLostGoal, ClearPathFromPeerSyncsGoalOnlyWhenPathEmpty) {
  auto s = make_state(1, {0, 0}, {{2, 0}});
  PiAllocator a(cfg_b(1));
  s.current_goal = Cell{2, 0};  // goal without a path (e.g. after a stall reset)
  a.receive(s, 3, clear_path(3));
  EXPECT_EQ(s.current_goal, std::nullopt);
  PiAllocator b(cfg_b(1));
  ASSERT_EQ(b.choose_goal(s), (Cell{2, 0}));
  s.current_goal = Cell{2, 0};
  b.receive(s, 3, clear_path(3));
  EXPECT_EQ(s.current_goal, (Cell{2, 0}));
}

// ------------------------------------------------------------------ collision trigger (model.md §8)

TEST(PiCollision, RisingEdgeReleasesWholePathAndRebuilds) {
  auto s = make_state(0, {0, 0}, {{2, 0}, {4, 0}});
  PiAllocator a(cfg_b(2));
  a.choose_goal(s);
  const double t20 = a.time(s, {2, 0}), t40 = a.time(s, {4, 0});
  const long ctr = a.time_counter();
  s.collision_avoidance_active = true;
  a.choose_goal(s);
  // same path rebuilt, but every entry was released first -> fresh timestamps
  EXPECT_EQ(a.path(), (Path{{2, 0}, {4, 0}}));
  EXPECT_GT(a.time(s, {2, 0}), double(ctr));
  EXPECT_GT(a.time(s, {4, 0}), double(ctr));
  EXPECT_NE(a.time(s, {2, 0}), t20);
  EXPECT_NE(a.time(s, {4, 0}), t40);
  EXPECT_TRUE(a.pending_snapshot());
}

TEST(PiCollision, FlagStillSetAtNextCallDoesNotReleaseAgain) {
  auto s = make_state(0, {0, 0}, {{2, 0}, {4, 0}});
  PiAllocator a(cfg_b(2));
  s.collision_avoidance_active = true;
  a.choose_goal(s);  // rising edge on an empty path: nothing to release
  const long ctr = a.time_counter();
  a.choose_goal(s);  // still active: no edge
  EXPECT_EQ(a.time_counter(), ctr);
  s.collision_avoidance_active = false;
  a.choose_goal(s);
  EXPECT_EQ(a.time_counter(), ctr);
  s.collision_avoidance_active = true;
  a.choose_goal(s);  // new rising edge
  EXPECT_GT(a.time_counter(), ctr);
}

TEST(PiCollision, NoFlagKeepsPathAndTimes) {
  auto s = make_state(0, {0, 0}, {{2, 0}, {4, 0}});
  PiAllocator a(cfg_b(2));
  a.choose_goal(s);
  const long ctr = a.time_counter();
  a.choose_goal(s);
  EXPECT_EQ(a.time_counter(), ctr);
}

// ------------------------------------------------------------------ stall recovery

TEST(PiStall, RecoverResetsEverything) {
  auto s = make_state(0, {0, 0}, {{2, 0}, {4, 0}});
  PiAllocator a(cfg_b(2));
  a.set_entry(s, {4, 0}, 3, 0.0, 9.0);
  a.choose_goal(s);
  std::vector<Payload> out;
  a.outbound(s, out);
  ASSERT_GT(a.time_counter(), 0);
  EXPECT_TRUE(a.recover_stalled(s));
  EXPECT_TRUE(a.path().empty());
  EXPECT_EQ(a.time_counter(), 0);
  EXPECT_FALSE(a.pending_snapshot());
  EXPECT_EQ(a.owner(s, {2, 0}), std::nullopt);
  EXPECT_EQ(a.owner(s, {4, 0}), std::nullopt);  // peer entries too
  // after the reset the path is rebuilt with timestamps from 1, and the last-sent signature is gone
  a.choose_goal(s);
  EXPECT_EQ(a.path(), (Path{{2, 0}, {4, 0}}));
  EXPECT_EQ(a.time(s, {2, 0}), 2.0);
  out.clear();
  a.outbound(s, out);
  EXPECT_EQ(out.size(), 2u);
}

TEST(PiStall, ResetForgetsLastSentSignatureSoEmptyPathIsAnnouncedAgain) {
  auto s = make_state(0, {0, 0}, {{2, 0}});
  PiAllocator a(cfg_b(1));
  a.choose_goal(s);
  std::vector<Payload> out;
  a.outbound(s, out);
  s.active.erase({2, 0});
  a.choose_goal(s);
  a.outbound(s, out);  // clear path sent, last signature = ()
  ASSERT_EQ(out.size(), 2u);
  a.recover_stalled(s);
  a.set_entry(s, {7, 7}, 0, 0.0, 1.0);  // stale invalid own entry -> pending after choose_goal
  a.choose_goal(s);
  out.clear();
  a.outbound(s, out);
  ASSERT_EQ(out.size(), 1u);  // the signature was forgotten: () != none
  EXPECT_EQ(std::get<PiClearPath>(out[0]).timestamp, 1.0);
}

}  // namespace
}  // namespace mrtb
