#pragma once
// The robot shell (model.md §5): movement, turns, intent sync, protected collision intents, perception
// snapshot, local completion, blocked-goal rules, stall recovery and counters. It talks to the world
// only through ShellHost, so the same code runs in-process and inside an agent process.
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "mrtb/robot/allocator.hpp"
#include "mrtb/robot/message.hpp"
#include "mrtb/robot/planner.hpp"
#include "mrtb/robot/robot_state.hpp"

namespace mrtb {

enum class BlockedGoalRule { Legacy, Schedule };  // study data: Legacy random backoff; HEAD: Schedule
inline EnumNames<BlockedGoalRule> names_of(BlockedGoalRule) {
  static constexpr std::pair<BlockedGoalRule, const char*> k[] = {{BlockedGoalRule::Legacy, "legacy"},
                                                                  {BlockedGoalRule::Schedule, "schedule"}};
  return k;
}

struct ShellConfig {
  PlannerConfig planner{};
  double turn_quarter_s = 0.30;
  double replan_delay_s = 0.30;
  double no_goal_delay_s = 0.50;
  double collision_intent_settle_s = 0.10;
  double collision_goal_backoff_max_s = 5.0;
  std::vector<double> quarantine_schedule_s{5, 15, 45, 120};
  double stalled_allocation_recovery_s = 120.0;
  BlockedGoalRule blocked_goal_rule = BlockedGoalRule::Legacy;
  // The shell's part of the `timing:` section, and the `shell:` section (mrtb/core/name_value.hpp;
  // the planner is its own section).
  template <class A>
  void SerializeTiming(A* a) {
    a->Visit(MRTB_NVP(turn_quarter_s), Bound::at_least(0));
    a->Visit(MRTB_NVP(replan_delay_s), Bound::at_least(0));
    a->Visit(MRTB_NVP(no_goal_delay_s), Bound::at_least(0));
    a->Visit(MRTB_NVP(collision_intent_settle_s), Bound::at_least(0));
    a->Visit(MRTB_NVP(collision_goal_backoff_max_s), Bound::at_least(0));
    a->Visit(MRTB_NVP(quarantine_schedule_s), Bound::at_least(0));
    a->Visit(MRTB_NVP(stalled_allocation_recovery_s), Bound::at_least(0));
  }
  template <class A>
  void Serialize(A* a) {
    a->Visit(MRTB_NVP(blocked_goal_rule));
  }
};

enum class StepReason { Turn, IntentSync, PathFailed, NoGoal, Idle, Moved, TargetVisited, BlockedGoalBackoff };
const char* reason_name(StepReason r);

struct StepResult {
  StepReason reason = StepReason::Idle;
  bool moved = false;
  double time_cost_s = 0.0;  // used for reasons without a fixed interval (the backoff)
};

// What the shell needs from the world. The in-process runner implements it directly on the trial
// engine; the agent process buffers publishes/moves into its step report and asks the world process
// for the (rare) backoff draw.
class ShellHost {
 public:
  virtual ~ShellHost() = default;
  virtual void publish(const Message& msg) = 0;           // in publish order
  virtual void moved(int rid, Cell pos, double now) = 0;  // position changed (before `state` publish)
  virtual double backoff_draw(double hi) = 0;             // U(0, hi) from the trial stream
};

struct ShellCounters {
  int steps_total = 0;
  int task_cell_replans = 0;
  int path_replans = 0;
  int collision_prevention_events = 0;
  int blocked_task_quarantines = 0;
  double blocked_task_quarantine_time_s = 0.0;
  int maximum_quarantine_level = 0;
  int stall_recovery_count = 0;
  int messages_ignored = 0;  // allocation messages dropped by the receive filter
};

class RobotShell {
 public:
  RobotShell(int rid, int robot_count, Grid grid, Cell start, Cell heading, const std::vector<Cell>& targets,
             const ShellConfig& cfg, std::unique_ptr<Allocator> allocator, ShellHost* host);

  void start();                      // initial `state` broadcast (model.md §4.1 step 3)
  void deliver(const Message& msg);  // a delivered message (model.md §5.7, 3.6, 6 filter)
  StepResult step(double now);       // one wake (model.md §5.2)

  const RobotState& state() const { return st_; }
  const ShellCounters& counters() const { return ctr_; }
  Allocator& allocator() { return *alloc_; }
  const Allocator& allocator() const { return *alloc_; }
  uint32_t published() const { return seq_; }
  // The planned path from the current cell to the current goal (the last A* plan the shell acted on,
  // from where the robot now is); empty without a goal or plan. For the event log; draws nothing.
  std::vector<Cell> planned_path() const;

 private:
  struct Action {
    enum Kind { Turn, IntentSync, Move } kind;
    Cell target;
    Cell heading;
  };
  using IntentMap = std::vector<std::optional<Cell>>;  // per robot

  StepResult plan_next();
  StepResult execute_pending();
  StepResult complete_move(const Action& a);
  void queue_actions(Cell next);
  bool collision_blocked_by(Cell c, const std::vector<std::optional<Cell>>& cp, const IntentMap& ci) const;
  void record_collision_prevention(Cell c);
  std::optional<StepResult> blocked_goal_rule();
  void expire_quarantines();
  void complete_locally(Cell c);
  void set_intent(std::optional<Cell> c);
  void publish(Payload p);
  void publish_state();
  void publish_allocator_messages();
  void capture_perception();

  RobotState st_;
  ShellConfig cfg_;
  std::unique_ptr<Allocator> alloc_;
  ShellHost* host_;
  AStarPlanner planner_;
  ShellCounters ctr_;
  uint32_t seq_ = 0;

  std::deque<Action> pending_;
  std::vector<std::optional<Cell>> coll_pos_;
  IntentMap coll_intent_;
  // perception snapshot
  PeerMap snap_peers_;
  std::vector<std::optional<Cell>> snap_cp_;
  IntentMap snap_ci_;
  bool snap_pending_ = false;
  bool snap_initialized_ = false;
  // planning views of the current planning step
  PeerMap view_peers_;
  std::vector<std::optional<Cell>> view_cp_;
  IntentMap view_ci_;

  CellSet temp_blocked_next_;
  bool collision_counted_since_move_ = false;
  std::vector<std::pair<Cell, int>> blocked_goal_failures_;
  std::vector<std::pair<Cell, int>> quarantine_level_;
  std::optional<Cell> communicated_intent_;
  std::optional<Cell> last_published_state_pos_;
  std::optional<double> no_goal_since_;
  std::vector<Payload> outbox_;
  std::vector<Cell> last_path_;  // the last plan acted on (planned_path())
  CellSet blocked_scratch_;
  CellSet prior_tbn_;
};

}  // namespace mrtb
