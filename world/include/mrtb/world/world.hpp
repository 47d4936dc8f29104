#pragma once
// The world of the DDS testbed (the body of mrtb-world): world truth, the virtual clock and the channel
// decisions of one trial (a TrialEngine, the same code the in-process runner drives). In virtual time
// it is the sequencer: it wakes one robot at a time in the scheduler's order, applies the step report's
// actions (publish metadata, moves, backoff draws) to the engine in the order the shell made them, and
// tells each receiver which samples to deliver / discard at its next wake. At the end it stops the
// agents, collects their counters and assembles the outcome.
#include <spdlog/spdlog.h>

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "mrtb/link/commands.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/link/control_dds.hpp"
#include "mrtb/link/control_link.hpp"
#include "mrtb/sim/events.hpp"
#include "mrtb/sim/realtime_referee.hpp"
#include "mrtb/sim/trial.hpp"
#include "mrtb/world/outcome_io.hpp"
#include "mrtb/world/stall_watch.hpp"

namespace mrtb::dds {

// An error that fails the trial (or, outside a trial, ends the world process).
struct WorldFailure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class World {
 public:
  // `session_id` tags the endpoints (ready barrier) and is the run id until the first begin_trial.
  // `timeout_s` bounds every wait for an agent's report. Within a trial (BEGIN, START, every event)
  // the progress timeout applies instead: max(progress_floor_s, 100 x the median event time measured
  // so far), capped by timeout_s; with the agents' DDS liveliness it fails the trial within seconds
  // when an agent falls silent, naming it.
  World(int robots, uint64_t session_id, int domain, std::shared_ptr<spdlog::logger> log, double timeout_s,
        double progress_floor_s = kProgressFloorS);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  // A fresh trial: fresh engine and per-trial state, nothing carried over from an earlier trial.
  void begin_trial(const TrialSpec& spec, uint64_t run_id);
  // Every agent builds its fresh shell for the trial in `work_dir` (BEGIN -> BEGUN); the per-trial "ready".
  // quit_agents ends the session: QUIT, every BYE, FIN.
  void begin_agents(const std::string& work_dir);
  void quit_agents();
  // Ready barrier: our endpoints matched every agent's, and every agent reported READY (i.e. its own
  // endpoints matched ours and every peer's).
  void ready(double match_timeout_s);
  // The trial (model.md §4.1, 2.3), in the in-process runner's order.
  void run();
  // Real time (testbed.clock realtime, docs/testbed.md "Real time"): the agents step on their own
  // clocks; the world merges their step reports in simulated-time order (each report promises the
  // agent's next step time), checks and applies every move to world truth, detects collisions, counts
  // publishes and per-receiver fates, enforces the caps and stops the trial. `sink` may be null.
  // Set before begin_trial. The event sink (set_event_sink) gets the real-time trial's events from
  // the world itself, not from the engine.
  void set_realtime(double scale) { rt_scale_ = scale; }
  void run_realtime();
  // Stop every agent, collect its counters, assemble the outcome (the agents stay for the next trial).
  TrialOutcome finish();
  void publish_outcome(const TrialOutcome& o, const std::string& text);

  // The event log of the next trials (null: none). Set before begin_trial; the agents then report step
  // details (asked for in START), and the sink gets the trial's events as the in-process runner's does.
  void set_event_sink(EventSink* sink) { sink_ = sink; }
  const TruthLog& truth_log() const { return log_truth_; }
  int64_t progress_timeout_ns() const;
  static constexpr double kProgressFloorS = 2.0;
  std::string timing_yaml(int64_t t_outcome) const;
  // The writers' retransmission statistics since the last call (world.transport.yaml).
  std::string take_rexmit_yaml() { return rexmit_.take_yaml(); }

