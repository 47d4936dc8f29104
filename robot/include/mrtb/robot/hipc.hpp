#pragma once
// HIPC: implicit coordination through local team prediction (model.md §11, with 6 and 12).
//
// Each robot runs a greedy team-level task allocation over itself and its predictable peers (those
// whose `state` arrived and whose first-task predictions were not wrong 3+ times), keeps only its
// own portion (at most B cells) and claims it in a winner/bid/time table shared through
// `hipc_entry` snapshots. Stall recovery has two versions (model.md §11), chosen by
// AllocatorConfig::hipc_stall_recovery.
#include <optional>
#include <string>
#include <vector>

#include "mrtb/robot/allocator.hpp"

namespace mrtb {

class HipcAllocator final : public Allocator {
 public:
  static constexpr double kRewardFactor = 5.0;
  static constexpr int kBadPredLimit = 3;
  static constexpr int kPredictionToleranceCells = 0;

  explicit HipcAllocator(const AllocatorConfig& cfg);

  std::string name() const override { return "HIPC"; }
  std::optional<Cell> choose_goal(RobotState& robot) override;
  void outbound(RobotState& robot, std::vector<Payload>& out) override;
  void receive(RobotState& robot, int sender, const Payload& payload) override;
  bool recover_stalled(RobotState& robot) override;

  // ---- inspection (tests, debugging) ----
  struct Entry {
    std::optional<int> winner;
    double bid = kNoBid;
    double time = kNoTime;
  };
  int bundle_length() const { return B_; }
  const std::vector<Cell>& path() const { return path_; }
  std::vector<Cell> bundle() const override { return path_; }
  Entry entry(Cell c) const;
  int bad_count(int peer) const;
  std::optional<Cell> predicted_first(int peer) const;
  std::vector<Cell> pending_releases() const;  // sorted by cell
  int bid_counter() const { return bid_counter_; }
  bool pending_snapshot() const { return pending_snapshot_; }
  // The last team plan (index = robot id; empty for non-members).
  const std::vector<std::vector<Cell>>& team_plan() const { return plan_; }
  // Test hook: set a peer's bad-prediction count directly.
  void set_bad_count(int peer, int n);

 private:
  struct Signature {  // a peer's last seen bundle (model.md §11 step 1)
    bool set = false;
    bool cells_form = false;  // tuple of bundle cells, else ((x, y), order)
    std::vector<Cell> cells;
    Cell cell{};
    int order = -1;
  };
  struct SentItem {
    Cell cell;
    double bid;
    double time;
    bool operator==(const SentItem& o) const { return cell == o.cell && bid == o.bid && time == o.time; }
  };

  void ensure(const RobotState& robot);
  int idx(Cell c) const { return grid_.index(c); }
  void clear_entry(int i);
  // remember a cell that may hold a winner (only such cells are scanned by clears)
  void touch(int i) {
    if (!touched_flag_[size_t(i)]) {
      touched_flag_[size_t(i)] = 1;
      touched_.push_back(i);
    }
  }
  bool won_by_me(Cell c) const { return winner_[size_t(idx(c))] == rid_; }
  void repair(const RobotState& robot);
  void truncate_from(size_t i);
  void add_release(Cell c);
  void build(const RobotState& robot);
  void replace_if_changed(const RobotState& robot, const std::vector<Cell>& fresh);
  bool can_claim(Cell c, double bid) const;
  void sync_goal(RobotState& robot) const;
  void update_prediction_quality(int sender, const HipcEntry& m);
  void reset_plan_state();

  int B_;
  std::optional<int> max_candidates_;
  HipcStallRecovery stall_;

  bool init_ = false;
  int rid_ = 0;
  int n_ = 0;
  Grid grid_{};

  // consensus table, flat per cell (winner -1 = none)
  std::vector<int> winner_;
  std::vector<double> bid_;
  std::vector<double> time_;
  std::vector<int> touched_;
  std::vector<char> touched_flag_;

  std::vector<Cell> path_;
  int bid_counter_ = 0;
  bool pending_snapshot_ = false;
  std::optional<std::vector<SentItem>> last_sent_;
  std::vector<char> pending_release_;  // per cell index
  int pending_release_count_ = 0;
  bool last_collision_active_ = false;

  // prediction state, per robot id
  std::vector<int> bad_count_;
  std::vector<std::optional<Cell>> predicted_first_;
  std::vector<Signature> seen_;

  // scratch for the team allocation
  std::vector<std::vector<Cell>> plan_;
  std::vector<Cell> endpoint_;
  std::vector<char> in_team_;
  std::vector<char> assigned_;
  std::vector<Cell> candidates_;
  std::vector<SentItem> sig_scratch_;
};

}  // namespace mrtb
