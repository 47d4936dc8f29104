#include <gtest/gtest.h>

#include "mrtb/robot/planner.hpp"

using namespace mrtb;

namespace {
struct Fixture {
  Grid g{19};
  CellSet active{g}, searched{g}, blocked{g};
  AStarPlanner planner{g, PlannerConfig{}};
  std::vector<Cell> plan(Cell s, Cell h, Cell goal) { return planner.plan(s, h, goal, active, searched, blocked); }
};
using P = std::vector<Cell>;
const Cell N{0, 1}, E{1, 0}, S{0, -1}, W{-1, 0};
}  // namespace

TEST(Planner, StraightLineWhenFacingTheGoal) {
  Fixture f;
  EXPECT_EQ(f.plan({0, 0}, E, {3, 0}), (P{{0, 0}, {1, 0}, {2, 0}, {3, 0}}));
}

TEST(Planner, TurnCostPrefersTurningLate) {
  Fixture f;
  // Facing east: E,E,N,N costs 1+1+1.3+1 = 4.3; turning first costs 4.6.
  EXPECT_EQ(f.plan({0, 0}, E, {2, 2}), (P{{0, 0}, {1, 0}, {2, 0}, {2, 1}, {2, 2}}));
  // Facing north the same goal is reached north first.
  EXPECT_EQ(f.plan({0, 0}, N, {2, 2}), (P{{0, 0}, {0, 1}, {0, 2}, {1, 2}, {2, 2}}));
}

TEST(Planner, ReversalIsTwoTurns) {
  Fixture f;
  // Facing west, going east one cell: reversal (1 + 0.6) is still cheaper than any detour.
  EXPECT_EQ(f.plan({5, 5}, W, {6, 5}), (P{{5, 5}, {6, 5}}));
}

TEST(Planner, VisitedCellPenaltyMakesTheRobotAvoidItsOwnTrail) {
  Fixture f;
  f.searched.insert({1, 1});
  auto p = f.plan({0, 1}, E, {2, 1});
  ASSERT_EQ(p.size(), 5u);  // a 4-move detour (cost 4.9) beats 1 + (1 + 4) through the trail
  EXPECT_EQ(std::count(p.begin(), p.end(), Cell{1, 1}), 0);
}

TEST(Planner, ActiveTargetCellsAreNearlyFree) {
  Fixture f;
  // Without a target: E then N (1 + 1.3). With an active target at (0,1): N then E (0.01 + 1.3).
  EXPECT_EQ(f.plan({0, 0}, E, {1, 1}), (P{{0, 0}, {1, 0}, {1, 1}}));
  f.active.insert({0, 1});
  EXPECT_EQ(f.plan({0, 0}, E, {1, 1}), (P{{0, 0}, {0, 1}, {1, 1}}));
}

TEST(Planner, EqualCostTiesGoToTheEarlierPush) {
  Fixture f;
  // Facing north at (2,2), goal (2,0) behind with (2,1) blocked: the east and west detours both cost
  // 4.9. East is pushed before west (N, E, S, W order) and the strict '<' keeps the first parent.
  f.blocked.insert({2, 1});
  EXPECT_EQ(f.plan({2, 2}, N, {2, 0}), (P{{2, 2}, {3, 2}, {3, 1}, {3, 0}, {2, 0}}));
}

TEST(Planner, BlockedCellsAreAvoidedButABlockedGoalFails) {
  Fixture f;
  f.blocked.insert({1, 0});
  auto p = f.plan({0, 0}, E, {2, 0});
  EXPECT_EQ(std::count(p.begin(), p.end(), Cell{1, 0}), 0);
  EXPECT_EQ(p.back(), (Cell{2, 0}));
  f.blocked.insert({2, 0});
  EXPECT_TRUE(f.plan({0, 0}, E, {2, 0}).empty());
}

TEST(Planner, StartEqualsGoalGivesOneCell) {
  Fixture f;
  EXPECT_EQ(f.plan({4, 4}, E, {4, 4}), (P{{4, 4}}));
}

TEST(Planner, UnreachableGoalFails) {
  Grid g{3};
  CellSet active{g}, searched{g}, blocked{g};
  blocked.insert({1, 0});
  blocked.insert({1, 1});
  blocked.insert({1, 2});
  AStarPlanner planner{g, PlannerConfig{}};
  EXPECT_TRUE(planner.plan({0, 0}, E, {2, 2}, active, searched, blocked).empty());
}