 private:
  RexmitStats rexmit_;
  // A report as the world takes it (to_rep): the header, and the fields of its kind's body (the others
  // stay zero), named as in idl/mrtb_types.idl's ReportU.
  struct Rep {
    int robot = -1;
    uint64_t run_id = 0;
    uint8_t kind = 0;
    long long event = 0;
    long long t_participant = 0, t_matched = 0;  // READY
    std::vector<mrtb_dds_Action> actions;        // STARTED, DRAW, STEP
    double draw_hi = 0;                          // DRAW
    StepResult result;                           // STEP
    double t_sim = 0, t_next = 0;                // STEP (t_next also STARTED); real time
    std::optional<StepEvent> detail;             // STEP with step details (event log on)
    ShellCounters counters;                      // COUNTERS ...
    std::string algorithm;
    long long foreign = 0, discarded = 0, malformed = 0;
    long long retries_served = 0, duplicates = 0;
    std::vector<double> lateness_ms, latency_ms;  // real time
    std::vector<DeliverySample> deliveries;       // real time: this receiver's delivered samples
    long long delivered_samples = 0;
    std::string error;  // ERROR
  };
  void check_detail(int rid, const StepEvent& d) const;
  RtStep rt_step(const Rep& rep) const;
  void rt_apply(RealtimeReferee& ref, const Rep& rep, bool is_step);
  void realtime_outcome(TrialOutcome& out, std::vector<double> lateness_ms, std::vector<double> latency,
                        const std::vector<DeliverySample>& deliveries, long long delivered);
  void rt_end(TrialStatus s, const std::string& why);
  // ---- the control link (world_link.cpp) ----
  // The next command on robot r's stream (numbered, kept for re-sends, written).
  void command(int r, CommandBody body);
  void wake(int r, long long event, double clock, const std::vector<Envelope>& deliver,
            const std::vector<Envelope>& drop);
  void take_all();
  static Rep to_rep(const mrtb_dds_Report& s);
  void on_report(const mrtb_dds_Report& s, bool via_copy);
  // `retry`: when the report is overdue, retry rounds (see retry()) paced by the event times
  // (EventTimes), until it arrives.
  Rep wait_report(int r, int64_t timeout_ns, long long event, bool retry = false);
  // One wait for robot r's next report, whoever waits (wait_report, or the dispatch of the event loop on
  // the receive thread): its progress deadline (this process's own stalls do not count) and its retry
  // rounds.
  struct ReportWait {
    int r;
    long long event;  // > 0: that event's report; 0: the trial's start; < 0: outside a trial
    int64_t start, timeout, stalled_before;
    RetryRounds rounds;
  };
  ReportWait start_wait(int r, int64_t timeout_ns, long long event, bool retry);
  // The report is not there: the agents' liveliness, the deadline (a silent agent fails the trial,
  // WorldFailure) and a retry round if one is due. Returns how long to wait before the next look (ns).
  int64_t overdue(ReportWait& w);
  void report_taken(const ReportWait& w);
  // ---- the virtual-clock event loop (world.cpp; world_dispatch.cpp on the receive thread) ----
  // begin_event: the event's WAKE to rid with the samples it delivers and drops. event_report: a report
  // of that event: a DRAW is answered (nothing returned), a STEP is applied and its result returned;
  // any other report fails the trial (WorldFailure).
  void begin_event(int rid, double clock, const std::vector<Envelope>& inbox);
  void fail_trial(const WorldFailure& e);  // logged; the engine's trial ends with status Error
  std::optional<StepResult> event_report(Rep& rep);
  int ev_rid_ = -1;
  long long ev_ = 0;
  double ev_clock_ = 0;
  int64_t ev_t0_ = 0;
  // The event loop run by the report readers' data-available listener (Cyclone's receive thread): a
  // report is answered where it arrives, without waking this process's main thread; the main thread
  // keeps the deadline, the liveliness checks and the retry rounds (world_dispatch.cpp).
  bool dispatch_receive_ = true;  // false: MRTB_DDS_DISPATCH=waitset
  void run_dispatched();
  void dispatch_reports();  // the listener's body
  void dispatch_drain();    // disp_mu_ held: take the reports, answer the current event's
  bool start_next_event();  // disp_mu_ held: the next event's WAKE and wait (false: the trial ended)
  // disp_mu_ held: a WorldFailure fails the trial, anything else is kept for run_dispatched to rethrow.
  void dispatch_failed(std::exception_ptr e);
  static void on_reports_available(dds_entity_t reader, void* arg);
  std::mutex disp_mu_;
  std::condition_variable disp_cv_;
  bool disp_active_ = false, disp_done_ = false;
  std::optional<EventCursor> disp_cursor_;
  std::optional<ReportWait> disp_wait_;
  std::exception_ptr disp_error_;  // an exception other than WorldFailure, rethrown by run_dispatched
  void retry(int r);
  void nudge_write(int r, uint8_t writers, int target = -1, const std::vector<uint32_t>* seqs = nullptr);
  Rep expect(int r, uint8_t kind, long long ev, int64_t timeout_ns);  // retries when overdue
  bool map_report_writers();  // false: the matched writers could not be listed
  void check_liveliness();
  void check_event(const Rep& rep, long long ev);
  void apply(const Rep& rep);

