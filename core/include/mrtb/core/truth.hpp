#pragma once
// World truth (model.md §3): cell visit records, target records and the per-robot credit that depends on
// them. Independent of what any robot believes.
#include <optional>
#include <vector>

#include "mrtb/core/cell.hpp"

namespace mrtb {

struct TargetRecord {
  int index = 0;  // 1-based, scenario order
  Cell cell;
  std::optional<double> first_completion_time;
  int first_finder = -1;
  int total_visits = 0;
  bool completed() const { return first_completion_time.has_value(); }
  int duplicate_visits() const { return total_visits > 1 ? total_visits - 1 : 0; }
};

// Counters credited by world truth on a robot's move (model.md §5.5 steps 6-7, 3.11).
struct RobotCredit {
  int steps_total = 0;
  int unique_cells_contributed = 0;
  int system_revisits_by_robot = 0;
  int targets_found = 0;
  int task_cell_revisits = 0;
};

class WorldTruth {
 public:
  WorldTruth(Grid grid, const std::vector<Cell>& targets, const std::vector<Cell>& starts);

  // A completed move of robot `rid` into `cell` at `now`: visit record, target visit, credit.
  // Returns true if the cell is a target (a target visit happened).
  bool apply_move(int rid, Cell cell, double now);

  Cell position(int rid) const { return positions_[size_t(rid)]; }
  const std::vector<Cell>& positions() const { return positions_; }
  const std::vector<Cell>& starts() const { return starts_; }
  const std::vector<TargetRecord>& targets() const { return targets_; }
  const std::vector<RobotCredit>& credit() const { return credit_; }
  int completed_count() const { return completed_; }
  bool all_completed() const { return completed_ == int(targets_.size()); }
  int unique_cells_visited() const { return unique_cells_; }
  int system_revisits() const;  // sum over cells of max(0, entries - 1)
  int entries(Cell c) const { return entries_[size_t(grid_.index(c))]; }

 private:
  bool record_visit(int rid, Cell c);  // true if the cell had been entered before
  Grid grid_;
  std::vector<Cell> starts_;
  std::vector<Cell> positions_;
  std::vector<int> entries_;
  std::vector<int> target_at_;  // cell index -> target index (0-based) or -1
  std::vector<TargetRecord> targets_;
  std::vector<RobotCredit> credit_;
  int completed_ = 0;
  int unique_cells_ = 0;
};

// The reference's Gini (model.md §12) over non-negative values.
double gini(std::vector<double> values);

}  // namespace mrtb
