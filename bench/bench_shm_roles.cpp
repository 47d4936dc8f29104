// The roles of mrtb-bench-shm, each a child process the launcher (bench_shm.cpp) starts: a coordinator,
// the agents, and the shared-memory probes.
#include "bench_shm.hpp"

#include <dds/ddsc/dds_loan_api.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <map>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "bench_shm.h"
#include "mrtb/link/common.hpp"
#include "mrtb_types.h"

namespace bench_shm {

namespace {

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

// An agent: waits for its WAKE until it holds every data sample published before the event, publishes
// its own and reports; MARK and STOP bracket the measured events.
class AgentRole {
 public:
  explicit AgentRole(const RoleArgs& a) : a_(a) {}
  int run() {
    mrtb::dds::use_batch_scheduling();
    create_endpoints();
    ready();
    out_.sender = a_.id;
    for (int i = 0; i < 136; ++i) out_.payload[i] = uint8_t(i * 7 + a_.id);
    for (;;) {
      take_data();
      if (!pending_ && !take_command()) continue;
      if (pending_) {
        if (cmd_.kind == mrtb_bench_shm_CMD_MARK) {
          mark();
          continue;
        }
        if (cmd_.kind == mrtb_bench_shm_CMD_STOP) {
          stop();
          break;
        }
        if (step()) continue;
      }
      const dds_return_t rc = dds_waitset_wait(ws_, nullptr, 0, DDS_SECS(30));
      if (rc == 0) die("agent " + std::to_string(a_.id) + ": nothing for 30 s");
      ck(rc, "waitset");
    }
    // Let the coordinator take the last report before the participant (and its writers) go.
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    dds_delete(pp_);
    return 0;
  }

 private:
  static constexpr int kBatch = 32;

  void create_endpoints() {
    pp_ = ck(dds_create_participant(DDS_DOMAIN_DEFAULT, nullptr, nullptr), "participant");
    dds_entity_t t_data = ck(dds_create_topic(pp_, &mrtb_bench_shm_Data_desc, "bshm_data", nullptr, nullptr), "topic");
    const std::string cmd_topic = a_.cmd_topics ? "bshm_cmd_" + partition_of(a_.id) : "bshm_cmd";
    dds_entity_t t_cmd =
        ck(dds_create_topic(pp_, &mrtb_bench_shm_Cmd_desc, cmd_topic.c_str(), nullptr, nullptr), "topic");
    dds_entity_t t_rep = ck(dds_create_topic(pp_, &mrtb_bench_shm_Rep_desc, "bshm_rep", nullptr, nullptr), "topic");
    dds_qos_t* dq = make_qos(a_, true);
    dds_qos_t* cq = make_qos(a_, false);
    w_data_ = ck(dds_create_writer(pp_, t_data, dq, nullptr), "data writer");
    r_data_ = ck(dds_create_reader(pp_, t_data, dq, nullptr), "data reader");
    dds_qos_t* part = dds_create_qos();
    const std::string p = partition_of(a_.id);
    const char* ps[] = {p.c_str()};
    if (!a_.cmd_topics) dds_qset_partition(part, 1, ps);
    dds_entity_t sub = ck(dds_create_subscriber(pp_, part, nullptr), "subscriber");
    r_cmd_ = ck(dds_create_reader(sub, t_cmd, cq, nullptr), "cmd reader");
    w_rep_ = ck(dds_create_writer(pp_, t_rep, cq, nullptr), "report writer");
    dds_delete_qos(part);
    dds_delete_qos(dq);
    dds_delete_qos(cq);
    ws_ = ck(dds_create_waitset(pp_), "waitset");
    dds_entity_t rc_data = ck(dds_create_readcondition(r_data_, DDS_ANY_STATE), "readcondition");
    dds_entity_t rc_cmd = ck(dds_create_readcondition(r_cmd_, DDS_ANY_STATE), "readcondition");
    ck(dds_waitset_attach(ws_, rc_data, 0), "attach");
    ck(dds_waitset_attach(ws_, rc_cmd, 1), "attach");
  }

