#pragma once
// Thin Cyclone DDS (C API) adapters shared by mrtb-world, mrtb-agent and the orchestrator's DDS runner:
// topics and QoS of the data and control planes, endpoint identity (USER_DATA "<run>:<name>"), the
// who-matched check of the ready barrier, payload <-> IDL conversion, and the trial files the
// orchestrator hands to its processes. No simulation logic lives here.
#include <dds/dds.h>

#include <cstdint>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "mrtb/robot/message.hpp"
#include "mrtb/robot/shell.hpp"
#include "mrtb_types.h"

namespace mrtb::dds {

// Topic names.
inline constexpr const char* kDataTopic = "mrtb_data";
inline constexpr const char* kCmdTopic = "mrtb_cmd";
inline constexpr const char* kReportTopic = "mrtb_report";
inline constexpr const char* kOutcomeTopic = "mrtb_outcome";
inline constexpr const char* kNudgeTopic = "mrtb_nudge";
// Best-effort copies of commands, reports and data samples (the retry paths; World::retry).
inline constexpr const char* kCmdRetryTopic = "mrtb_cmd_retry";
inline constexpr const char* kReportRetryTopic = "mrtb_report_retry";
inline constexpr const char* kDataRetryTopic = "mrtb_data_retry";

// A session's orderly end (World::quit_agents, Agent::await_fin): the world awaits every agent's BYE
// for at most kByeWaitNs after its QUIT, then sends FIN. An agent that sent its BYE waits for the FIN
// at most kFinWaitNs after the world's last word: longer than the world may spend awaiting the other
// agents' BYEs (on a loaded machine they can be spread over much of that), so only a lost FIN is
// waited out; both stay below the orchestrator's 1 s wait for the session's processes to exit.
inline constexpr int64_t kByeWaitNs = 500000000;
inline constexpr int64_t kFinWaitNs = kByeWaitNs + 100000000;

struct DdsError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
// Throws DdsError("what: dds_strretcode(rc)") when rc < 0; returns rc otherwise.
dds_return_t check(dds_return_t rc, const char* what);

int64_t mono_ns();  // CLOCK_MONOTONIC (comparable across processes of the host)

std::string run_id_hex(uint64_t id);          // 16 hex digits
uint64_t parse_run_id(const std::string& s);  // throws std::invalid_argument
// Endpoint identity carried in USER_DATA: "<run id hex>:<name>", name = "world" or "agent/NN".
std::string endpoint_tag(uint64_t run_id, const std::string& name);
std::string agent_name(int rid);          // "agent/03"
std::string agent_process_name(int rid);  // "agent_03": its log file and processes.yaml entry
// Partition of robot r's command stream ("a03"): the world has one command writer per robot.
std::string cmd_partition(int rid);

// QoS (explicit on both sides): data plane reliable keep-all volatile (ignore local); control plane
// reliable keep-all volatile. `tag` goes into USER_DATA.
dds_qos_t* data_qos(const std::string& tag);
dds_qos_t* control_qos(const std::string& tag);
// The nudge topic (World::nudge): best effort, keep last 1, volatile. Advisory only: a lost nudge
// delays nothing but its own effect, and no sample waits behind it.
dds_qos_t* nudge_qos(const std::string& tag);
// The retry topics (copies of commands, reports, data samples): best effort, keep all, volatile. A
// lost copy costs nothing but a later one; the reliable original remains the guarantee.
dds_qos_t* retry_qos(const std::string& tag);

// Tags of the peers a writer / reader currently matches (USER_DATA of the remote endpoints).
std::set<std::string> matched_tags_of_writer(dds_entity_t writer);
std::set<std::string> matched_tags_of_reader(dds_entity_t reader);
// True if `have` contains every element of `want`.
bool covers(const std::set<std::string>& have, const std::set<std::string>& want);

// The ready barrier's local half: blocks (on a waitset over the endpoints' matched statuses, no
// polling) until every writer / reader matches exactly the wanted peer tags; false on timeout.
struct MatchWant {
  dds_entity_t entity;
  bool is_writer;
  std::set<std::string> peers;
};
bool wait_matched(dds_entity_t participant, const std::vector<MatchWant>& wants, double timeout_s);

// ---- payload conversion (exact: doubles travel as doubles) ----
// Fills `out` from `m`; sequences point into `scratch` (valid while scratch lives, unchanged), a plugin
// message's bytes into `m` itself (valid while `m` lives, unchanged).
void to_idl(const Message& m, uint64_t run_id, mrtb_dds_DataMsg& out, std::vector<mrtb_dds_CellT>& scratch);
// Converts a received sample; std::nullopt (with `why`) if malformed: unknown discriminator, sender out
// of range, sequence number 0, cell off the grid.
std::optional<Message> from_idl(const mrtb_dds_DataMsg& s, int robots, int grid_side, std::string& why);

// ---- counters <-> IDL ----
void to_idl(const ShellCounters& c, mrtb_dds_CountersT& out);
ShellCounters from_idl(const mrtb_dds_CountersT& c);

// ---- the files a trial's processes are started with ----
// The Cyclone configuration of one run: see mrtb/link/cyclone_xml.hpp.
std::string cyclone_xml(int domain_id, const std::string& discovery_tag, int max_participants);

// Cyclone's retransmission statistics of a process's reliable writers (dds_create_statistics; 0.10
// has `rexmit_bytes` and `time_rexmit` per writer), since the previous take, and the process's
// blocked writes (reliable_write below) over the same time. Each process writes them per trial to
// WORKDIR/<name>.transport.yaml; the orchestrator copies them into processes.yaml.
class RexmitStats {
 public:
  void add_writer(dds_entity_t w) { writers_.push_back(w); }
  // "rexmit_bytes: N\nrexmit_ms: X\nblocked_writes: B\nblocked_write_max_ms: Y\n" for the time since
  // the last call (or process start).
  std::string take_yaml();

