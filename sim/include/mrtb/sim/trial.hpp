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

#include "mrtb/core/pyrandom.hpp"
#include "mrtb/core/scenario.hpp"
#include "mrtb/core/truth.hpp"
#include "mrtb/netem/channel.hpp"
#include "mrtb/robot/allocator.hpp"
#include "mrtb/robot/message.hpp"
#include "mrtb/robot/shell.hpp"
#include "mrtb/sim/collisions.hpp"
#include "mrtb/sim/events.hpp"

namespace mrtb {

struct TrialOutcome;

struct SchedulerConfig {
  double async_step_mean_s = 1.60;
  double async_step_jitter_s = 0.10;
  double async_min_delay_s = 1.50;
  double async_max_delay_s = 1.70;
  double async_initial_spread_s = 0.10;  // x mean
  // The scheduler's part of the `timing:` section (mrtb/core/name_value.hpp).
  template <class A>
  void Serialize(A* a) {
    a->Visit(MRTB_NVP(async_step_mean_s), Bound::at_least(0));
    a->Visit(MRTB_NVP(async_step_jitter_s), Bound::at_least(0));
    a->Visit(MRTB_NVP(async_min_delay_s), Bound::at_least(0));
    a->Visit(MRTB_NVP(async_max_delay_s), Bound::at_least(0));
    a->Visit(MRTB_NVP(async_initial_spread_s), Bound::at_least(0));
  }
};

// The largest cap a config may give (caps.max_events, caps.max_stagnant_events).
inline constexpr long kMaxCapEvents = 1000000000L;

struct CapsConfig {
  long max_events = 20000;  // study value (reference default 50 000)
  long max_stagnant_events = 2000;
  // The `caps:` section (mrtb/core/name_value.hpp).
  template <class A>
  void Serialize(A* a) {
    a->Visit(MRTB_NVP(max_events), Bound::range(1, double(kMaxCapEvents)));
    a->Visit(MRTB_NVP(max_stagnant_events), Bound::range(1, double(kMaxCapEvents)));
  }
};

// The sections a trial is run with, as the run config gives them and the trial description carries
// them (mrtb/description/sections.hpp reads and writes all six: allocator, channel, timing, planner,
// shell, caps). RunConfig and TrialSpec both hold one, so a trial's settings are one assignment.
struct TrialSettings {
  AllocatorConfig allocator;
  netem::ChannelConfig channel;
  ShellConfig shell;  // timing:, planner: and shell: (the planner is shell.planner)
  SchedulerConfig scheduler;
  CapsConfig caps;
};

struct TrialSpec : TrialSettings {
  int grid_side = 19;
  int robots = 4;
  std::vector<Cell> starts;  // per robot
  Cell heading{1, 0};        // every robot starts facing East
  Scenario scenario;
  uint64_t seed = 0;  // Random(seed) for this trial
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

// The counters of one published message and of one (message, receiver) fate, written once: the trial
// engine (virtual time) and the real-time world (from the agents' reports) both count with them.
void count_publish(BusCounters& bus, int sender, Category c, bool is_protected, uint32_t bytes);  // incl. link_sent / link_bytes to every other robot
void count_delivered(BusCounters& bus, int sender, int receiver, bool is_protected);
void count_dropped(BusCounters& bus, int sender, int receiver);

// The scheduler's timing rules, written once (model.md §4.2): the interval a step result asks for
// (one jitter draw from `rng` after a move) and a robot's initial wake (one draw when the spread is
// not 0). Virtual time draws from the trial stream, real time from each agent's own stream.
double step_interval(const ShellConfig& sh, const SchedulerConfig& sc, const StepResult& r, PyRandom& rng);
double initial_wake(const SchedulerConfig& sc, PyRandom& rng);
// The seed of robot `rid`'s own stream in real time (jitter, backoff, initial spread).
uint64_t realtime_agent_seed(uint64_t trial_seed, int rid);

// The delivered samples of one directed link in real time (docs/testbed.md "Real time", "Delivery per
// link"). A sample's lateness is its arrival at the receiver's shim minus its due time (publish time +
// the emulated delay), in wall ms: negative when it came early and was held until due. Its achieved
// delay is when it became available to the robot (its due time, or its arrival when that was later)
// minus its publish time, in simulated seconds, next to the emulated delay it was given.
struct LinkDelivery {
  int sender = 0, receiver = 0;
  long samples = 0;  // samples the receiver's channel delivered on this link (held ones included)
  long late = 0;     // of those, arrived more than the late tolerance after their due time
  double lateness_ms_p50 = 0, lateness_ms_p99 = 0, lateness_ms_max = 0;
  double emulated_delay_s_mean = 0;
  double achieved_delay_s_mean = 0, achieved_delay_s_max = 0;
};
// One delivered sample as the receiver's shim saw it: its emulated delay (due - publish) and its
// lateness (arrival - due), both in simulated seconds.
struct DeliverySample {
  int sender = 0, receiver = 0;
  double delay_s = 0, lateness_s = 0;
};
// The p-quantile of `v` (sorted in place; the nearest rank): 0 for none.
double realtime_quantile(std::vector<double>& v, double p);
// Per directed link s -> r with s != r, in (s, r) order, every link listed (samples 0 when none came):
// the samples' figures at `scale` (wall s per simulated s), late counted past `tolerance_ms` (wall).
std::vector<LinkDelivery> link_deliveries(const std::vector<DeliverySample>& samples, int robots, double scale,
                                          double tolerance_ms);

// Real-time figures of one trial (absent in virtual time). Lateness: how late a robot's step timer
// fired (robot's CLOCK_MONOTONIC), in wall ms and as a share of the shortest step interval at the scale
// (min_interval_s x scale: the interval the verdict's timer criterion names); latency: DDS publish ->
// arrival at the receiver, in wall milliseconds (both stamps CLOCK_MONOTONIC of the one host).
struct RealtimeFigures {
  double scale = 1.0;
  double lateness_p50 = 0, lateness_p99 = 0, lateness_max = 0;  // shares of the shortest step interval
  double lateness_ms_p99 = 0;  // the same timers' lateness in wall ms (what keeping up is judged by)
  double latency_ms_p50 = 0, latency_ms_p99 = 0;
  long late_samples = 0;       // delivered samples that arrived more than late_tolerance_ms() after their due time
  long delivered_samples = 0;  // samples the channel delivered (the late samples' denominator)
  double min_interval_s = 0;  // the shortest step interval of the config (simulated s)
  double min_delay_s = 0;     // the smallest delay the channel emulates (simulated s; 0 = none, or can be 0)
  double delivery_lateness_ms_p99 = 0;  // every delivered sample's arrival - due (wall ms), all links together
  std::vector<LinkDelivery> links;      // per directed link (link_deliveries)
  // Keeping up: timer lateness p99 within 10 % of the shortest step interval (both in wall time).
  static constexpr double kKeepUpFraction = 0.10;
  bool keeps_up() const { return lateness_ms_p99 <= kKeepUpFraction * min_interval_s * scale * 1e3; }
  // The smallest scale at which this lateness (wall ms, taken as independent of the scale) keeps up.
  double sustainable_scale() const { return lateness_ms_p99 / (kKeepUpFraction * min_interval_s * 1e3); }
  // A delivered sample is late when it arrives more than this share of the shortest step interval
  // after its due time (wall ms at the scale): the shift of order between two robots' events that the
  // timer criterion accepts, so a sample within it is no less faithful than a timer that held.
  static constexpr double kLateToleranceFraction = kKeepUpFraction;
  double late_tolerance_ms() const { return kLateToleranceFraction * min_interval_s * scale * 1e3; }
  // The link whose samples came latest (largest lateness p99; the first such in (s, r) order), or
  // nothing when no link delivered a sample.
  const LinkDelivery* worst_link() const;
};

// The smallest delay `c` can give a delivered message (simulated s): fixed = its mean, uniform = mean -
// half-width (floored at 0), normal = 0 (floored at 0, so any small delay can be drawn).
double smallest_emulated_delay(const netem::DelayConfig& c);

// ---- the real-time verdict (docs/testbed.md "Real time: the verdict") ----
// A real-time trial held real time when every applicable criterion holds:
//  timer     timer lateness p99 (wall ms) <= 10 % of the shortest step interval at the scale (wall ms);
//  late      late samples (arrived past due + the late tolerance) <= 1 % of the delivered samples;
//  latency   DDS latency p99 (wall ms) <= 50 % of the smallest emulated delay at the scale (wall ms),
//            only where the channel emulates a delay > 0.
// The late criterion applies with any delay: a sample given delay 0 is due at its publish time and
// late only when the transport took longer than the tolerance. The latency bound is a share of the
// smallest delay, which says nothing when that is 0.
struct RealtimeCheck {
  const char* name = "";   // "timer lateness p99" | "late samples" | "DDS latency p99"
  const char* key = "";    // "timer" | "late" | "latency"
  bool applies = true;
  double value = 0, bound = 0;  // in `unit`
  const char* unit = "";        // "ms" | "%"
  bool held() const { return !applies || value <= bound; }
  double ratio() const { return !applies ? 0.0 : bound > 0 ? value / bound : (value > 0 ? 1e300 : 0.0); }
  std::string text() const;  // "timer lateness p99 4.12 ms > bound 1 ms"
};
struct RealtimeVerdict {
  static constexpr double kLateFraction = 0.01;     // late samples / delivered samples
  static constexpr double kLatencyFraction = 0.50;  // DDS latency p99 / smallest emulated delay (wall)
  bool held = true;
  std::vector<RealtimeCheck> checks;  // timer, late, latency (always three, in that order)
  // The failed criteria with their numbers, "; "-joined ("" when held).
  std::string reason() const;
  // The criterion furthest over (or nearest to) its bound: the largest value / bound of those that apply.
  const RealtimeCheck& worst() const;
  const char* name() const { return held ? "held" : "missed"; }
};
RealtimeVerdict realtime_verdict(const RealtimeFigures& f);
// The failed criteria of a reason() text (as the tables record it), with value / bound: how a campaign
// summarises its trials from their rows. Unreadable segments are skipped.
struct MissedCriterion {
  std::string name;
  double value = 0, bound = 0;
  std::string text;  // the segment as written
};
std::vector<MissedCriterion> parse_realtime_reason(const std::string& reason);
// The verdicts of a run's or a campaign's real-time trials together: how many held, which criteria
// the others missed (trials per criterion), the worst miss (largest value / bound, its trial named).
struct RealtimeSummary {
  long trials = 0, held = 0;
  std::vector<std::pair<std::string, long>> missed_on;  // criterion -> trials, in first-seen order
  std::string worst;                                    // "<trial>: <criterion text>" ("" when none missed)
  double worst_ratio = -1;
  // One trial: `verdict` held | missed ("" = not a real-time trial: ignored), `reason` its reason().
  void add(const std::string& trial, const std::string& verdict, const std::string& reason);
  // "realtime: H of N trials held (policy P); missed on: C n, ...; worst: T: ..."
  std::string line(const char* policy) const;
};

// testbed.realtime_policy: what a trial that missed real time becomes.
enum class RealtimePolicy { Record, Fail, Retry };
inline EnumNames<RealtimePolicy> names_of(RealtimePolicy) {
  static constexpr std::pair<RealtimePolicy, const char*> k[] = {
      {RealtimePolicy::Record, "record"}, {RealtimePolicy::Fail, "fail"}, {RealtimePolicy::Retry, "retry"}};
  return k;
}
const char* realtime_policy_name(RealtimePolicy p);  // record | fail | retry
// "" and sets `p` when `s` names a policy, else the reason for a one-line error.
std::string parse_realtime_policy(const std::string& s, RealtimePolicy& p);
// `mrtb run` under retry: a trial that missed is run again up to this many times (the last attempt kept).
inline constexpr int kRealtimeRunReruns = 2;
// An ok trial that missed real time becomes an Error whose text names the failed criteria, after
// "realtime missed (`why`): " (policy fail; policy retry's attempts that are run again). True when it
// changed `out`.
bool fail_missed_realtime(TrialOutcome& out, const std::string& why = "testbed.realtime_policy: fail");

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
  std::optional<RealtimeFigures> realtime;        // testbed.clock realtime only
  long collisions = 0;  // the collisions the world found (CollisionWatch), either clock
};

class TrialEngine {
 public:
  explicit TrialEngine(const TrialSpec& spec);

