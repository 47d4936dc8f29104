#pragma once
// The reference A* (model.md §6), with its exact expansion order, stale-entry handling and FIFO ties.
#include <vector>

#include "mrtb/core/cell.hpp"
#include "mrtb/core/name_value.hpp"
#include "mrtb/robot/robot_state.hpp"

namespace mrtb {

struct PlannerConfig {
  double move_cost = 1.0;
  double turn_cost = 0.3;
  double visited_step_penalty = 4.0;
  double reward_factor = 5.0;
  double min_step_cost = 0.01;
  // The `planner:` section (mrtb/core/name_value.hpp).
  template <class A>
  void Serialize(A* a) {
    a->Visit(MRTB_NVP(move_cost));
    a->Visit(MRTB_NVP(turn_cost));
    a->Visit(MRTB_NVP(visited_step_penalty));
    a->Visit(MRTB_NVP(reward_factor));
    a->Visit(MRTB_NVP(min_step_cost), Bound::above(0));
  }
};

class AStarPlanner {
 public:
  AStarPlanner(Grid grid, PlannerConfig cfg);
  // Path start..goal inclusive; [start] if start == goal; [] on failure.
  // `target_p(c)` is 1 for cells in `active`, else 0.
  std::vector<Cell> plan(Cell start, Cell heading, Cell goal, const CellSet& active, const CellSet& searched,
                         const CellSet& blocked);
  long expansions() const { return expansions_; }

 private:
  struct Entry {
    double prio;
    long tie;
    int cell;
    int dir;
  };
  Grid grid_;
  PlannerConfig cfg_;
  std::vector<double> g_;
  std::vector<int> parent_;  // -1 = start (none), -2 = unset
  std::vector<Entry> heap_;
  long expansions_ = 0;
};

}  // namespace mrtb