  // Ready: the data writer and reader see every peer (and itself when ignorelocal is none), commands
  // and reports matched with the coordinator.
  void ready() {
    const uint32_t peers = uint32_t(a_.agents - 1) + (a_.shm_qos ? 1u : 0u);
    const int64_t deadline = now_ns() + 60'000'000'000LL;
    while (!(pub_matched(w_data_) >= peers && sub_matched(r_data_) >= peers && sub_matched(r_cmd_) >= 1 &&
             pub_matched(w_rep_) >= 1)) {
      if (now_ns() > deadline) die("agent " + std::to_string(a_.id) + ": endpoints did not match within 60 s");
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    rep_.robot = a_.id;
    rep_.kind = mrtb_bench_shm_REP_READY;
    rep_.shm = (dds_is_shared_memory_available(w_data_) && dds_is_shared_memory_available(w_rep_)) ? 1 : 0;
    write_flush(w_rep_, &rep_, "ready");
  }

  // Every data sample that has arrived.
  void take_data() {
    for (;;) {
      for (int i = 0; i < kBatch; ++i) ptrs_[i] = &dbuf_[i];
      const int n = ck(dds_take(r_data_, ptrs_, infos_, kBatch, kBatch), "take data");
      for (int i = 0; i < n; ++i) {
        if (!infos_[i].valid_data) continue;
        const int s = dbuf_[i].sender;
        if (s == a_.id || s < 0 || s >= 8) continue;  // own samples (ignorelocal none)
        if (verbose_) pubs_[s].insert(infos_[i].publication_handle);
        if (dbuf_[i].seq <= last_[size_t(s)]) {  // seen before (the shared-memory path delivers copies)
          ++dups_;
          continue;
        }
        if (dbuf_[i].seq != last_[size_t(s)] + 1) gaps_ += dbuf_[i].seq - last_[size_t(s)] - 1;
        last_[size_t(s)] = dbuf_[i].seq;
        received_[size_t(s)] = dbuf_[i].seq;
        ++total_;
      }
      if (n < kBatch) break;
    }
  }

  // The next command, if one came; false when it was written to another agent (taken and counted).
  bool take_command() {
    for (int i = 0; i < kBatch; ++i) ptrs_[i] = &cbuf_[i];
    const int n = ck(dds_take(r_cmd_, ptrs_, infos_, 1, 1), "take cmd");
    if (n == 1 && infos_[0].valid_data) {
      if (cbuf_[0].robot != a_.id) {
        // Written to another agent's partition: Cyclone 0.10.2's shared-memory path ignores partitions.
        ++foreign_;
        return false;
      }
      cmd_ = cbuf_[0];
      pending_ = true;
    }
    return true;
  }

  void mark() {
    cpu0_ = cpu_ns();
    ctx0_ = ctx_switches();
    base_total_ = total_;
    base_gaps_ = gaps_;
    base_dups_ = dups_;
    base_foreign_ = foreign_;
    rep_.kind = mrtb_bench_shm_REP_MARKED;
    rep_.event = cmd_.event;
    write_flush(w_rep_, &rep_, "marked");
    pending_ = false;
  }

  void stop() {
    rep_.kind = mrtb_bench_shm_REP_STOPPED;
    rep_.event = cmd_.event;
    rep_.cpu_ns = cpu_ns() - cpu0_;
    rep_.ctx = ctx_switches() - ctx0_;
    rep_.received = total_ - base_total_;
    rep_.gaps = gaps_ - base_gaps_;
    rep_.duplicates = dups_ - base_dups_;
    rep_.foreign = foreign_ - base_foreign_;
    write_flush(w_rep_, &rep_, "stopped");
    if (verbose_)
      for (auto& [s, hs] : pubs_) {
        std::fprintf(stderr, "agent %d: sender %d seen through %zu publication handle(s):", a_.id, s, hs.size());
        for (auto h : hs) std::fprintf(stderr, " %llx", (unsigned long long)h);
        std::fprintf(stderr, "\n");
      }
  }

  // The WAKE's step once every expected sample has arrived: publish, report. False while waiting.
  bool step() {
    for (int s = 0; s < a_.agents; ++s)
      if (s != a_.id && received_[size_t(s)] < cmd_.expect[s]) return false;
    for (int m = 0; m < a_.msgs; ++m) {
      out_.seq = ++seq_;
      out_.sent_ns = now_ns();
      ck(dds_write(w_data_, &out_), "data write");
    }
    if (a_.msgs > 0) dds_write_flush(w_data_);
    rep_.kind = mrtb_bench_shm_REP_STEP;
    rep_.event = cmd_.event;
    write_flush(w_rep_, &rep_, "report");
    pending_ = false;
    return true;
  }

  const RoleArgs& a_;
  dds_entity_t pp_ = 0, w_data_ = 0, r_data_ = 0, r_cmd_ = 0, w_rep_ = 0, ws_ = 0;
  mrtb_bench_shm_Rep rep_{};
  const bool verbose_ = std::getenv("MRTB_BENCH_SHM_VERBOSE") != nullptr;
  std::map<int, std::set<dds_instance_handle_t>> pubs_;
  std::vector<uint32_t> received_ = std::vector<uint32_t>(8, 0), last_ = std::vector<uint32_t>(8, 0);
  uint64_t total_ = 0, gaps_ = 0, dups_ = 0, foreign_ = 0, base_total_ = 0, base_gaps_ = 0, base_dups_ = 0,
           base_foreign_ = 0;
  int64_t cpu0_ = 0, ctx0_ = 0;
  uint32_t seq_ = 0;
  bool pending_ = false;
  mrtb_bench_shm_Cmd cmd_{};
  static inline mrtb_bench_shm_Data dbuf_[kBatch];
  static inline mrtb_bench_shm_Cmd cbuf_[kBatch];
  void* ptrs_[kBatch];
  dds_sample_info_t infos_[kBatch];
  mrtb_bench_shm_Data out_{};
};

// The coordinator: a WAKE to one agent per event (round robin) and its step report awaited; MARK and
// STOP to every agent around the measured events; one RESULT line for the launcher.
class CoordRole {
 public:
  explicit CoordRole(const RoleArgs& a) : a_(a) {}
  int run() {
    mrtb::dds::use_batch_scheduling();
    create_endpoints();
    ready();
    events(a_.warmup, false);
    const std::vector<uint32_t> pub0 = published_;
    all(mrtb_bench_shm_CMD_MARK, mrtb_bench_shm_REP_MARKED, [](const mrtb_bench_shm_Rep&) {});
    const int64_t c0 = cpu_ns(), x0 = ctx_switches(), w0 = now_ns();
    events(a_.events, true);
    const int64_t c1 = cpu_ns(), x1 = ctx_switches(), w1 = now_ns();
    Totals t;
    all(mrtb_bench_shm_CMD_STOP, mrtb_bench_shm_REP_STOPPED, [&](const mrtb_bench_shm_Rep& r) {
      t.agents_cpu += r.cpu_ns;
      t.agents_ctx += r.ctx;
      t.received += r.received;
      t.gaps += r.gaps;
      t.dups += r.duplicates;
      t.foreign += r.foreign;
    });
    for (int s = 0; s < a_.agents; ++s)
      t.expected += uint64_t(published_[size_t(s)] - pub0[size_t(s)]) * uint64_t(a_.agents - 1);
    print_result(t, c1 - c0, x1 - x0, w1 - w0);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    dds_delete(pp_);
    return 0;
  }

