#include <gtest/gtest.h>

#include "mrtb/core/truth.hpp"

using namespace mrtb;

TEST(Gini, ReferenceExamples) {
  EXPECT_DOUBLE_EQ(gini({0, 2}), 0.5);
  EXPECT_DOUBLE_EQ(gini({0, 0, 0, 10}), 0.75);
  EXPECT_DOUBLE_EQ(gini({3, 3, 3, 3}), 0.0);
  EXPECT_DOUBLE_EQ(gini({}), 0.0);
  EXPECT_DOUBLE_EQ(gini({0, 0}), 0.0);
  // order does not matter
  EXPECT_DOUBLE_EQ(gini({2, 0}), 0.5);
}

TEST(WorldTruth, StartsCountAsEntriesAndMovesCreditRobots) {
  WorldTruth w(Grid{5}, {{2, 0}, {3, 3}}, {{0, 0}, {0, 4}});
  EXPECT_EQ(w.unique_cells_visited(), 2);
  EXPECT_EQ(w.credit()[0].unique_cells_contributed, 1);
  EXPECT_FALSE(w.apply_move(0, {1, 0}, 1.0));
  EXPECT_TRUE(w.apply_move(0, {2, 0}, 2.5));  // first completion
  EXPECT_EQ(w.targets()[0].first_finder, 0);
  EXPECT_EQ(*w.targets()[0].first_completion_time, 2.5);
  EXPECT_EQ(w.credit()[0].targets_found, 1);
  EXPECT_TRUE(w.apply_move(1, {2, 0}, 3.0));  // a revisit of a completed target
  EXPECT_EQ(w.credit()[1].task_cell_revisits, 1);
  EXPECT_EQ(w.credit()[1].system_revisits_by_robot, 1);
  EXPECT_EQ(w.targets()[0].total_visits, 2);
  EXPECT_EQ(w.targets()[0].duplicate_visits(), 1);
  EXPECT_EQ(w.completed_count(), 1);
  EXPECT_FALSE(w.all_completed());
  EXPECT_EQ(w.system_revisits(), 1);
  EXPECT_EQ(w.position(1), (Cell{2, 0}));
  w.apply_move(1, {3, 3}, 4.0);
  EXPECT_TRUE(w.all_completed());
}
