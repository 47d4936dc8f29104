#pragma once
// The DDS transport: every trial is one mrtb-world process plus one mrtb-agent process per robot on a
// Cyclone DDS domain of their own (loopback only), launched, watched and torn down by the orchestrator
// (which is not a DDS participant itself).
#include <sys/types.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "mrtb/description/trial_description.hpp"
#include "mrtb/orchestrator/runner.hpp"

namespace mrtb::dds {

struct DdsRunnerOptions {
  std::string bin_dir;  // folder of mrtb-world / mrtb-agent; "" = $MRTB_BIN_DIR or this program's folder
  std::string pin;      // "" = $MRTB_DDS_PIN or "auto"; auto | off | <cpu>: every process of a run on one CPU
  // Test hooks: agent `crash_agent` aborts / `hang_agent` hangs at that event (from 1). They reach the
  // agents in the trial's description (its test_hooks section), not in the control protocol.
  int crash_agent = -1;
  long crash_at_event = -1;
  int hang_agent = -1;
  long hang_at_event = -1;
  TestHooks test_hooks() const {  // the hooks that can fire (an event before the first never comes)
    TestHooks h;
    if (crash_agent >= 0 && crash_at_event >= 1) h.crash = {crash_agent, crash_at_event};
    if (hang_agent >= 0 && hang_at_event >= 1) h.hang = {hang_agent, hang_at_event};
    return h;
  }
};

struct ProcessRecord {
  std::string name;  // world, agent_00, ...
  pid_t pid = -1;
  bool exited = false;  // exited normally (exit_code valid)
  int exit_code = -1;
  int signal = 0;  // terminating signal, if any
  bool terminated_by_us = false;
  bool alive = false;  // still running (a session process after a trial it served); cpu / rss so far
  long maxrss_kb = 0;  // wait4 rusage ru_maxrss (peak RSS)
  double cpu_ms = 0;   // user + system CPU time
  double wall_ms = 0;
  long rexmit_bytes = -1;  // Cyclone: bytes its writers retransmitted during the trial (-1: not reported)
  double rexmit_ms = 0;    // Cyclone: time its writers spent retransmitting (time_rexmit) during the trial
  long blocked_writes = 0;          // reliable writes that blocked > 1 ms during the trial (reliable_write)
  double blocked_write_max_ms = 0;  // the longest of them
  std::string launch;      // "zygote" (forked by mrtb-zygote) or "exec" (fork + exec)
};

// Wall-clock figures of the last run (ms), from the processes' CLOCK_MONOTONIC stamps.
struct DdsRunStats {
  uint64_t run_id = 0;      // the trial's (fresh per trial)
  uint64_t session_id = 0;  // the processes' (their --run-id)
  long session_trial = 0;   // 1 = the session's first trial (processes spawned for it; always, without reuse)
  bool reused = false;      // the trial ran on processes an earlier trial started
  double pre_ms = 0;        // run() called -> the world's time 0 (START about to go out)
  double post_ms = 0;       // mission ended -> run() returns (counters, outcome written and read, [session end])
  int domain = -1;
  int cpu = -1;
  double spawn_ms = 0;      // first fork -> last participant created
  double discovery_ms = 0;  // last participant created -> every endpoint matched, every agent ready
  double mission_ms = 0;    // ready -> mission ended (start broadcasts + every event)
  double teardown_ms = 0;   // == post_ms: mission ended -> run() returns (the session ended: every process reaped)
  double total_ms = 0;
  long events = 0;
  double event_rtt_us_p50 = 0;  // wake written -> step report received, as the world measured it
  // Transport loss (docs/testbed.md "Transport loss"; timing.yaml): retry rounds the world made for
  // overdue reports (World::retry: best-effort copies + heartbeats), report copies it dropped as
  // duplicates, nudges the agents served, commands and data samples they dropped as duplicates.
  long retries = 0, duplicate_reports = 0, agent_retries_served = 0, agent_duplicates = 0;
  long copies_from_event = -1;  // transport loss seen: copies of everything from this event (-1: never)
  std::vector<ProcessRecord> procs;
};

// Every trial runs in a "session": one world and N agents on one domain, spawned for the session's
// first trial, handed each trial over the world's control socket (a `trial` line; the world sends the
// agents BEGIN), ended by a `quit` line (QUIT / BYE / FIN between the world and the agents). With
// testbed.reuse_processes the runner keeps the session between run() calls whose session_key() is
// equal; it ends when the runner is destroyed, at an incompatible config, after any failed trial (its
// processes are torn down; the next run starts a fresh session) and when end_session() is called.
// Without reuse the session ends after its one trial, within run().
class DdsRunner final : public TrialRunner {
 public:
  // Throws InputError when the domain lease directory (mrtb/testbed/domain_lease.hpp) is not safe to use.
  explicit DdsRunner(DdsRunnerOptions o = {});
  ~DdsRunner() override;
  DdsRunner(const DdsRunner&) = delete;
  DdsRunner& operator=(const DdsRunner&) = delete;
  std::string transport() const override { return "dds"; }
  TrialOutcome run(const RunConfig& cfg, const TrialSpec& spec, const std::string& work_dir) override;
  // testbed.hosts (check_hosts, mrtb/testbed/launcher.hpp); run() does it too, once per hosts list.
  void preflight(const RunConfig& cfg) override;
  const DdsRunStats& last_stats() const { return stats_; }
  DdsRunnerOptions& options() { return opt_; }  // test hooks apply from the next run() (also in a session)
  bool has_session() const { return session_ != nullptr; }
  uint64_t session_id() const;  // 0 without a live session
  void end_session();           // orderly: the world quits the agents; SIGTERM / SIGKILL after the grace

  struct Session;

 private:
  TrialOutcome run_in_session(const RunConfig& cfg, const TrialSpec& spec, const std::string& wd, int64_t t_call);
  DdsRunnerOptions opt_;
  DdsRunStats stats_;
  std::unique_ptr<Session> session_;
  std::string checked_hosts_;  // the testbed.hosts (names, launchers, interfaces, addresses) preflight() last passed
};

void register_dds_runner();

// Live processes whose executable is mrtb-world / mrtb-agent and whose arguments carry `run_id_hex`
// (every testbed process when empty): "pid name args".
std::vector<std::string> find_testbed_processes(const std::string& run_id_hex = "");

}  // namespace mrtb::dds