 private:
  // The agents' figures of the measured events, from their STOPPED reports.
  struct Totals {
    int64_t agents_cpu = 0, agents_ctx = 0;
    uint64_t received = 0, gaps = 0, dups = 0, foreign = 0, expected = 0;
  };

  void create_endpoints() {
    pp_ = ck(dds_create_participant(DDS_DOMAIN_DEFAULT, nullptr, nullptr), "participant");
    dds_entity_t t_rep = ck(dds_create_topic(pp_, &mrtb_bench_shm_Rep_desc, "bshm_rep", nullptr, nullptr), "topic");
    dds_qos_t* cq = make_qos(a_, false);
    dds_entity_t t_cmd_shared =
        a_.cmd_topics ? 0 : ck(dds_create_topic(pp_, &mrtb_bench_shm_Cmd_desc, "bshm_cmd", nullptr, nullptr), "topic");
    for (int i = 0; i < a_.agents; ++i) {
      dds_qos_t* part = dds_create_qos();
      const std::string p = partition_of(i);
      const char* ps[] = {p.c_str()};
      dds_entity_t t_cmd = t_cmd_shared;
      if (a_.cmd_topics)
        t_cmd =
            ck(dds_create_topic(pp_, &mrtb_bench_shm_Cmd_desc, ("bshm_cmd_" + p).c_str(), nullptr, nullptr), "topic");
      else
        dds_qset_partition(part, 1, ps);
      dds_entity_t pub = ck(dds_create_publisher(pp_, part, nullptr), "publisher");
      w_cmd_.push_back(ck(dds_create_writer(pub, t_cmd, cq, nullptr), "cmd writer"));
      dds_delete_qos(part);
    }
    r_rep_ = ck(dds_create_reader(pp_, t_rep, cq, nullptr), "report reader");
    dds_delete_qos(cq);
    ws_ = ck(dds_create_waitset(pp_), "waitset");
    dds_entity_t rc_rep = ck(dds_create_readcondition(r_rep_, DDS_ANY_STATE), "readcondition");
    ck(dds_waitset_attach(ws_, rc_rep, 0), "attach");
  }

  template <class On>
  void take_reports(On&& on) {
    for (;;) {
      for (int i = 0; i < 16; ++i) ptrs_[i] = &rbuf_[i];
      const int n = ck(dds_take(r_rep_, ptrs_, infos_, 16, 16), "take reports");
      for (int i = 0; i < n; ++i)
        if (infos_[i].valid_data) on(rbuf_[i]);
      if (n < 16) return;
    }
  }
  void wait_reports(const char* what) {
    const dds_return_t rc = dds_waitset_wait(ws_, nullptr, 0, DDS_SECS(30));
    if (rc == 0) die(std::string("coordinator: no report for 30 s waiting for ") + what);
    ck(rc, "waitset");
  }

