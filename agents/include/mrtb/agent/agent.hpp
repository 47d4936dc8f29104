#pragma once
// One robot of the DDS testbed (the body of mrtb-agent): the robot shell and its allocator (unchanged
// simulation code) behind a ShellHost that publishes the real payloads on the data plane and records
// the step's actions for the world; a netem shim between the DDS data reader and RobotShell::deliver
// that holds received samples and releases / discards each as the world's channel decided, in
// delivery order. It reads no config file: a session's trials come through the loader it is given.
#include <spdlog/spdlog.h>

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

#include "mrtb/link/commands.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/link/control_dds.hpp"
#include "mrtb/link/control_link.hpp"
#include "mrtb/link/cyclone_xml.hpp"
#include "mrtb/link/fiber.hpp"
#include "mrtb/netem/netem_shim.hpp"
#include "mrtb/robot/shell.hpp"
#include "mrtb/sim/trial.hpp"

namespace mrtb::dds {

// An error that ends the agent process (the world learns of it by an ERROR report or the exit).
struct AgentFatal : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Agent final : public ShellHost {
 public:
  // A trial as the agent takes it from the trial's description: the spec, and the events at which
  // this robot's test hooks make it abort or hang (-1: never; the teardown tests' faults).
  struct TrialSetup {
    TrialSpec spec;
    long crash_at = -1, hang_at = -1;
  };
  // The trials of the session arrive as BEGIN commands naming a trial folder; `load` turns the folder
  // into the trial's setup (mrtb-agent: its trial.yaml; it also moves the process's output to the
  // folder's log). The trial's transport statistics go to FOLDER/`log_name`.transport.yaml.
  using TrialLoader = std::function<TrialSetup(const std::string& trial_dir)>;
  // `session_id` tags the endpoints (ready barrier) and is the run id until the first begin_trial.
  // `idle_timeout_s` bounds the wait for the world's next command within a trial; between trials the
  // agent idles without a deadline (the orchestrator watches the session; the agent dies with it:
  // PDEATHSIG).
  Agent(int robots, int rid, uint64_t session_id, int domain, std::shared_ptr<spdlog::logger> log,
        double sample_timeout_s, double idle_timeout_s, TrialLoader load, std::string log_name);
  ~Agent() override;
  Agent(const Agent&) = delete;
  Agent& operator=(const Agent&) = delete;

  // A fresh trial (what BEGIN does): fresh shell and allocator, empty shim, zero counters (nothing
  // carried over).
  void begin_trial(const TrialSetup& t, uint64_t run_id);

  // Ready barrier: every endpoint matched with exactly the expected peers (checked by USER_DATA tag),
  // then READY to the world.
  void wait_matched(double timeout_s);

  // Real time (testbed.clock realtime, docs/testbed.md "Real time"): after START the agent runs its own
  // clock (wall seconds since the START's time 0 divided by `scale`), steps when its timer fires, and
  // its shim decides every arriving sample with the channel model (local decisions) and holds it until
  // its due time. 0 = virtual time (the world's WAKE commands).
  void set_realtime(double scale) { rt_scale_ = scale; }

  // Serves the world's commands until QUIT (answered BYE, then await_fin). With receive dispatch on,
  // the loop runs in a fiber resumed by whichever thread has its input (agent_dispatch.cpp: Cyclone's
  // receive thread for a command or sample, the main thread at a deadline or a real-time step);
  // MRTB_DDS_DISPATCH=waitset or =world keeps it on the main thread, waiting in waitsets (for before /
  // after measurements).
  void run();
  // For an agent whose readers only other processes write (mrtb-agent: every peer and the world are
  // processes of their own). Off, the default for the class: Cyclone delivers a write to a reader of
  // the same process in the writing thread, listener and all, so with the world or other agents in
  // this process their loops would run nested in each other's writes.
  void set_receive_dispatch(bool on) { receive_dispatch_ = on; }

  // ---- ShellHost ----
  void publish(const Message& m) override;
  void moved(int, Cell pos, double now) override;
  double backoff_draw(double hi) override;

  void report_fatal(const std::string& why);

  // The report writer's DDS liveliness lease: a stopped or stuck agent process loses liveliness
  // within it, and the world names it.
  static constexpr int64_t kLivelinessLeaseNs = kLeaseDurationNs;

