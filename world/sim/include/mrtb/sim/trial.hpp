#pragma once
// One trial: its full specification, the engine that is the clock and sequencer (model.md §4), and its
// outcome. The engine owns world truth, the trial RNG, the bus and the wake queue; robots reach it only
// through the publish / moved / backoff-draw calls, so the in-process runner and the DDS world process
// drive the same code.
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <queue>
#include <string>
#include <vector>

#include "mrtb/agents/allocator.hpp"
#include "mrtb/agents/message.hpp"
#include "mrtb/agents/shell.hpp"
#include "mrtb/netem/channel.hpp"
#include "mrtb/sim/events.hpp"
#include "mrtb/world/pyrandom.hpp"
#include "mrtb/world/scenario.hpp"
#include "mrtb/world/truth.hpp"

namespace mrtb {

struct SchedulerConfig {
  double async_step_mean_s = 1.60;
  double async_step_jitter_s = 0.10;
  double async_min_delay_s = 1.50;
  double async_max_delay_s = 1.70;
  double async_initial_spread_s = 0.10;  // x mean
};

struct CapsConfig {
  long max_events = 20000;  // study value (reference default 50 000)
  long max_stagnant_events = 2000;
};

struct TrialSpec {
  int grid_side = 19;
  int robots = 4;
  std::vector<Cell> starts;  // per robot
  Cell heading{1, 0};        // every robot starts facing East
  Scenario scenario;
  uint64_t seed = 0;  // Random(seed) for this trial
  AllocatorConfig allocator;
  netem::ChannelConfig channel;
  ShellConfig shell;
  SchedulerConfig scheduler;
  CapsConfig caps;
};

enum class TrialStatus { Completed, EventCap, Stagnation, Error };
const char* status_name(TrialStatus s);  // ok | event_cap | stagnation | error

// Bus-wide message counters of one trial (model.md §7.4), plus per-link counts.
struct BusCounters {
  int robots = 0;
  long sent_total = 0, delivered_total = 0, dropped_total = 0;
  long protected_sent = 0, unprotected_sent = 0, core_sent = 0, allocation_sent = 0;
  long protected_delivered = 0, unprotected_delivered = 0;
  std::vector<long> sent_by_robot, core_sent_by_robot, allocation_sent_by_robot;
  std::vector<long> delivered_to, dropped_to;
  std::vector<long> sent_by_category;                         // index = Category
  std::vector<long> link_sent, link_delivered, link_dropped;  // [s * N + r]
  // Bandwidth model (netem RateConfig), [s * N + r]: bytes of the sender's messages offered on the link,
  // messages dropped by the sender's full queue (also in link_dropped), total added rate delay of the
  // messages that passed the queue, in microseconds (rounded per message).
  std::vector<long> link_bytes, link_queue_dropped, link_rate_delay_us;
  explicit BusCounters(int n = 0);
};

// A message in flight or delivered: meta always, payload when the runner has it (in-process).
struct Envelope {
  int sender = -1;
  uint32_t seq = 0;
  Category category = Category::State;
  std::shared_ptr<const Message> msg;
  uint32_t bytes = 0;  // payload_bytes of the message
};

struct TrialOutcome {
  TrialStatus status = TrialStatus::Completed;
  std::string error;
  long events = 0;
  double clock = 0.0;
  std::optional<WorldTruth> truth;
  std::vector<ShellCounters> shell;  // per robot, from the robots
  BusCounters bus;
  std::string algorithm;  // allocator's table name, e.g. "ACBBA"
  uint64_t rng_draws = 0;
  std::vector<netem::TraceRecord> channel_trace;  // per (message, receiver) fates when channel.trace is on
};

class TrialEngine {
 public:
  explicit TrialEngine(const TrialSpec& spec);

  // ---- calls made on behalf of robots (in publish order) ----
  void on_publish(const Message& m);                                           // in-process: payload travels with it
  void on_publish_meta(int sender, uint32_t seq, Category c, uint32_t bytes);  // DDS world: meta + size
  void on_move(int rid, Cell pos, double now);
  double backoff_draw(double hi);

  // ---- the loop (model.md §4.2) ----
  void schedule_initial_wakes();  // after every robot's initial state publish
  // Pops the next wake, sets the clock and pumps due deliveries into the receivers' inboxes.
  // False when the queue is empty.
  bool next_event(int& rid, double& clock);
  std::vector<Envelope>& inbox(int rid) { return inboxes_[size_t(rid)]; }
  // Accounts the step just run; false when the trial has ended (done, or a cap hit).
  bool finish_step(int rid, const StepResult& r);

