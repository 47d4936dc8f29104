#pragma once
// PI (performance impact) allocator, model.md §10 (with the interface of model.md §8 and the checklist of 12).
//
// Per robot: a consensus table owner/significance/timestamp per cell, an ordered path of at most B
// task cells, a per-robot timestamp counter, a "pending snapshot" flag and the signature of the last
// announced path. Costs are probability-discounted Manhattan legs (|a-b|_1 / 6 into an active task).
#include <optional>
#include <tuple>
#include <vector>

#include "mrtb/robot/allocator.hpp"

namespace mrtb {

class PiAllocator final : public Allocator {
 public:
  static constexpr double kProbGain = 5.0;
  static constexpr double kServiceCost = 0.0;

  explicit PiAllocator(const AllocatorConfig& cfg);

  std::string name() const override { return "PI"; }
  std::optional<Cell> choose_goal(RobotState& robot) override;
  void outbound(RobotState& robot, std::vector<Payload>& out) override;
  void receive(RobotState& robot, int sender, const Payload& payload) override;
  bool recover_stalled(RobotState& robot) override;

  // ---- Cost measures (model.md §10); public so the unit tests can check them directly ----
  // Effective cost of the leg a -> b: |a-b|_1 / (1 + PROB_GAIN * p_hat(b)); 0 for a zero-length leg.
  double leg_cost(const RobotState& robot, Cell a, Cell b) const;
  // C(L): the legs pos -> L[0] -> ... summed in order, clamped to [0, INF].
  double route_cost(const RobotState& robot, const Cell* cells, int n) const;
  double route_cost(const RobotState& robot, const std::vector<Cell>& cells) const {
    return route_cost(robot, cells.data(), int(cells.size()));
  }
  // Significance of path[i] = max(0, C(path) - C(path without i)).
  double significance(const RobotState& robot, const std::vector<Cell>& path, int i) const;
  // (k, mc): the first insertion index of c into path that attains the minimum marginal cost.
  std::pair<int, double> best_insertion(const RobotState& robot, const std::vector<Cell>& path, Cell c) const;

  // ---- Read-only views of the state (for tests and debugging) ----
  const std::vector<Cell>& path() const { return path_; }
  std::vector<Cell> bundle() const override { return path_; }
  std::optional<int> owner(const RobotState& robot, Cell c) const;
  double sig(const RobotState& robot, Cell c) const;
  double time(const RobotState& robot, Cell c) const;
  long time_counter() const { return time_counter_; }
  bool pending_snapshot() const { return pending_; }
  int bundle_length() const { return B_; }

  // Test hook: write a table entry directly (owner none clears the entry).
  void set_entry(const RobotState& robot, Cell c, std::optional<int> owner, double sig, double time);

 private:
  using Sig = std::vector<std::tuple<Cell, double, double>>;

  void ensure(const RobotState& robot);
  int idx(const RobotState& robot, Cell c) const { return robot.grid.index(c); }
  bool in_path(Cell c) const;
  void clear_entry(int i);
  double p_hat(const RobotState& robot, Cell c) const;
  void refresh_normalizer(const RobotState& robot);
  double next_time() { return double(++time_counter_); }

  void clear_invalid_cells(RobotState& robot);
  void release_own_path(RobotState& robot);
  void repair(RobotState& robot);
  void refresh_own_entries(RobotState& robot);
  void build(RobotState& robot);
  void clear_sender_not_in(RobotState& robot, int sender, const std::vector<Cell>& keep);
  void sync_goal(RobotState& robot);
  void collect_candidates(const RobotState& robot);

  AllocatorConfig cfg_;
  int B_ = 3;

  int cells_ = 0;             // grid cells the tables are sized for
  std::vector<int> owner_;    // -1 = none
  std::vector<double> sig_;   // kInf = missing
  std::vector<double> time_;  // kNoTime = missing
  std::vector<Cell> path_;
  long time_counter_ = 0;
  bool pending_ = false;
  std::optional<Sig> last_sent_;
  double normalizer_ = 1.0;
  bool last_collision_active_ = false;

  // scratch
  std::vector<Cell> cand_;
  std::vector<Cell> scratch_;
  Sig sig_scratch_;
};

}  // namespace mrtb