 private:
  std::vector<dds_entity_t> writers_;
  uint64_t bytes_ = 0, time_ns_ = 0;
};

// Per-trial logs in session mode: the logger writes to stderr, and stdout / stderr are re-pointed at
// the trial's log file (so a crash message also lands in the trial's folder). The process keeps a
// copy of the stdout / stderr it was started with: an agent launched through ssh would otherwise close
// its ssh session's output, and the ssh client, the orchestrator's child, exits with it (status 0)
// while the agent runs on (the netns `ssh` test found this).
void redirect_output(const std::string& path);

// The generated Cyclone config batches writes (Internal/WriteBatch): a written sample stays in its
// writer until dds_write_flush. Every control-plane write goes through this (write, then flush); the
// agent's data samples are written unflushed and flushed together before its next report. A new
// write site that neither flushes nor is followed by a flushed write stalls its reader.
void write_flushed(dds_entity_t writer, const void* sample, const char* what);

// A write on a reliable writer (KEEP_ALL): dds_write blocks while the writer's unacknowledged data
// is above its high watermark (Internal/Watermarks in the generated config, docs/testbed.md
// "Transport loss"). Every reliable write site goes through this (write_flushed does), which counts
// the writes that took longer than kBlockedWriteNs for the process's transport statistics.
//
// A writer created with max_blocking_time 0 (an agent's, whose writes run on Cyclone's receive thread:
// the acknowledgements that free its history arrive on that very thread, so a write blocked there
// would wait for itself) fails a write at once while its history is full, with nothing written; the
// write is then tried again until kWriteGiveUpNs have passed, waiting between tries as the calling
// thread's WriteWaitScope says (without one: 1 ms asleep).
void reliable_write(dds_entity_t writer, const void* sample, const char* what);
inline constexpr int64_t kBlockedWriteNs = 1000000;
inline constexpr int64_t kWriteGiveUpNs = 10000000000;  // the writers' max_blocking_time otherwise
// How reliable_write waits on the calling thread while it lives (the agent's loop in its fiber: it
// lets its main thread go on, and the receive thread take the acknowledgements).
class WriteWaitScope {
 public:
  WriteWaitScope(void (*wait)(void*), void* arg);
  ~WriteWaitScope();
  WriteWaitScope(const WriteWaitScope&) = delete;
  WriteWaitScope& operator=(const WriteWaitScope&) = delete;

 private:
  void (*prev_wait_)(void*);
  void* prev_arg_;
};

// SCHED_BATCH for the calling thread and every thread it creates later (Cyclone's receive and timer
// threads): same CPU share as SCHED_OTHER, but a woken thread does not preempt the running one. In the
// lock-step testbed a step's sends then no longer switch to each receiver's receive thread at once;
// the receivers run when the stepping process waits (fewer context switches, same outcomes).
// Called by mrtb-world and mrtb-agent before their participant exists (virtual clock only). False if the kernel refused or MRTB_DDS_SCHED_BATCH
// is 0 (then nothing changed).
bool use_batch_scheduling();

}  // namespace mrtb::dds
