#pragma once
// What happens in a trial, as records, and the sink a runner reports them to (the event log,
// docs/observing.md). Every runner and both clocks report through this one interface: the in-process
// runner and the DDS world (virtual clock) from the trial engine, the real-time world from its grid
// truth and the agents' reports. Times are simulated seconds (in real time: wall seconds since the
// trial's start divided by the scale). A sink must not change what the trial does.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "mrtb/core/cell.hpp"
#include "mrtb/robot/message.hpp"
#include "mrtb/robot/shell.hpp"

namespace mrtb {

// Why a (message, receiver) pair was not delivered.
enum class DropCause : uint8_t {
  Model,      // the channel model's loss decision (Bernoulli, Gilbert-Elliott, link matrix, replay ...)
  Partition,  // a scheduled partition separated sender and receiver
  Blackout,   // a scheduled blackout of the sender or receiver
  Queue,      // the sender's rate-limited queue was full (netem rate)
  Late,       // real time: arrived after the trial ended (never delivered)
};
inline const char* drop_cause_name(DropCause c) {
  switch (c) {
    case DropCause::Model: return "model";
    case DropCause::Partition: return "partition";
    case DropCause::Blackout: return "blackout";
    case DropCause::Queue: return "queue";
    case DropCause::Late: return "late";
  }
  return "?";
}

// One wake of one robot, after its step ran.
struct StepEvent {
  int robot = 0;
  double t = 0.0;
  Cell pos, heading;
  StepReason reason = StepReason::Idle;
  bool moved = false;
  std::optional<Cell> goal;  // current goal after the step
  std::vector<Cell> bundle;  // the allocator's bundle / claimed tasks, in its order (may be empty)
  std::vector<Cell> path;    // the planned path from pos to the goal (may be empty)
};

// A robot's wake begins (virtual time: the engine pops it and hands the robot every delivery due by
// then, counting them as delivered; its step's records and its StepEvent follow).
struct WakeEvent {
  int robot = 0;
  double t = 0.0;
};

// One published message (before any per-receiver decision).
struct PublishEvent {
  int sender = 0;
  uint32_t seq = 0;
  Category category = Category::State;
  uint32_t bytes = 0;
  double t = 0.0;
};

// The fate of one (message, receiver) pair: delivered at `t` (its due time), or dropped.
struct FateEvent {
  int sender = 0;
  uint32_t seq = 0;
  int receiver = 0;
  bool delivered = true;
  double t = 0.0;  // delivered: the delivery time; dropped: the decision time
  DropCause cause = DropCause::Model;
};

// A completed move as world truth recorded it, and the target visit it made (if any).
struct MoveEvent {
  int robot = 0;
  double t = 0.0;
  Cell from, to;
  int target = -1;             // 1-based scenario index of the target in `to`, -1 when none
  bool first_visit = false;    // this move completed the target (first completion)
};

// Two robots in one cell at once (`swap` false) or crossing each other's cells in one move (`swap`
// true): robot `a` moved into `cell`, which `b` held (or, a swap, `b` had just left it for `a`'s old
// cell). Both clocks find them with one rule (CollisionWatch, mrtb/sim/collisions.hpp); the shell's
// intent protocol does not exclude them (docs/testbed.md, "What differs from virtual time", item 4).
struct CollisionEvent {
  double t = 0.0;
  int a = 0, b = 0;
  Cell cell;
  bool swap = false;
};

struct EndEvent {
  double t = 0.0;
  long events = 0;
  std::string status;  // status_name(): ok | event_cap | stagnation | error
  std::string reason;  // the error text, empty when ok
};

class EventSink {
 public:
  virtual ~EventSink() = default;
  virtual void step(const StepEvent& e) = 0;
  virtual void publish(const PublishEvent& e) = 0;
  virtual void fate(const FateEvent& e) = 0;
  virtual void move(const MoveEvent& e) = 0;
  virtual void collision(const CollisionEvent& e) = 0;
  virtual void end(const EndEvent& e) = 0;
  // Optional (the real-time clock has no wake order to report): default ignores it.
  virtual void wake(const WakeEvent&) {}
};

}  // namespace mrtb
