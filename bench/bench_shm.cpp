// mrtb-bench-shm: does Cyclone DDS shared memory (iceoryx) pay for the testbed's traffic?
//   Separate processes on loopback reproduce the testbed's per-event pattern: a coordinator and A agents
//   (default 4); each event the coordinator writes a WAKE to one agent (round robin, a partition per
//   agent), the agent waits until it has every data sample published before the event (the testbed's
//   `deliver` list), writes M data samples (fixed size, 152 bytes) that the other agents receive, flushes
//   and writes a report back. Types: bench/bench_shm.idl (fixed size, as iceoryx needs).
//   Configurations, alternated run by run so that they see the same machine load:
//     udp    the testbed's XML (mrtb::dds::cyclone_xml: WriteBatch + flush) and QoS (reliable keep-all,
//            volatile, data ignorelocal participant: link/src/common.cpp)
//     udpq   the same XML with the QoS shared memory needs (keep-last depth D, ignorelocal none)
//     shm    udpq + <SharedMemory><Enable>true</Enable></SharedMemory> with iox-roudi running
//   Per run: CPU per event of all processes (CLOCK_PROCESS_CPUTIME_ID of every process over the
//   measured events, plus RouDi's from /proc/PID/schedstat), context switches per event, the event
//   round trip (WAKE written -> report taken, median and p90), whether every data sample arrived
//   (lossless) and whether Cyclone reports shared memory on the writers (dds_is_shared_memory_available).
//   Then the same with one agent and no data (a 2-process ping-pong: command -> report).
//   First, with RouDi running, a probe: is shared memory available for the testbed's own types
//   (idl/mrtb_types.idl, not fixed size), and does a DataMsg travel between two processes whose
//   partitions do not match (possible only through iceoryx, which ignores partitions in 0.10.2)?
//   Medians over the runs per configuration are printed last. RouDi is started and stopped here (by
//   pid); without iox-roudi on PATH only the UDP configurations run.
//   mrtb-bench-shm [--runs R] [--events N] [--warmup W] [--msgs M] [--agents A] [--depth D]
//                  [--cpu C|-1] [--modes udp,udpq,shm] [--pingpong 0|1] [--xml FRAGMENT]
#include <dds/dds.h>
#include <dds/ddsc/dds_loan_api.h>
#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "bench_shm.h"
#include "mrtb/link/common.hpp"
#include "mrtb/link/cyclone_xml.hpp"
#include "mrtb_types.h"
#include "scratch_dir.hpp"

namespace {

int64_t now_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return int64_t(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
int64_t cpu_ns() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return int64_t(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
int64_t ctx_switches() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_nvcsw + ru.ru_nivcsw;
}
[[noreturn]] void die(const std::string& m) {
  std::fprintf(stderr, "mrtb-bench-shm: %s\n", m.c_str());
  std::fflush(stderr);
  _exit(1);
}
dds_return_t ck(dds_return_t rc, const char* what) {
  if (rc < 0) die(std::string(what) + ": " + dds_strretcode(rc));
  return rc;
}

// ---------------------------------------------------------------- roles (child processes)

struct RoleArgs {
  std::string role;   // coord | agent
  int id = 0;         // agent id
  int agents = 4;
  int msgs = 2;
  long events = 20000;
  long warmup = 500;
  bool shm_qos = false;  // keep-last depth D, ignorelocal none (what iceoryx needs)
  int depth = 64;
  bool cmd_topics = false;  // a command topic per agent instead of a partition per agent
};

std::string partition_of(int id) { return mrtb::dds::cmd_partition(id); }

// Testbed QoS (link/src/common.cpp) or the shared-memory variant of it.
dds_qos_t* make_qos(const RoleArgs& a, bool data) {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(10));
  if (a.shm_qos)
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, a.depth);
  else
    dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  dds_qset_destination_order(q, DDS_DESTINATIONORDER_BY_RECEPTION_TIMESTAMP);
  if (data && !a.shm_qos) dds_qset_ignorelocal(q, DDS_IGNORELOCAL_PARTICIPANT);
  return q;
}

uint32_t pub_matched(dds_entity_t w) {
  dds_publication_matched_status_t s;
  ck(dds_get_publication_matched_status(w, &s), "publication matched status");
  return s.current_count;
}
uint32_t sub_matched(dds_entity_t r) {
  dds_subscription_matched_status_t s;
  ck(dds_get_subscription_matched_status(r, &s), "subscription matched status");
  return s.current_count;
}

void write_flush(dds_entity_t w, const void* s, const char* what) {
  ck(dds_write(w, s), what);
  dds_write_flush(w);
}