  // Ready barrier.
  void ready() {
    std::set<int> ready;
    while (int(ready.size()) < a_.agents) {
      take_reports([&](const mrtb_bench_shm_Rep& r) {
        if (r.kind == mrtb_bench_shm_REP_READY && ready.insert(r.robot).second) shm_agents_ += r.shm;
      });
      if (int(ready.size()) < a_.agents) wait_reports("ready");
    }
    for (auto w : w_cmd_)
      if (!pub_matched(w)) die("coordinator: a command writer lost its reader");
    coord_shm_ = dds_is_shared_memory_available(w_cmd_[0]);
  }

  void command(int robot, uint8_t kind, long ev) {
    mrtb_bench_shm_Cmd c{};
    c.robot = robot;
    c.kind = kind;
    c.event = ev;
    for (int s = 0; s < a_.agents; ++s) c.expect[s] = published_[size_t(s)];
    write_flush(w_cmd_[size_t(robot)], &c, "command");
  }

  void events(long n, bool record) {
    for (long k = 0; k < n; ++k) {
      const long ev = next_event_++;
      const int robot = int(ev % a_.agents);
      const int64_t t0 = now_ns();
      command(robot, mrtb_bench_shm_CMD_WAKE, ev);
      bool got = false;
      while (!got) {
        take_reports([&](const mrtb_bench_shm_Rep& r) {
          if (r.kind == mrtb_bench_shm_REP_STEP && r.event == ev) got = true;
        });
        if (!got) wait_reports("a step report");
      }
      if (record) rtt_.push_back(now_ns() - t0);
      published_[size_t(robot)] += uint32_t(a_.msgs);
    }
  }

  template <class On>
  void all(uint8_t kind, uint8_t rep_kind, On&& on) {
    const long ev = next_event_++;
    for (int i = 0; i < a_.agents; ++i) command(i, kind, ev);
    std::set<int> got;
    while (int(got.size()) < a_.agents) {
      take_reports([&](const mrtb_bench_shm_Rep& r) {
        if (r.kind == rep_kind && r.event == ev && got.insert(r.robot).second) on(r);
      });
      if (int(got.size()) < a_.agents) wait_reports("every agent");
    }
  }

  // One machine-readable line for the launcher.
  void print_result(const Totals& t, int64_t cpu, int64_t ctx, int64_t wall) {
    std::sort(rtt_.begin(), rtt_.end());
    const double n = double(a_.events);
    std::printf(
        "RESULT cpu_us_ev=%.2f coord_us_ev=%.2f agents_us_ev=%.2f ctx_ev=%.2f rtt_med_us=%.2f rtt_p90_us=%.2f "
        "wall_us_ev=%.2f lossless=%d shm_writers=%d/%d received=%llu expected=%llu gaps=%llu dup_ev=%.3f "
        "foreign_ev=%.3f\n",
        double(cpu + t.agents_cpu) / n / 1e3, double(cpu) / n / 1e3, double(t.agents_cpu) / n / 1e3,
        double(ctx + t.agents_ctx) / n, double(rtt_[rtt_.size() / 2]) / 1e3, double(rtt_[rtt_.size() * 9 / 10]) / 1e3,
        double(wall) / n / 1e3, int(t.received == t.expected && t.gaps == 0), shm_agents_ + int(coord_shm_),
        a_.agents + 1, (unsigned long long)t.received, (unsigned long long)t.expected, (unsigned long long)t.gaps,
        double(t.dups) / n, double(t.foreign) / n);
    std::fflush(stdout);
  }

  const RoleArgs& a_;
  dds_entity_t pp_ = 0, r_rep_ = 0, ws_ = 0;
  std::vector<dds_entity_t> w_cmd_;
  mrtb_bench_shm_Rep rbuf_[16];
  void* ptrs_[16];
  dds_sample_info_t infos_[16];
  int shm_agents_ = 0;
  bool coord_shm_ = false;
  std::vector<uint32_t> published_ = std::vector<uint32_t>(8, 0);
  long next_event_ = 0;
  std::vector<int64_t> rtt_;
};

}  // namespace

int run_agent(const RoleArgs& a) { return AgentRole(a).run(); }
int run_coord(const RoleArgs& a) { return CoordRole(a).run(); }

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
                (t.desc->m_flagset & DDS_TOPIC_FIXED_SIZE) ? "yes" : "no",
                dds_is_shared_memory_available(w) ? "yes" : "no", dds_is_shared_memory_available(r) ? "yes" : "no");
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
        if (d->sender == 7 && d->payload._d == 2 && b._length == 3 && b._buffer[2].x == 5 && b._buffer[2].y == 6)
          ++intact;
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

}  // namespace bench_shm
