#pragma once
// Grid truth in real time (testbed.clock realtime; docs/testbed.md "Real time"): the world's rules for
// the agents' step reports, as plain C++ (no DDS) so they are tested on their own. The agents step on
// their own clocks and report each step with its simulated time and the time of their next step (a
// promise that nothing of that agent comes earlier). The referee takes the reports in simulated-time
// order (next_robot), checks every action against world truth and the scheduler's rules, applies the
// moves to the trial engine's truth (visits, credit, and collisions: two robots in one cell, or two
// robots swapping cells, found by the engine's rule of both clocks, CollisionWatch), counts publishes
// and per-receiver fates, and ends the trial when every target is done, on stagnation in simulated
// time, or at the event cap. The DDS world (world/, world_realtime.cpp) only converts reports and
// waits for them.
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "mrtb/sim/events.hpp"
#include "mrtb/sim/trial.hpp"

namespace mrtb {

// A report that breaks a rule (the trial fails with this text).
struct RealtimeViolation : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// One action of a step report, in the order the robot's shell made it.
struct RtAction {
  enum class Kind { Publish, Fate, Move };
  Kind kind = Kind::Move;
  // Publish: seq, category, bytes. Fate: a received sample (sender, seq, category) delivered or dropped
  // (why) at `t`. Move: to cell `to` at `t`.
  uint32_t seq = 0;
  Category category = Category::State;
  uint32_t bytes = 0;
  int sender = -1;
  bool delivered = false;
  DropCause why = DropCause::Model;
  Cell to{0, 0};
  double t = 0.0;
};

struct RtStep {
  int robot = 0;
  double t_sim = 0;   // the step's simulated time
  double t_next = 0;  // the robot's next step is not before this
  std::vector<RtAction> actions;
};

class RealtimeReferee {
 public:
  // `engine` holds truth, channel and caps; `sink` (may be null) gets publishes, fates, moves and
  // collisions at their simulated times.
  RealtimeReferee(TrialEngine& engine, EventSink* sink);

  // The robot whose report can be the earliest: `queued[r]` is the time of r's first queued report, or
  // none (then r's promised next step time counts). Ties go to the lower robot id.
  int next_robot(const std::vector<std::optional<double>>& queued) const;
  double promised(int r) const { return horizon_[size_t(r)]; }

  // Checks and applies one report (throws RealtimeViolation). `now_sim`: the world's own clock in
  // simulated s, to reject a report from the future (clocks not consistent with the scale).
  // `is_step` false for the initial report (START: the initial publishes, no event counted).
  void apply(const RtStep& s, double now_sim, bool is_step = true);

  // The trial has ended (completed, stagnation, event cap): status and reason; none while it runs.
  const std::optional<std::pair<TrialStatus, std::string>>& ended() const { return end_; }
  long events() const { return events_; }
  double clock() const { return clock_; }
  const BusCounters& bus() const { return bus_; }
  const std::vector<CollisionEvent>& collisions() const { return e_.collisions(); }

  // A report's time may exceed the world's clock by this much (wall seconds) before it is "from the future".
  static constexpr double kFutureToleranceWallS = 1e-3;
  double scale = 1.0;  // wall s per simulated s (only for the tolerance above)

 private:
  void after_step(double t);
  TrialEngine& e_;
  EventSink* sink_;
  const TrialSpec& spec_;
  int n_;
  long events_ = 0;
  double clock_ = 0;
  BusCounters bus_;
  std::vector<double> horizon_, last_move_t_;
  std::vector<uint32_t> next_seq_;
  double stagnation_s_;
  double progress_t_ = 0;
  int progress_completed_ = 0;
  std::vector<Cell> progress_pos_;
  std::optional<std::pair<TrialStatus, std::string>> end_;
};

}  // namespace mrtb