  TrialSpec spec_;
  int n_;
  uint64_t session_id_, run_id_;
  std::shared_ptr<spdlog::logger> log_;
  int64_t timeout_ns_;
  int64_t progress_floor_ns_;
  EventTimes times_;  // the event times: the retry rounds' pace, the progress timeout, timing.yaml
  int silent_ = -1;  // the agent the trial failed waiting for
  std::vector<std::pair<dds_instance_handle_t, int>> writer_robot_;  // the agents' report writers
  long long foreign_writers_ = 0;  // liveliness changes of report writers that are not an agent's (logged)
  // This process's stalls (stall_watch.hpp): not counted in waits; a liveliness loss within
  // kStallWindowNs after one (a lease plus a second) is not taken as the agent's.
  StallWatch stalls_;
  static constexpr int64_t kStallWindowNs = 3000000000;
  std::optional<TrialEngine> engine_;
  EventSink* sink_ = nullptr;
  std::vector<std::deque<Rep>> reps_by_robot_;
  std::vector<uint32_t> next_seq_;
  TruthLog log_truth_;
  dds_entity_t pp_ = 0, t_cmd_ = 0, t_rep_ = 0, t_out_ = 0, r_rep_ = 0, w_out_ = 0, ws_ = 0, rc_rep_ = 0;
  std::vector<dds_entity_t> w_nudge_;
  dds_entity_t t_nudge_ = 0, t_cmd_retry_ = 0, t_rep_retry_ = 0, r_rep_retry_ = 0, rc_rep_retry_ = 0;
  // Per robot: the control link (commands out by cseq, reports in by rseq, whichever path brought
  // them) and the command stream's writers.
  std::vector<ControlLink<CommandSample, Rep>> links_;
  std::vector<ControlWriters> cmd_writers_;
  std::vector<int64_t> agent_t_participant_, agent_t_matched_;
  int64_t t_start_ = 0, t_begin_ = 0, t_participant_ = 0, t_matched_ = 0, t_ready_ = 0, t_started_ = 0, t_end_ = 0,
          t_stopped_ = 0;
  long long foreign_ = 0, discarded_ = 0;
  // The samples the awaited agent must deliver in its WAKE, by sender (re-sent by their senders on a retry).
  std::vector<std::pair<int, std::vector<uint32_t>>> retry_refs_;
  long long retries_ = 0;          // retry rounds in the trial (timing.yaml)
  // Copies (docs/testbed.md "Transport loss"): after CopiesSwitch::kCopiesAfter reports that only their
  // retry copy brought (their reliable original lost), every later command, report and data sample of
  // the session also goes out at once as a best-effort copy on the retry paths.
  CopiesSwitch copies_;
  long long copies_from_event_ = -1;  // the trial's event at which copies began (0: from its start; -1: never)
  long long retried_waits_ = 0;    // report waits with at least one retry round
  int64_t retry_recover_ns_ = 0;   // summed over those waits: first round -> report taken
  long long rep_dups_at_begin_ = 0;  // the merges' duplicates when the trial began
  long long agent_retries_served_ = 0, agent_duplicates_ = 0;  // summed from the agents' COUNTERS
  long long duplicate_reports() const;
  // real time
  double rt_scale_ = 0;
  int64_t rt_t0_ = 0;
  bool rt_ended_ = false;
  long rt_events_ = 0;
  double rt_clock_ = 0;
  BusCounters rt_bus_;  // the referee's counts, for the outcome
};

}  // namespace mrtb::dds