  bool done() const { return ended_; }
  TrialStatus status() const { return status_; }
  const std::string& error() const { return error_; }
  long events() const { return events_; }
  double clock() const { return clock_; }
  const WorldTruth& truth() const { return truth_; }
  const BusCounters& bus() const { return bus_; }
  uint64_t rng_draws() const { return rng_.draws(); }
  const TrialSpec& spec() const { return spec_; }
  netem::Channel& channel() { return channel_; }
  void fail(TrialStatus s, const std::string& why);
  // DDS world: record, per receiver, the messages the channel dropped (off by default; the receiver's
  // netem shim discards them). The list is the caller's to clear.
  void set_record_drops(bool on) { record_drops_ = on; }
  // The event log (docs/observing.md): publishes, per-receiver fates and moves go to `sink` as the
  // engine decides them, and assemble_outcome reports the end. Off (null) by default; the sink only
  // observes (no draw, no decision depends on it).
  void set_event_sink(EventSink* sink) { sink_ = sink; }
  EventSink* event_sink() const { return sink_; }
  std::vector<Envelope>& dropped(int rid) { return dropped_[size_t(rid)]; }

 private:
  struct Wake {
    double time;
    long seq;
    int rid;
  };
  struct WakeLater {
    bool operator()(const Wake& a, const Wake& b) const { return a.time != b.time ? a.time > b.time : a.seq > b.seq; }
  };
  struct Pending {
    double time;
    long seq;
    int receiver;
    Envelope env;
  };
  struct PendingLater {
    bool operator()(const Pending& a, const Pending& b) const {
      return a.time != b.time ? a.time > b.time : a.seq > b.seq;
    }
  };
  void publish(Envelope env);
  double interval_for(const StepResult& r);

  TrialSpec spec_;
  PyRandom rng_;
  netem::Channel channel_;
  WorldTruth truth_;
  BusCounters bus_;
  std::priority_queue<Wake, std::vector<Wake>, WakeLater> wakes_;
  std::priority_queue<Pending, std::vector<Pending>, PendingLater> deliveries_;
  std::vector<std::vector<Envelope>> inboxes_;
  bool record_drops_ = false;
  EventSink* sink_ = nullptr;
  std::vector<std::vector<Envelope>> dropped_;
  long wake_seq_ = 0;
  long delivery_seq_ = 0;
  double clock_ = 0.0;
  long events_ = 0;
  long stagnant_ = 0;
  int last_completed_ = -1;
  std::vector<Cell> last_positions_;
  bool ended_ = false;
  TrialStatus status_ = TrialStatus::Completed;
  std::string error_;
};

// The trial loop both runners drive (model.md §4.2), written once: pops the wakes in order (due deliveries
// go into the receivers' inboxes), has `step` run the woken robot's step at that clock with its inbox
// (the robot's actions reach the engine through the driver while it runs), empties the inbox (and the
// DDS world's dropped list) and accounts the step, until the trial ends; a queue that runs empty
// before the mission ends fails the trial. Exceptions from `step` propagate to the caller.
using StepFn = std::function<StepResult(int rid, double clock, std::vector<Envelope>& inbox)>;
void run_event_loop(TrialEngine& engine, const StepFn& step);

// The outcome of an ended trial: the engine's status, truth, bus, draws and channel trace, and the
// robots' own counters and allocator name. Reports the end to the engine's event sink, if any.
TrialOutcome assemble_outcome(TrialEngine& engine, std::vector<ShellCounters> shell, std::string algorithm);

// The allocator settings every robot of this trial is built with: spec.allocator with the trial's seed
// (which seeds a plugin's own stream). Both runners build their allocators from it.
AllocatorConfig trial_allocator(const TrialSpec& spec);

// The step record of robot `shell` after its step at `t` returned `r` (both runners build it here).
StepEvent step_event(const RobotShell& shell, double t, const StepResult& r);

// The in-process runner: the engine plus N robot shells in this process; `sink` (optional) receives the
// trial's events.
TrialOutcome run_trial_inproc(const TrialSpec& spec, EventSink* sink = nullptr);

}  // namespace mrtb