 private:
  void report(uint8_t kind, long long event, const StepResult* r = nullptr, const std::string& error = "",
              double draw_hi = 0);
  void fill_detail(mrtb_dds_StepDetailT& d, std::vector<mrtb_dds_CellT>& bundle, std::vector<mrtb_dds_CellT>& path) const;
  void take_all();
  void on_command(const mrtb_dds_Command& s, bool via_copy);
  void on_cmd(Command&& c);
  void fault_if_hooked(long long event);
  void serve_nudge(const mrtb_dds_Nudge& n);
  void on_data(const mrtb_dds_DataMsg& s);
  void serve();  // the command loop
  void attach(dds_entity_t ws, dds_entity_t rc, dds_attach_t tag);
  void wait(dds_entity_t ws, int64_t deadline);
  // ---- the loop in a fiber (agent_dispatch.cpp) ----
  void run_dispatched();
  void suspend_until(dds_entity_t ws, int64_t deadline);
  static void on_available(dds_entity_t rd, void* arg);
  static void wait_for_acks(void* arg);
  void dispatch(dds_entity_t rd);
  void resume_locked();
  bool set_listeners(bool on);
  std::vector<std::pair<dds_entity_t, dds_entity_t>> waits_;  // (waitset, a reader it waits for)
  bool receive_dispatch_ = false;
  std::unique_ptr<Fiber> fiber_;
  std::mutex fib_mu_;  // held by whichever thread runs the fiber
  std::condition_variable fib_cv_;
  dds_entity_t fib_ws_ = 0;            // what the suspended loop waits for (ws_cmd_ / ws_data_); 0: nothing yet
  int64_t fib_deadline_ = 0;           // and until when
  int64_t main_wakes_at_ = 0;          // when the waiting main thread looks next (0: it is not waiting)
  std::exception_ptr fib_error_;       // what ended the loop, for the main thread to rethrow
  Command next_cmd();
  void await_fin();
  void await_sample(int s, uint32_t q, int64_t& deadline);
  // ---- real time (agent_realtime.cpp) ----
  void run_realtime(const cmd::Start& start);
  void rt_on_data(Message&& m, int64_t sent_ns, int64_t arrival_ns);
  void on_arrival(netem::Arrival a, int sender, uint32_t seq);
  void rt_release(double now);
  double rt_now() const;
  double rt_scale_ = 0;
  bool rt_active_ = false;
  int64_t rt_t0_ = 0;
  std::unique_ptr<PyRandom> rt_rng_;  // the agent's own stream: wakes and backoff draws
  std::vector<double> rt_lateness_ms_;  // the step timer's lateness (wall ms)
  double rt_t_sim_ = 0, rt_t_next_ = 0;
  dds_entity_t ws_rt_ = 0;

  static constexpr int64_t kForever = int64_t(1e18);
  TrialSpec spec_;
  int robots_;
  int rid_;
  uint64_t session_id_, run_id_, pending_run_ = 0;
  std::unordered_set<uint64_t> past_runs_;
  std::shared_ptr<spdlog::logger> log_;
  int64_t sample_timeout_ns_;
  double idle_timeout_s_;
  int64_t idle_timeout_ns_;
  TrialLoader session_load_;
  std::string log_name_;
  std::string stats_dir_;
  RexmitStats rexmit_;
  int64_t t_start_ = 0, t_participant_ = 0, t_matched_ = 0;
  dds_entity_t pp_ = 0, t_data_ = 0, t_cmd_ = 0, t_rep_ = 0, w_data_ = 0, r_data_ = 0, r_cmd_ = 0;
  dds_entity_t ws_cmd_ = 0, ws_data_ = 0, rc_data_ = 0, rc_cmd_ = 0;
  dds_entity_t t_nudge_ = 0, r_nudge_ = 0, rc_nudge_cmd_ = 0, rc_nudge_data_ = 0;
  // Retry paths (docs/testbed.md "Transport loss"): best-effort copies of commands (in), reports (out)
  // and data samples (in; out: one writer per peer, in the peer's partition).
  dds_entity_t t_cmd_retry_ = 0, t_rep_retry_ = 0, t_data_retry_ = 0, r_cmd_retry_ = 0, r_data_retry_ = 0,
               rc_cmd_retry_ = 0, rc_data_retry_ = 0;
  std::vector<dds_entity_t> w_data_retry_;  // by peer robot id (0 for ourselves)
  std::vector<Message> sent_;                     // this trial's published samples by seq - 1 (re-sends)
  // A report as written (kept by the link and re-sent as is, same rseq): the sample and the storage
  // it points into.
  struct SentReport {
    mrtb_dds_Report rep{};
    std::vector<mrtb_dds_Action> actions;
    std::string alg, error;
    mrtb_dds_StepDetailT detail{};
    std::vector<mrtb_dds_CellT> bundle, path;
    std::vector<double> lateness_ms, latency_ms, delivery_delay_s, delivery_lateness_s;
    std::vector<int32_t> delivery_sender;
    const void* sample() const { return &rep; }
  };
  // The control link (control_link.hpp): reports out by rseq, commands in by cseq whichever path
  // brought them (nullopt: a command of a kind this agent does not know, ignored in its place); the
  // report stream's writers (reliable, retry path).
  ControlLink<SentReport, std::optional<Command>> link_;
  ControlWriters rep_writers_;
  std::unique_ptr<RobotShell> shell_;
  netem::NetemShim<Message> shim_;  // the trial's samples between the data readers and the shell
  std::deque<Command> cmds_;
  std::vector<mrtb_dds_Action> actions_;
  mrtb_dds_DataMsg out_{};
  std::vector<mrtb_dds_CellT> scratch_;
  long long event_ = 0;
  long crash_at_ = -1, hang_at_ = -1;  // the trial's test hooks for this robot (-1: none)
  bool details_ = false;  // START asked for step details (the world writes an event log)
  long long foreign_ = 0, malformed_ = 0, stale_ = 0;
  long long nudged_ = 0;                       // retry requests (nudges) served in the trial
  CopiesSwitch copies_;  // the world asked for copies (Command.copies): reports and data also on the retry paths
  long long resent_reports_ = 0, resent_samples_ = 0;  // copies re-sent on the retry paths
  long long cmd_dups_at_begin_ = 0;            // link_.in.duplicates() when the trial began
};

}  // namespace mrtb::dds