  // ---- calls made on behalf of robots (in publish order) ----
  void on_publish(const Message& m);                                           // in-process: payload travels with it
  void on_publish_meta(int sender, uint32_t seq, Category c, uint32_t bytes);  // DDS world: meta + size
  // A move, reported to the engine's sink: apply_move(rid, pos, now, event_sink()).
  void on_move(int rid, Cell pos, double now) { apply_move(rid, pos, now, sink_); }
  // The move checked for collisions (CollisionWatch; those found are added to collisions()) and applied
  // to world truth; reported to `sink` when there is one, as the event log records it: its collisions,
  // then the move (the target visited, if any, and whether this move completed it). The real-time
  // referee calls it with its own sink (the engine has none in real time).
  void apply_move(int rid, Cell pos, double now, EventSink* sink);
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
  // Every collision found so far, in the order of the moves that made them.
  const std::vector<CollisionEvent>& collisions() const { return collisions_; }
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
  CollisionWatch watch_;
  std::vector<CollisionEvent> collisions_;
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

// The same loop for a driver that cannot block in `step` (the DDS world answering reports as they
// arrive): next() pops the next wake (false: the trial ended, failed if the queue ran empty before the
// mission ended), the driver runs that step with engine.inbox(rid) in its own time, and finish() accounts
// it (false: the trial ended). run_event_loop is this cursor with a blocking step.
class EventCursor {
 public:
  explicit EventCursor(TrialEngine& engine) : e_(engine) {}
  bool next(int& rid, double& clock);
  bool finish(int rid, const StepResult& r);

 private:
  TrialEngine& e_;
  bool ended();  // false, the trial failed if it ended without the engine ending it
};

// The outcome of an ended trial: the engine's status, truth, bus, draws and channel trace, and the
// robots' own counters and allocator name. Reports the end to the engine's event sink, if any.
TrialOutcome assemble_outcome(TrialEngine& engine, std::vector<ShellCounters> shell, std::string algorithm);

// The allocator settings every robot of this trial is built with: spec.allocator with the trial's seed
// (which seeds a plugin's own stream). Both runners build their allocators from it.
AllocatorConfig trial_allocator(const TrialSpec& spec);

// The step record of robot `shell` after its step at `t` returned `r` (both runners build it here).
StepEvent step_event(const RobotShell& shell, double t, const StepResult& r);

// The event log's cause of a channel drop (netem::Channel::drop_why).
DropCause drop_cause(netem::DropWhy why);

// The in-process runner: the engine plus N robot shells in this process; `sink` (optional) receives the
// trial's events.
TrialOutcome run_trial_inproc(const TrialSpec& spec, EventSink* sink = nullptr);

}  // namespace mrtb