int run_agent(const RoleArgs& a) {
  mrtb::dds::use_batch_scheduling();
  dds_entity_t pp = ck(dds_create_participant(DDS_DOMAIN_DEFAULT, nullptr, nullptr), "participant");
  dds_entity_t t_data = ck(dds_create_topic(pp, &mrtb_bench_shm_Data_desc, "bshm_data", nullptr, nullptr), "topic");
  const std::string cmd_topic = a.cmd_topics ? "bshm_cmd_" + partition_of(a.id) : "bshm_cmd";
  dds_entity_t t_cmd = ck(dds_create_topic(pp, &mrtb_bench_shm_Cmd_desc, cmd_topic.c_str(), nullptr, nullptr), "topic");
  dds_entity_t t_rep = ck(dds_create_topic(pp, &mrtb_bench_shm_Rep_desc, "bshm_rep", nullptr, nullptr), "topic");
  dds_qos_t* dq = make_qos(a, true);
  dds_qos_t* cq = make_qos(a, false);
  dds_entity_t w_data = ck(dds_create_writer(pp, t_data, dq, nullptr), "data writer");
  dds_entity_t r_data = ck(dds_create_reader(pp, t_data, dq, nullptr), "data reader");
  dds_qos_t* part = dds_create_qos();
  const std::string p = partition_of(a.id);
  const char* ps[] = {p.c_str()};
  if (!a.cmd_topics) dds_qset_partition(part, 1, ps);
  dds_entity_t sub = ck(dds_create_subscriber(pp, part, nullptr), "subscriber");
  dds_entity_t r_cmd = ck(dds_create_reader(sub, t_cmd, cq, nullptr), "cmd reader");
  dds_entity_t w_rep = ck(dds_create_writer(pp, t_rep, cq, nullptr), "report writer");
  dds_delete_qos(part);
  dds_delete_qos(dq);
  dds_delete_qos(cq);

  dds_entity_t ws = ck(dds_create_waitset(pp), "waitset");
  dds_entity_t rc_data = ck(dds_create_readcondition(r_data, DDS_ANY_STATE), "readcondition");
  dds_entity_t rc_cmd = ck(dds_create_readcondition(r_cmd, DDS_ANY_STATE), "readcondition");
  ck(dds_waitset_attach(ws, rc_data, 0), "attach");
  ck(dds_waitset_attach(ws, rc_cmd, 1), "attach");

  // Ready: the data writer and reader see every peer (and itself when ignorelocal is none), commands
  // and reports matched with the coordinator.
  const uint32_t peers = uint32_t(a.agents - 1) + (a.shm_qos ? 1u : 0u);
  const int64_t deadline = now_ns() + 60'000'000'000LL;
  while (!(pub_matched(w_data) >= peers && sub_matched(r_data) >= peers && sub_matched(r_cmd) >= 1 &&
           pub_matched(w_rep) >= 1)) {
    if (now_ns() > deadline) die("agent " + std::to_string(a.id) + ": endpoints did not match within 60 s");
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  mrtb_bench_shm_Rep rep{};
  rep.robot = a.id;
  rep.kind = mrtb_bench_shm_REP_READY;
  rep.shm = (dds_is_shared_memory_available(w_data) && dds_is_shared_memory_available(w_rep)) ? 1 : 0;
  write_flush(w_rep, &rep, "ready");

  const bool verbose = std::getenv("MRTB_BENCH_SHM_VERBOSE") != nullptr;
  std::map<int, std::set<dds_instance_handle_t>> pubs;
  std::vector<uint32_t> received(8, 0), last(8, 0);
  uint64_t total = 0, gaps = 0, dups = 0, foreign = 0, base_total = 0, base_gaps = 0, base_dups = 0, base_foreign = 0;
  int64_t cpu0 = 0, ctx0 = 0;
  uint32_t seq = 0;
  bool pending = false;
  mrtb_bench_shm_Cmd cmd{};
  constexpr int kBatch = 32;
  static mrtb_bench_shm_Data dbuf[kBatch];
  static mrtb_bench_shm_Cmd cbuf[kBatch];
  void* ptrs[kBatch];
  dds_sample_info_t infos[kBatch];
  mrtb_bench_shm_Data out{};
  out.sender = a.id;
  for (int i = 0; i < 136; ++i) out.payload[i] = uint8_t(i * 7 + a.id);

  for (;;) {
    // Every data sample that has arrived.
    for (;;) {
      for (int i = 0; i < kBatch; ++i) ptrs[i] = &dbuf[i];
      const int n = ck(dds_take(r_data, ptrs, infos, kBatch, kBatch), "take data");
      for (int i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        const int s = dbuf[i].sender;
        if (s == a.id || s < 0 || s >= 8) continue;  // own samples (ignorelocal none)
        if (verbose) pubs[s].insert(infos[i].publication_handle);
        if (dbuf[i].seq <= last[size_t(s)]) {  // seen before (the shared-memory path delivers copies)
          ++dups;
          continue;
        }
        if (dbuf[i].seq != last[size_t(s)] + 1) gaps += dbuf[i].seq - last[size_t(s)] - 1;
        last[size_t(s)] = dbuf[i].seq;
        received[size_t(s)] = dbuf[i].seq;
        ++total;
      }
      if (n < kBatch) break;
    }
    if (!pending) {
      for (int i = 0; i < kBatch; ++i) ptrs[i] = &cbuf[i];
      const int n = ck(dds_take(r_cmd, ptrs, infos, 1, 1), "take cmd");
      if (n == 1 && infos[0].valid_data) {
        if (cbuf[0].robot != a.id) {
          // Written to another agent's partition: Cyclone 0.10.2's shared-memory path ignores partitions.
          ++foreign;
          continue;
        }
        cmd = cbuf[0];
        pending = true;
      }
    }
    if (pending) {
      if (cmd.kind == mrtb_bench_shm_CMD_MARK) {
        cpu0 = cpu_ns();
        ctx0 = ctx_switches();
        base_total = total;
        base_gaps = gaps;
        base_dups = dups;
        base_foreign = foreign;
        rep.kind = mrtb_bench_shm_REP_MARKED;
        rep.event = cmd.event;
        write_flush(w_rep, &rep, "marked");
        pending = false;
        continue;
      }
      if (cmd.kind == mrtb_bench_shm_CMD_STOP) {
        rep.kind = mrtb_bench_shm_REP_STOPPED;
        rep.event = cmd.event;
        rep.cpu_ns = cpu_ns() - cpu0;
        rep.ctx = ctx_switches() - ctx0;
        rep.received = total - base_total;
        rep.gaps = gaps - base_gaps;
        rep.duplicates = dups - base_dups;
        rep.foreign = foreign - base_foreign;
        write_flush(w_rep, &rep, "stopped");
        if (verbose)
          for (auto& [s, hs] : pubs) {
            std::fprintf(stderr, "agent %d: sender %d seen through %zu publication handle(s):", a.id, s, hs.size());
            for (auto h : hs) std::fprintf(stderr, " %llx", (unsigned long long)h);
            std::fprintf(stderr, "\n");
          }
        break;
      }
      bool ready = true;
      for (int s = 0; s < a.agents; ++s)
        if (s != a.id && received[size_t(s)] < cmd.expect[s]) ready = false;
      if (ready) {
        for (int m = 0; m < a.msgs; ++m) {
          out.seq = ++seq;
          out.sent_ns = now_ns();
          ck(dds_write(w_data, &out), "data write");
        }
        if (a.msgs > 0) dds_write_flush(w_data);
        rep.kind = mrtb_bench_shm_REP_STEP;
        rep.event = cmd.event;
        write_flush(w_rep, &rep, "report");
        pending = false;
        continue;
      }
    }
    const dds_return_t rc = dds_waitset_wait(ws, nullptr, 0, DDS_SECS(30));
    if (rc == 0) die("agent " + std::to_string(a.id) + ": nothing for 30 s");
    ck(rc, "waitset");
  }
  // Let the coordinator take the last report before the participant (and its writers) go.
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  dds_delete(pp);
  return 0;
}

int run_coord(const RoleArgs& a) {
  mrtb::dds::use_batch_scheduling();
  dds_entity_t pp = ck(dds_create_participant(DDS_DOMAIN_DEFAULT, nullptr, nullptr), "participant");
  dds_entity_t t_rep = ck(dds_create_topic(pp, &mrtb_bench_shm_Rep_desc, "bshm_rep", nullptr, nullptr), "topic");
  dds_qos_t* cq = make_qos(a, false);
  std::vector<dds_entity_t> w_cmd;
  dds_entity_t t_cmd_shared =
      a.cmd_topics ? 0 : ck(dds_create_topic(pp, &mrtb_bench_shm_Cmd_desc, "bshm_cmd", nullptr, nullptr), "topic");
  for (int i = 0; i < a.agents; ++i) {
    dds_qos_t* part = dds_create_qos();
    const std::string p = partition_of(i);
    const char* ps[] = {p.c_str()};
    dds_entity_t t_cmd = t_cmd_shared;
    if (a.cmd_topics)
      t_cmd = ck(dds_create_topic(pp, &mrtb_bench_shm_Cmd_desc, ("bshm_cmd_" + p).c_str(), nullptr, nullptr), "topic");
    else
      dds_qset_partition(part, 1, ps);
    dds_entity_t pub = ck(dds_create_publisher(pp, part, nullptr), "publisher");
    w_cmd.push_back(ck(dds_create_writer(pub, t_cmd, cq, nullptr), "cmd writer"));
    dds_delete_qos(part);
  }
  dds_entity_t r_rep = ck(dds_create_reader(pp, t_rep, cq, nullptr), "report reader");
  dds_delete_qos(cq);
  dds_entity_t ws = ck(dds_create_waitset(pp), "waitset");
  dds_entity_t rc_rep = ck(dds_create_readcondition(r_rep, DDS_ANY_STATE), "readcondition");
  ck(dds_waitset_attach(ws, rc_rep, 0), "attach");

  mrtb_bench_shm_Rep rbuf[16];
  void* ptrs[16];
  dds_sample_info_t infos[16];
  auto take_reports = [&](auto&& on) {
    for (;;) {
      for (int i = 0; i < 16; ++i) ptrs[i] = &rbuf[i];
      const int n = ck(dds_take(r_rep, ptrs, infos, 16, 16), "take reports");
      for (int i = 0; i < n; ++i)
        if (infos[i].valid_data) on(rbuf[i]);
      if (n < 16) return;
    }
  };
  auto wait_reports = [&](const char* what) {
    const dds_return_t rc = dds_waitset_wait(ws, nullptr, 0, DDS_SECS(30));
    if (rc == 0) die(std::string("coordinator: no report for 30 s waiting for ") + what);
    ck(rc, "waitset");
  };

  // Ready barrier.
  std::set<int> ready;
  int shm_agents = 0;
  while (int(ready.size()) < a.agents) {
    take_reports([&](const mrtb_bench_shm_Rep& r) {
      if (r.kind == mrtb_bench_shm_REP_READY && ready.insert(r.robot).second) shm_agents += r.shm;
    });
    if (int(ready.size()) < a.agents) wait_reports("ready");
  }
  for (auto w : w_cmd)
    if (!pub_matched(w)) die("coordinator: a command writer lost its reader");
  const bool coord_shm = dds_is_shared_memory_available(w_cmd[0]);

  std::vector<uint32_t> published(8, 0);
  long next_event = 0;
  std::vector<int64_t> rtt;
  auto command = [&](int robot, uint8_t kind, long ev) {
    mrtb_bench_shm_Cmd c{};
    c.robot = robot;
    c.kind = kind;
    c.event = ev;
    for (int s = 0; s < a.agents; ++s) c.expect[s] = published[size_t(s)];
    write_flush(w_cmd[size_t(robot)], &c, "command");
  };
  auto events = [&](long n, bool record) {
    for (long k = 0; k < n; ++k) {
      const long ev = next_event++;
      const int robot = int(ev % a.agents);
      const int64_t t0 = now_ns();
      command(robot, mrtb_bench_shm_CMD_WAKE, ev);
      bool got = false;
      while (!got) {
        take_reports([&](const mrtb_bench_shm_Rep& r) {
          if (r.kind == mrtb_bench_shm_REP_STEP && r.event == ev) got = true;
        });
        if (!got) wait_reports("a step report");
      }
      if (record) rtt.push_back(now_ns() - t0);
      published[size_t(robot)] += uint32_t(a.msgs);
    }
  };
  auto all = [&](uint8_t kind, uint8_t rep_kind, auto&& on) {
    const long ev = next_event++;
    for (int i = 0; i < a.agents; ++i) command(i, kind, ev);
    std::set<int> got;
    while (int(got.size()) < a.agents) {
      take_reports([&](const mrtb_bench_shm_Rep& r) {
        if (r.kind == rep_kind && r.event == ev && got.insert(r.robot).second) on(r);
      });
      if (int(got.size()) < a.agents) wait_reports("every agent");
    }
  };

  events(a.warmup, false);
  std::vector<uint32_t> pub0 = published;
  all(mrtb_bench_shm_CMD_MARK, mrtb_bench_shm_REP_MARKED, [](const mrtb_bench_shm_Rep&) {});
  const int64_t c0 = cpu_ns(), x0 = ctx_switches(), w0 = now_ns();
  events(a.events, true);
  const int64_t c1 = cpu_ns(), x1 = ctx_switches(), w1 = now_ns();
  int64_t agents_cpu = 0, agents_ctx = 0;
  uint64_t received = 0, gaps = 0, dups = 0, foreign = 0;
  all(mrtb_bench_shm_CMD_STOP, mrtb_bench_shm_REP_STOPPED, [&](const mrtb_bench_shm_Rep& r) {
    agents_cpu += r.cpu_ns;
    agents_ctx += r.ctx;
    received += r.received;
    gaps += r.gaps;
    dups += r.duplicates;
    foreign += r.foreign;
  });
  uint64_t expected = 0;
  for (int s = 0; s < a.agents; ++s) expected += uint64_t(published[size_t(s)] - pub0[size_t(s)]) * uint64_t(a.agents - 1);
  std::sort(rtt.begin(), rtt.end());
  const double n = double(a.events);
  // One machine-readable line for the launcher.
  std::printf("RESULT cpu_us_ev=%.2f coord_us_ev=%.2f agents_us_ev=%.2f ctx_ev=%.2f rtt_med_us=%.2f rtt_p90_us=%.2f "
              "wall_us_ev=%.2f lossless=%d shm_writers=%d/%d received=%llu expected=%llu gaps=%llu dup_ev=%.3f foreign_ev=%.3f\n",
              double(c1 - c0 + agents_cpu) / n / 1e3, double(c1 - c0) / n / 1e3, double(agents_cpu) / n / 1e3,
              double(x1 - x0 + agents_ctx) / n, double(rtt[rtt.size() / 2]) / 1e3,
              double(rtt[rtt.size() * 9 / 10]) / 1e3, double(w1 - w0) / n / 1e3,
              int(received == expected && gaps == 0), shm_agents + int(coord_shm), a.agents + 1,
              (unsigned long long)received, (unsigned long long)expected, (unsigned long long)gaps, double(dups) / n, double(foreign) / n);
  std::fflush(stdout);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  dds_delete(pp);
  return 0;
}

// Whether Cyclone would use shared memory for the testbed's own types (idl/mrtb_types.idl, with
// sequences and strings) and for this bench's fixed-size ones, with QoS that qualify.
int run_probe(const RoleArgs& a) {
  dds_entity_t pp = ck(dds_create_participant(DDS_DOMAIN_DEFAULT, nullptr, nullptr), "participant");
  RoleArgs q = a;
  q.shm_qos = true;
  dds_qos_t* qos = make_qos(q, false);
  struct T {
    const char* name;
    const dds_topic_descriptor_t* desc;
  };
  const T types[] = {{"mrtb_dds::DataMsg (testbed)", &mrtb_dds_DataMsg_desc},
                     {"mrtb_dds::Command (testbed)", &mrtb_dds_Command_desc},
                     {"mrtb_dds::Report (testbed)", &mrtb_dds_Report_desc},
                     {"mrtb_bench_shm::Data (fixed size)", &mrtb_bench_shm_Data_desc}};
  int i = 0;
  for (const T& t : types) {
    const std::string tn = "bshm_probe_" + std::to_string(i++);
    dds_entity_t tp = ck(dds_create_topic(pp, t.desc, tn.c_str(), nullptr, nullptr), "topic");
    dds_entity_t w = ck(dds_create_writer(pp, tp, qos, nullptr), "writer");
    dds_entity_t r = ck(dds_create_reader(pp, tp, qos, nullptr), "reader");
    std::printf("PROBE %-36s fixed size %-3s  shared memory: writer %s, reader %s\n", t.name,
                (t.desc->m_flagset & DDS_TOPIC_FIXED_SIZE) ? "yes" : "no", dds_is_shared_memory_available(w) ? "yes" : "no",
                dds_is_shared_memory_available(r) ? "yes" : "no");
  }
  dds_delete_qos(qos);
  std::fflush(stdout);
  dds_delete(pp);
  return 0;
}

// End to end for the testbed's DataMsg (sequences, not fixed size): the writer publishes on partition
// "w", the reader listens on partition "r". Over UDP nothing can arrive (the partitions do not match);
// a sample that arrives came through iceoryx (whose path in Cyclone 0.10.2 ignores partitions, finding
// 2 in docs/performance.md), so it shows that a non-fixed-size type really travels through shared
// memory, and whether its content (a 3-cell sequence) is intact.
int run_probe_e2e(bool writer) {
  dds_entity_t pp = ck(dds_create_participant(DDS_DOMAIN_DEFAULT, nullptr, nullptr), "participant");
  RoleArgs q;
  q.shm_qos = true;
  dds_qos_t* qos = make_qos(q, false);
  dds_qos_t* part = dds_create_qos();
  const char* ps[] = {writer ? "w" : "r"};
  dds_qset_partition(part, 1, ps);
  dds_entity_t tp = ck(dds_create_topic(pp, &mrtb_dds_DataMsg_desc, "bshm_probe_e2e", nullptr, nullptr), "topic");
  int rc = 0;
  if (writer) {
    dds_entity_t pub = ck(dds_create_publisher(pp, part, nullptr), "publisher");
    dds_entity_t w = ck(dds_create_writer(pub, tp, qos, nullptr), "writer");
    mrtb_dds_CellT cells[3] = {{1, 2}, {3, 4}, {5, 6}};
    mrtb_dds_DataMsg m{};
    m.sender = 7;
    m.payload._d = 2;  // acbba
    m.payload._u.acbba.has_bundle = true;
    m.payload._u.acbba.bundle_cells._buffer = cells;
    m.payload._u.acbba.bundle_cells._length = m.payload._u.acbba.bundle_cells._maximum = 3;
    for (uint32_t i = 1; i <= 60; ++i) {  // 3 s: past RouDi's connection of the two ports
      m.seq = i;
      ck(dds_write(w, &m), "write");
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  } else {
    dds_entity_t sub = ck(dds_create_subscriber(pp, part, nullptr), "subscriber");
    dds_entity_t r = ck(dds_create_reader(sub, tp, qos, nullptr), "reader");
    int got = 0, intact = 0;
    const int64_t deadline = now_ns() + 6'000'000'000LL;
    while (now_ns() < deadline) {
      void* buf[8] = {};
      dds_sample_info_t info[8];
      const int n = ck(dds_take(r, buf, info, 8, 8), "take");
      for (int i = 0; i < n; ++i) {
        if (!info[i].valid_data) continue;
        auto* d = static_cast<mrtb_dds_DataMsg*>(buf[i]);
        ++got;
        const auto& b = d->payload._u.acbba.bundle_cells;
        if (d->sender == 7 && d->payload._d == 2 && b._length == 3 && b._buffer[2].x == 5 && b._buffer[2].y == 6) ++intact;
      }
      if (n > 0) dds_return_loan(r, buf, n);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    std::printf("PROBE mrtb_dds::DataMsg across partitions w -> r: %d samples received (%d intact)%s\n", got, intact,
                got ? ": delivered through shared memory" : ": nothing came through shared memory");
    std::fflush(stdout);
    rc = got ? 0 : 3;
  }
  dds_delete_qos(part);
  dds_delete_qos(qos);
  dds_delete(pp);
  return rc;
}

// ---------------------------------------------------------------- launcher

struct Opts {
  int runs = 5;
  long events = 20000;
  long warmup = 500;
  int msgs = 2;
  int agents = 4;
  int depth = 64;
  int cpu = 0;
  bool pingpong = true;
  std::string xml;  // --xml: more children of <Domain> (e.g. to try other Cyclone settings)
  std::vector<std::string> modes{"udp", "udpq", "shm", "shmt"};
};

std::string self_exe() {
  char b[4096];
  const ssize_t n = readlink("/proc/self/exe", b, sizeof b - 1);
  if (n <= 0) die("readlink /proc/self/exe");
  b[n] = 0;
  return b;
}

bool on_path(const std::string& exe) {
  const char* p = std::getenv("PATH");
  std::stringstream ss(p ? p : "");
  std::string d;
  while (std::getline(ss, d, ':'))
    if (!d.empty() && access((d + "/" + exe).c_str(), X_OK) == 0) return true;
  return false;
}

// Sum of every thread's run time (/proc/PID/task/*/schedstat): RouDi has several threads.
int64_t process_ns(pid_t pid) {
  int64_t sum = 0;
  std::error_code ec;
  for (auto& e : std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/task", ec)) {
    std::ifstream f(e.path() / "schedstat");
    int64_t run = 0;
    if (f >> run) sum += run;
  }
  return sum;
}

std::set<std::string> dev_shm() {
  std::set<std::string> s;
  std::error_code ec;
  for (auto& e : std::filesystem::directory_iterator("/dev/shm", ec)) s.insert(e.path().filename().string());
  return s;
}

struct Roudi {
  pid_t pid = -1;
  std::string config;

  // Small memory pools: a sample chunk is the 152..224-byte payload plus iceoryx's and Cyclone's headers.
  bool start(const std::string& dir) {
    config = dir + "/roudi.toml";
    std::ofstream(config) << "[general]\nversion = 1\n\n[[segment]]\n\n[[segment.mempool]]\nsize = 512\ncount = 4096\n\n"
                             "[[segment.mempool]]\nsize = 4096\ncount = 256\n";
    int fd[2];
    if (pipe(fd) != 0) die("pipe");
    pid = fork();
    if (pid < 0) die("fork");
    if (pid == 0) {
      prctl(PR_SET_PDEATHSIG, SIGTERM);
      dup2(fd[1], 1);
      dup2(fd[1], 2);
      close(fd[0]);
      close(fd[1]);
      execlp("iox-roudi", "iox-roudi", "-c", config.c_str(), "-l", "warning", (char*)nullptr);
      _exit(127);
    }
    close(fd[1]);
    // RouDi's "ready for clients" is logged at info level, which -l warn hides: wait for its management
    // segment instead (and for RouDi still being alive).
    const int64_t deadline = now_ns() + 10'000'000'000LL;
    for (;;) {
      int st = 0;
      if (waitpid(pid, &st, WNOHANG) == pid) {
        char buf[2048];
        const ssize_t n = read(fd[0], buf, sizeof buf - 1);
        std::fprintf(stderr, "iox-roudi exited at start: %.*s\n", int(n > 0 ? n : 0), buf);
        close(fd[0]);
        pid = -1;
        return false;
      }
      if (dev_shm().count("iceoryx_mgmt")) break;
      if (now_ns() > deadline) {
        stop();
        close(fd[0]);
        return false;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    // Keep draining its output so that it never blocks on a full pipe.
    std::thread([r = fd[0]] {
      char b[4096];
      while (read(r, b, sizeof b) > 0) {
      }
      close(r);
    }).detach();
    return true;
  }
  void stop() {
    if (pid <= 0) return;
    kill(pid, SIGTERM);
    int st = 0;
    for (int i = 0; i < 500; ++i) {
      if (waitpid(pid, &st, WNOHANG) == pid) {
        pid = -1;
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    kill(pid, SIGKILL);
    waitpid(pid, &st, 0);
    pid = -1;
  }
};

Roudi g_roudi;
std::vector<pid_t> g_children;

void on_signal(int) {
  for (pid_t p : g_children) kill(p, SIGKILL);
  if (g_roudi.pid > 0) kill(g_roudi.pid, SIGTERM);
  _exit(130);
}

struct RunResult {
  std::map<std::string, double> v;
  bool ok = false;
};

RunResult run_once(const Opts& o, const std::string& mode, int agents, int msgs, const std::string& dir, int seq) {
  RunResult res;
  mrtb::dds::CycloneXmlOptions xo;
  xo.domain_id = 221;
  xo.tag = "bench-shm-" + std::to_string(getpid()) + "-" + std::to_string(seq);
  xo.max_participants = agents + 2;
  const bool shm = mode == "shm" || mode == "shmt";
  if (shm) xo.extra_xml = "    <SharedMemory><Enable>true</Enable><LogLevel>warn</LogLevel></SharedMemory>\n";
  if (!o.xml.empty()) xo.extra_xml += o.xml + "\n";
  const std::string xml = dir + "/cyclonedds-" + mode + ".xml";
  std::ofstream(xml) << mrtb::dds::cyclone_xml(xo);

  const bool shm_qos = mode != "udp";
  auto argv_of = [&](const std::string& role, int id) {
    return std::vector<std::string>{self_exe(), "--role", role, "--id", std::to_string(id), "--agents",
                                    std::to_string(agents), "--msgs", std::to_string(msgs), "--events",
                                    std::to_string(o.events), "--warmup", std::to_string(o.warmup), "--depth",
                                    std::to_string(o.depth), "--shm-qos", shm_qos ? "1" : "0", "--cmd-topics",
                                    mode == "shmt" ? "1" : "0"};
  };
  int out[2];
  if (pipe(out) != 0) die("pipe");
  auto spawn = [&](const std::vector<std::string>& args, bool capture) {
    const pid_t p = fork();
    if (p < 0) die("fork");
    if (p == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (o.cpu >= 0) {
        cpu_set_t set;
        CPU_ZERO(&set);
        CPU_SET(o.cpu, &set);
        sched_setaffinity(0, sizeof set, &set);
      }
      setenv("CYCLONEDDS_URI", ("file://" + xml).c_str(), 1);
      if (capture) dup2(out[1], 1);
      close(out[0]);
      close(out[1]);
      std::vector<char*> av;
      for (auto& s : args) av.push_back(const_cast<char*>(s.c_str()));
      av.push_back(nullptr);
      execv(av[0], av.data());
      _exit(127);
    }
    g_children.push_back(p);
    return p;
  };
  const int64_t roudi0 = (shm && g_roudi.pid > 0) ? process_ns(g_roudi.pid) : 0;
  const pid_t coord = spawn(argv_of("coord", 0), true);
  for (int i = 0; i < agents; ++i) spawn(argv_of("agent", i), false);
  close(out[1]);
  std::string text;
  char buf[1024];
  ssize_t n;
  while ((n = read(out[0], buf, sizeof buf)) > 0) text.append(buf, size_t(n));
  close(out[0]);
  bool all_ok = true;
  const int64_t deadline = now_ns() + 120'000'000'000LL;
  for (pid_t p : g_children) {
    int st = 0;
    for (;;) {
      const pid_t r = waitpid(p, &st, WNOHANG);
      if (r == p) break;
      if (now_ns() > deadline) {
        kill(p, SIGKILL);
        waitpid(p, &st, 0);
        all_ok = false;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (!WIFEXITED(st) || WEXITSTATUS(st) != 0) all_ok = false;
  }
  g_children.clear();
  (void)coord;
  const int64_t roudi1 = (shm && g_roudi.pid > 0) ? process_ns(g_roudi.pid) : 0;
  const auto pos = text.find("RESULT ");
  if (std::getenv("MRTB_BENCH_SHM_VERBOSE")) std::fprintf(stderr, "%s", text.c_str());
  if (pos == std::string::npos || !all_ok) {
    std::fprintf(stderr, "run %s failed%s\n", mode.c_str(), all_ok ? " (no result line)" : " (a process failed)");
    return res;
  }
  std::stringstream ss(text.substr(pos + 7));
  std::string kv;
  while (ss >> kv) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos) continue;
    const std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
    if (k == "shm_writers") {
      res.v["shm_writers"] = std::atof(v.substr(0, v.find('/')).c_str());
      res.v["endpoints"] = std::atof(v.substr(v.find('/') + 1).c_str());
    } else {
      res.v[k] = std::atof(v.c_str());
    }
  }
  // RouDi's CPU over the whole run (start-up and discovery included: an upper bound per event).
  res.v["roudi_us_ev"] = double(roudi1 - roudi0) / double(o.events) / 1e3;
  res.ok = true;
  return res;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : (v[v.size() / 2 - 1] + v[v.size() / 2]) / 2;
}

double loadavg1() {
  std::ifstream f("/proc/loadavg");
  double l = 0;
  f >> l;
  return l;
}

void probe(const std::string& dir) {
  mrtb::dds::CycloneXmlOptions xo;
  xo.domain_id = 221;
  xo.tag = "bench-shm-probe-" + std::to_string(getpid());
  xo.extra_xml = "    <SharedMemory><Enable>true</Enable><LogLevel>warn</LogLevel></SharedMemory>\n";
  const std::string xml = dir + "/cyclonedds-probe.xml";
  std::ofstream(xml) << mrtb::dds::cyclone_xml(xo);
  // This program again in `role`, with the probe's Cyclone config; it dies with us.
  auto start = [&](const char* role) {
    const pid_t c = fork();
    if (c < 0) die("fork");
    if (c == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      setenv("CYCLONEDDS_URI", ("file://" + xml).c_str(), 1);
      const std::string self = self_exe();
      execl(self.c_str(), self.c_str(), "--role", role, (char*)nullptr);
      _exit(127);
    }
    return c;
  };
  int st = 0;
  waitpid(start("probe"), &st, 0);
  std::vector<pid_t> ps;
  for (const char* role : {"probe-r", "probe-w"}) ps.push_back(start(role));
  for (pid_t c : ps) waitpid(c, &st, 0);
}

int launcher(const Opts& o) {
  const auto shm_before = dev_shm();
  std::string dir;
  try {
    dir = mrtb::bench::make_scratch_dir("mrtb-bench-shm");
  } catch (const std::exception&) {
    die("mkdtemp");
  }
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);

  std::vector<std::string> modes = o.modes;
  auto wants_shm = [&] {
    return std::find(modes.begin(), modes.end(), "shm") != modes.end() ||
           std::find(modes.begin(), modes.end(), "shmt") != modes.end();
  };
  if (wants_shm()) {
    std::string why;
    if (!on_path("iox-roudi"))
      why = "iox-roudi is missing (Debian: apt-get install iceoryx)";
    else if (shm_before.count("iceoryx_mgmt"))
      why = "another RouDi seems to be running (/dev/shm/iceoryx_mgmt exists)";
    else if (!g_roudi.start(dir))
      why = "iox-roudi did not start";
    if (!why.empty()) {
      std::printf("shared memory: %s; running the UDP configurations only\n", why.c_str());
      modes.erase(std::remove_if(modes.begin(), modes.end(), [](const std::string& m) { return m.rfind("shm", 0) == 0; }),
                  modes.end());
    } else {
      std::printf("iox-roudi started (pid %d, config %s)\n", int(g_roudi.pid), g_roudi.config.c_str());
      std::fflush(stdout);
      probe(dir);
    }
  }

  struct Case {
    std::string name;
    int agents, msgs;
  };
  std::vector<Case> cases{{"4 agents", o.agents, o.msgs}};
  if (o.pingpong) cases.push_back({"ping-pong", 1, 0});
  std::printf("events per run %ld (+%ld warm-up), data samples per event %d, QoS depth %d, CPU %s, runs %d\n",
              o.events, o.warmup, o.msgs, o.depth, o.cpu >= 0 ? std::to_string(o.cpu).c_str() : "unpinned", o.runs);
  const char* cols[] = {"cpu_us_ev", "coord_us_ev", "agents_us_ev", "roudi_us_ev", "ctx_ev", "rtt_med_us", "rtt_p90_us",
                        "wall_us_ev", "dup_ev", "foreign_ev"};
  int seq = 0;
  for (const auto& c : cases) {
    std::map<std::string, std::vector<RunResult>> by_mode;
    std::map<std::string, int> failed;
    std::printf("\n== %s (%d agent%s, %d data samples per event) ==\n", c.name.c_str(), c.agents, c.agents == 1 ? "" : "s",
                c.msgs);
    std::printf("%-5s %4s %5s %9s %8s %9s %8s %7s %8s %8s %8s %6s %7s %8s %5s\n", "mode", "run", "load", "cpu/ev", "coord",
                "agents", "roudi", "ctx/ev", "rtt_med", "rtt_p90", "wall/ev", "dup/ev", "foreign", "lossless", "shm");
    for (int r = 0; r < o.runs; ++r) {
      for (const auto& m : modes) {
        const double load = loadavg1();
        RunResult res = run_once(o, m, c.agents, c.msgs, dir, seq++);
        if (!res.ok) {
          ++failed[m];
          continue;
        }
        std::printf("%-5s %4d %5.2f %9.1f %8.1f %9.1f %8.2f %7.2f %8.1f %8.1f %8.1f %6.2f %7.2f %8s %2.0f/%-2.0f\n", m.c_str(),
                    r + 1, load, res.v["cpu_us_ev"], res.v["coord_us_ev"], res.v["agents_us_ev"], res.v["roudi_us_ev"],
                    res.v["ctx_ev"], res.v["rtt_med_us"], res.v["rtt_p90_us"], res.v["wall_us_ev"], res.v["dup_ev"], res.v["foreign_ev"],
                    res.v["lossless"] > 0 ? "yes" : "NO", res.v["shm_writers"], res.v["endpoints"]);
        std::fflush(stdout);
        by_mode[m].push_back(res);
      }
    }
    std::printf("medians (%s):\n", c.name.c_str());
    std::printf("%-5s %5s %6s %9s %8s %9s %8s %7s %8s %8s %8s %6s\n", "mode", "runs", "failed", "cpu/ev", "coord", "agents",
                "roudi", "ctx/ev", "rtt_med", "rtt_p90", "wall/ev", "dup/ev");
    std::map<std::string, std::map<std::string, double>> med;
    for (const auto& m : modes) {
      auto& rs = by_mode[m];
      if (rs.empty()) continue;
      for (const char* col : cols) {
        std::vector<double> v;
        for (auto& r : rs) v.push_back(r.v[col]);
        med[m][col] = median(v);
      }
      std::printf("%-5s %5zu %6d %9.1f %8.1f %9.1f %8.2f %7.2f %8.1f %8.1f %8.1f %6.2f\n", m.c_str(), rs.size(), failed[m],
                  med[m]["cpu_us_ev"], med[m]["coord_us_ev"], med[m]["agents_us_ev"], med[m]["roudi_us_ev"],
                  med[m]["ctx_ev"], med[m]["rtt_med_us"], med[m]["rtt_p90_us"], med[m]["wall_us_ev"], med[m]["dup_ev"]);
    }
    for (const char* sm : {"shm", "shmt"})
      if (med.count(sm) && med.count("udp"))
        std::printf("%s / udp: CPU per event %.2fx (with RouDi %.2fx), round trip %.2fx\n", sm, med[sm]["cpu_us_ev"] / med["udp"]["cpu_us_ev"],
                    (med[sm]["cpu_us_ev"] + med[sm]["roudi_us_ev"]) / med["udp"]["cpu_us_ev"],
                    med[sm]["rtt_med_us"] / med["udp"]["rtt_med_us"]);
  }
  g_roudi.stop();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  std::set<std::string> left;
  for (auto& s : dev_shm())
    if (!shm_before.count(s)) left.insert(s);
  std::printf("\n/dev/shm entries left by this run: %zu", left.size());
  for (auto& s : left) std::printf(" %s", s.c_str());
  std::printf("\n");
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  RoleArgs ra;
  Opts o;
  std::string modes;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    if (i + 1 >= argc) die("missing value after " + k);
    const std::string v = argv[++i];
    try {
      if (k == "--role") ra.role = v;
      else if (k == "--id") ra.id = std::stoi(v);
      else if (k == "--agents") ra.agents = o.agents = std::stoi(v);
      else if (k == "--msgs") ra.msgs = o.msgs = std::stoi(v);
      else if (k == "--events") ra.events = o.events = std::stol(v);
      else if (k == "--warmup") ra.warmup = o.warmup = std::stol(v);
      else if (k == "--depth") ra.depth = o.depth = std::stoi(v);
      else if (k == "--shm-qos") ra.shm_qos = v == "1";
      else if (k == "--cmd-topics") ra.cmd_topics = v == "1";
      else if (k == "--runs") o.runs = std::stoi(v);
      else if (k == "--cpu") o.cpu = std::stoi(v);
      else if (k == "--pingpong") o.pingpong = v == "1";
      else if (k == "--modes") modes = v;
      else if (k == "--xml") o.xml = v;
      else die("unknown option " + k);
    } catch (const std::exception&) {
      die("bad value '" + v + "' for " + k);
    }
  }
  if (o.agents < 1 || o.agents > 8) die("--agents must be 1..8");
  if (o.events < 1 || o.runs < 1 || o.msgs < 0 || o.depth < 1) die("--events, --runs, --depth >= 1, --msgs >= 0");
  if (!modes.empty()) {
    o.modes.clear();
    std::stringstream ss(modes);
    std::string m;
    while (std::getline(ss, m, ','))
      if (m == "udp" || m == "udpq" || m == "shm" || m == "shmt") o.modes.push_back(m);
      else die("--modes: udp, udpq, shm or shmt (got '" + m + "')");
  }
  if (ra.role == "agent") return run_agent(ra);
  if (ra.role == "coord") return run_coord(ra);
  if (ra.role == "probe") return run_probe(ra);
  if (ra.role == "probe-w" || ra.role == "probe-r") return run_probe_e2e(ra.role == "probe-w");
  if (!ra.role.empty()) die("unknown role " + ra.role);
  return launcher(o);
}
