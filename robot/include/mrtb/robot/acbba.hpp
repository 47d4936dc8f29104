#pragma once
// ACBBA: asynchronous consensus-based bundle allocation as implemented by the reference (model.md §9).
// One instance per robot. Per-cell tables are flat vectors indexed by Grid::index(cell); they are sized
// lazily from the robot's grid on the first call.
#include <optional>
#include <string>
#include <vector>

#include "mrtb/robot/allocator.hpp"

namespace mrtb {

class AcbbaAllocator final : public Allocator {
 public:
  static constexpr double kRewardFactor = 5.0;

  // One consensus-table entry (model.md §9). winner none <=> bid NO_BID and time NO_TIME.
  struct Entry {
    std::optional<int> winner;
    double bid = kNoBid;
    double time = kNoTime;
  };

  explicit AcbbaAllocator(const AllocatorConfig& cfg);

  std::string name() const override { return "ACBBA"; }
  std::optional<Cell> choose_goal(RobotState& robot) override;
  void outbound(RobotState& robot, std::vector<Payload>& out) override;
  void receive(RobotState& robot, int sender, const Payload& payload) override;
  bool recover_stalled(RobotState& robot) override;

  // --- Inspection (tests, debugging) ---
  int bundle_length() const { return B_; }
  const std::vector<Cell>& path() const { return path_; }
  std::vector<Cell> bundle() const override { return path_; }
  Entry entry(Cell c) const;  // a missing entry reads as (none, NO_BID, NO_TIME)
  int bid_counter() const { return bid_counter_; }
  bool pending_snapshot() const { return pending_snapshot_; }
  bool last_collision_active() const { return last_collision_active_; }
  // Cells with a queued outbound entry (unordered).
  std::vector<Cell> pending_cells() const;

  // model.md §9 set_entry: normalise, write, and queue a delta (no bundle metadata) if queue && changed.
  // Returns `changed`. Public so tests can prepare a local table directly.
  bool set_entry(RobotState& robot, Cell c, std::optional<int> w, double b, double t, bool queue);

 private:
  struct Sig {
    bool present = false;
    std::optional<int> winner;
    double bid = kNoBid;
    double time = kNoTime;
  };

  void ensure(const RobotState& robot);
  int idx(Cell c) const { return grid_.index(c); }
  bool mine(const RobotState& robot, Cell c) const;
  bool in_path(Cell c) const;
  void queue_delta(const RobotState& robot, Cell c, std::optional<int> w, double b, double t, bool with_bundle);
  void clear_invalid(RobotState& robot);
  void repair(RobotState& robot);
  void truncate_from(RobotState& robot, size_t i);
  void build(RobotState& robot);
  void sync_goal(RobotState& robot) const;
  bool decide(RobotState& robot, Cell c, int s, std::optional<int> w_in, double b_in, double t_in);
  void candidates(const RobotState& robot, std::vector<Cell>& out) const;

  // decision-table actions (model.md §9); each returns `changed`
  bool act_update_rb(RobotState& robot, Cell c, std::optional<int> w, double b, double t);
  bool act_update(RobotState& robot, Cell c, std::optional<int> w, double b, double t);
  bool act_leave_rb(RobotState& robot, Cell c);
  bool act_reset_rb(RobotState& robot, Cell c, std::optional<int> w, double b, double t);
  bool act_update_time_rb(RobotState& robot, Cell c);

  int B_;
  std::optional<int> max_candidates_;
  Grid grid_{0};

  // consensus table
  std::vector<int> winner_;  // -1 = none
  std::vector<double> bid_;
  std::vector<double> time_;

  std::vector<Cell> path_;
  int bid_counter_ = 0;
  bool pending_snapshot_ = false;
  bool last_collision_active_ = false;

  // pending[cell] -> payload
  std::vector<AcbbaEntry> pend_;
  std::vector<char> has_pend_;
  std::vector<char> in_list_;
  std::vector<int> pend_list_;
  // last_sent[cell] -> signature
  std::vector<Sig> last_sent_;

  // scratch
  std::vector<Cell> cand_;
  std::vector<int> order_scratch_;
  std::vector<char> bundle_mark_;
};

}  // namespace mrtb
