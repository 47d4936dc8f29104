#include "mrtb/robot/planner.hpp"

#include <algorithm>
#include <cmath>

namespace mrtb {

AStarPlanner::AStarPlanner(Grid grid, PlannerConfig cfg)
    : grid_(grid), cfg_(cfg), g_(size_t(grid.cells())), parent_(size_t(grid.cells())) {}

std::vector<Cell> AStarPlanner::plan(Cell start, Cell heading, Cell goal, const CellSet& active,
                                     const CellSet& searched, const CellSet& blocked) {
  if (start == goal) return {start};
  if (blocked.contains(goal)) return {};
  std::fill(parent_.begin(), parent_.end(), -2);
  const int G = grid_.side;
  const int sidx = grid_.index(start), gidx = grid_.index(goal);
  g_[size_t(sidx)] = 0.0;
  parent_[size_t(sidx)] = -1;
  heap_.clear();
  // Min-heap on (prio, tie); ties are unique so the order is total.
  auto greater = [](const Entry& a, const Entry& b) { return a.prio != b.prio ? a.prio > b.prio : a.tie > b.tie; };
  long tie = 0;
  heap_.push_back({0.0, 0, sidx, dir_index(heading)});
  while (!heap_.empty()) {
    std::pop_heap(heap_.begin(), heap_.end(), greater);
    Entry e = heap_.back();
    heap_.pop_back();
    if (e.cell == gidx) break;
    ++expansions_;
    const int cx = e.cell / G, cy = e.cell % G;
    const double gcur = g_[size_t(e.cell)];
    for (int s = 0; s < 4; ++s) {
      const int nx = cx + kDirs[size_t(s)].x, ny = cy + kDirs[size_t(s)].y;
      if (nx < 0 || ny < 0 || nx >= G || ny >= G) continue;
      const Cell nc{nx, ny};
      const int nidx = nx * G + ny;
      if (nidx != gidx && blocked.contains(nc)) continue;
      int turns;
      if (e.dir < 0)
        turns = 1;  // unknown heading: treat as a quarter turn (never happens)
      else if (s == e.dir)
        turns = 0;
      else if ((s + 2) % 4 == e.dir)
        turns = 2;
      else
        turns = 1;
      double base = cfg_.move_cost + cfg_.turn_cost * turns;
      if (searched.contains(nc)) base += cfg_.visited_step_penalty;
      double bonus = cfg_.reward_factor * (active.contains(nc) ? 1.0 : 0.0);
      bonus = std::min(std::max(bonus, 0.0), std::max(0.0, base - cfg_.min_step_cost));
      double step = std::max(cfg_.min_step_cost, base - bonus);
      double nw = gcur + step;
      if (parent_[size_t(nidx)] == -2 || nw < g_[size_t(nidx)]) {
        g_[size_t(nidx)] = nw;
        parent_[size_t(nidx)] = e.cell;
        ++tie;
        heap_.push_back({nw + double(std::abs(nx - goal.x) + std::abs(ny - goal.y)), tie, nidx, s});
        std::push_heap(heap_.begin(), heap_.end(), greater);
      }
    }
  }
  if (parent_[size_t(gidx)] == -2) return {};
  std::vector<Cell> path;
  for (int c = gidx; c != -1; c = parent_[size_t(c)]) path.push_back(grid_.cell(c));
  std::reverse(path.begin(), path.end());
  return path;
}

}  // namespace mrtb
