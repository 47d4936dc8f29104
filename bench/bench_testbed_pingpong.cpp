// The raw DDS ping-pong of mrtb-bench-testbed: the reference its event round trip is compared with.
#include "bench_testbed.hpp"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "mrtb/core/scenario.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/testbed/domain_lease.hpp"
#include "mrtb/testbed/runner.hpp"
#include "mrtb/world/outcome_io.hpp"
#include "scratch_dir.hpp"

using namespace mrtb;
namespace fs = std::filesystem;

namespace bench_testbed {

void pin_self(int cpu) {
  if (cpu < 0) return;
  cpu_set_t s;
  CPU_ZERO(&s);
  CPU_SET(cpu, &s);
  sched_setaffinity(0, sizeof s, &s);
}

namespace {

int64_t cpu_ns() {  // this process, every thread
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return int64_t(t.tv_sec) * 1000000000LL + t.tv_nsec;
}

constexpr int kWarmup = 200;

// The pong: answers each Command with a Report, from its waitset loop or from the reader's
// data-available listener (Cyclone's receive thread); notes its process's CPU time at the first measured
// round trip and at STOP.
struct Pong {
  dds_entity_t rd = 0, wr = 0;
  mrtb_dds_Report rep{};
  int64_t cpu0 = 0, cpu1 = 0;
  std::atomic<bool> quit{false};

  void serve() {  // takes what the reader holds and answers it; sets `quit` at STOP
    void* buf[8] = {nullptr};
    dds_sample_info_t info[8];
    int n = dds_take(rd, buf, info, 8, 8);
    if (n <= 0) return;
    for (int i = 0; i < n; ++i) {
      if (!info[i].valid_data) continue;
      auto* c = static_cast<mrtb_dds_Command*>(buf[i]);
      if (c->body._d == mrtb_dds_CMD_STOP) {
        cpu1 = cpu_ns();
        quit = true;
        continue;
      }
      rep.event = c->body._d == mrtb_dds_CMD_WAKE ? c->body._u.wake.event : -1;
      if (rep.event == kWarmup) cpu0 = cpu_ns();
      dds_write(wr, &rep);
      dds_write_flush(wr);  // the testbed's XML batches writes (Internal/WriteBatch): flushed as the testbed does
    }
    dds_return_loan(rd, buf, n);
  }
  static void on_data(dds_entity_t, void* arg) { static_cast<Pong*>(arg)->serve(); }
};

// The ping: one Command per round trip, the next when the Report of the last has come; from the main
// thread's waitset loop or from the reader's listener (the main thread only waits for the end).
struct Ping {
  dds_entity_t rd = 0, wr = 0;
  mrtb_dds_Command c{};
  int total = 0;
  int i = 0;  // the round trip in flight
  int64_t t0 = 0, cpu0 = 0;
  std::vector<double> rtt;
  std::mutex m;
  std::condition_variable cv;
  bool done = false;

  void send() {
    c.body._u.wake.event = i;
    if (i == kWarmup) cpu0 = cpu_ns();
    t0 = dds::mono_ns();
    dds_write(wr, &c);
    dds_write_flush(wr);
  }
  bool take_reply() {  // true when the reply to round trip i is among the samples taken
    void* buf[8] = {nullptr};
    dds_sample_info_t info[8];
    int n = dds_take(rd, buf, info, 8, 8);
    bool got = false;
    for (int k = 0; k < n; ++k)
      if (info[k].valid_data && static_cast<mrtb_dds_Report*>(buf[k])->event == i) got = true;
    if (n > 0) dds_return_loan(rd, buf, n);
    return got;
  }
  void replied() {  // round trip i ended: record it, start the next or end
    if (i >= kWarmup) rtt.push_back(double(dds::mono_ns() - t0) / 1e3);
    if (++i < total) return send();
    std::lock_guard<std::mutex> g(m);
    done = true;
    cv.notify_all();
  }
  static void on_data(dds_entity_t, void* arg) {
    auto* p = static_cast<Ping*>(arg);
    if (p->i < p->total && p->take_reply()) p->replied();
  }
};

// One side's participant, writer and reader (control-plane QoS, tagged `tag`): the ping writes
// Commands and reads Reports, the pong the other way round; the reader calls role->on_data from
// Cyclone's receive thread when `mode` is listener.
struct Side {
  dds_entity_t pp = 0, wr = 0, rd = 0;
  dds_listener_t* listener = nullptr;
};
template <class Role>
Side open_side(int domain, const std::string& tag, bool writes_commands, Dispatch mode, Role* role) {
  Side s;
  s.pp = dds_create_participant(dds_domainid_t(domain), nullptr, nullptr);
  dds_entity_t tc = dds_create_topic(s.pp, &mrtb_dds_Command_desc, dds::kCmdTopic, nullptr, nullptr);
  dds_entity_t tr = dds_create_topic(s.pp, &mrtb_dds_Report_desc, dds::kReportTopic, nullptr, nullptr);
  dds_qos_t* q = dds::control_qos(tag);
  s.wr = dds_create_writer(s.pp, writes_commands ? tc : tr, q, nullptr);
  if (mode == Dispatch::listener) {
    s.listener = dds_create_listener(role);
    dds_lset_data_available(s.listener, &Role::on_data);
  }
  s.rd = dds_create_reader(s.pp, writes_commands ? tr : tc, q, s.listener);
  dds_delete_qos(q);
  return s;
}
void close_side(Side& s) {
  dds_delete(s.pp);
  if (s.listener) dds_delete_listener(s.listener);
}

void set_sched(bool batch) {
  sched_param p{};
  p.sched_priority = 0;
  sched_setscheduler(0, batch ? SCHED_BATCH : SCHED_OTHER, &p);
}

}  // namespace

const char* dispatch_name(Dispatch d) { return d == Dispatch::waitset ? "waitset" : "listener"; }

PingPong ping_pong(int cpu, int iters, Dispatch ping_mode, Dispatch pong_mode, bool sched_batch) {
  dds::DomainLease lease;  // the runner's leases: a free id of this user's lease directory
  lease.acquire(0, 30.0);
  const int domain = lease.domain;
  const std::string dir = bench::make_scratch_dir("mrtb-bench-pp");  // private (mkdtemp), never a planted path
  const std::string xml = dir + "/cyclonedds.xml";
  std::ofstream(xml) << dds::cyclone_xml(domain, "mrtb-bench-pp-" + std::to_string(::getpid()), 4);
  ::setenv("CYCLONEDDS_URI", ("file://" + xml).c_str(), 1);
  cpu_set_t old;
  sched_getaffinity(0, sizeof old, &old);
  int old_policy = sched_getscheduler(0);
  const uint64_t rid = 0xbe4c4;
  int fds[2];
  if (::pipe(fds) != 0) throw std::runtime_error("pipe");
  pid_t child = ::fork();
  if (child == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    ::close(fds[0]);
    pin_self(cpu);
    set_sched(sched_batch);  // before the participant: Cyclone's threads inherit it, as in the testbed
    Pong pong;
    pong.rep.run_id = rid;
    pong.rep.body._d = mrtb_dds_REP_STEP;  // an empty step report
    Side side = open_side(domain, dds::endpoint_tag(rid, "pong"), false, pong_mode, &pong);
    pong.wr = side.wr;
    pong.rd = side.rd;
    dds_entity_t ws = dds_create_waitset(side.pp), rc = dds_create_readcondition(pong.rd, DDS_ANY_STATE);
    if (pong_mode == Dispatch::waitset) dds_waitset_attach(ws, rc, 0);
    while (!pong.quit) {
      if (pong_mode == Dispatch::waitset) {
        dds_waitset_wait(ws, nullptr, 0, DDS_SECS(10));
        pong.serve();
      } else {
        ::usleep(20000);  // the listener answers; this thread only watches for the end
      }
    }
    const int64_t used = pong.cpu1 - pong.cpu0;
    [[maybe_unused]] auto w = ::write(fds[1], &used, sizeof used);
    close_side(side);
    ::_exit(0);
  }
  ::close(fds[1]);
  pin_self(cpu);
  set_sched(sched_batch);
  Ping ping;
  ping.total = iters + kWarmup;
  ping.c.run_id = rid;
  ping.c.body._d = mrtb_dds_CMD_WAKE;  // an empty wake
  Side side = open_side(domain, dds::endpoint_tag(rid, "ping"), true, ping_mode, &ping);
  ping.wr = side.wr;
  ping.rd = side.rd;
  dds_entity_t ws = dds_create_waitset(side.pp), rc = dds_create_readcondition(ping.rd, DDS_ANY_STATE);
  dds_waitset_attach(ws, rc, 0);
  const std::set<std::string> peer{dds::endpoint_tag(rid, "pong")};
  for (int k = 0; k < 20000; ++k) {  // both ways matched (the pong's reader also sees us: it replies)
    if (dds::covers(dds::matched_tags_of_writer(ping.wr), peer) &&
        dds::covers(dds::matched_tags_of_reader(ping.rd), peer))
      break;
    ::usleep(200);
  }
  ::usleep(50000);
  bool complete = true;
  if (ping_mode == Dispatch::waitset) {
    while (ping.i < ping.total) {
      ping.send();
      bool got = false;
      while (!got) {
        dds_waitset_wait(ws, nullptr, 0, DDS_SECS(2));
        got = ping.take_reply();
        if (!got && dds::mono_ns() - ping.t0 > 2000000000LL) break;
      }
      if (!got) {
        complete = false;
        break;
      }
      ping.replied();
    }
  } else {
    ping.send();
    std::unique_lock<std::mutex> g(ping.m);
    complete = ping.cv.wait_for(g, std::chrono::seconds(60), [&] { return ping.done; });
  }
  PingPong r;
  r.ping_cpu_us = double(cpu_ns() - ping.cpu0) / 1e3;
  if (side.listener) dds_set_listener(ping.rd, nullptr);  // no callback into `ping` once it goes
  ping.c.body._d = mrtb_dds_CMD_STOP;
  dds_write(ping.wr, &ping.c);
  dds_write_flush(ping.wr);
  int64_t pong_ns = 0;
  if (::read(fds[0], &pong_ns, sizeof pong_ns) != sizeof pong_ns) complete = false;
  ::close(fds[0]);
  int st;
  ::waitpid(child, &st, 0);
  close_side(side);
  sched_param sp{};
  sp.sched_priority = 0;
  sched_setscheduler(0, old_policy, &sp);
  sched_setaffinity(0, sizeof old, &old);
  ::unsetenv("CYCLONEDDS_URI");
  fs::remove_all(dir);
  r.rtt = std::move(ping.rtt);
  r.complete = complete && int(r.rtt.size()) == iters;
  const double n = r.rtt.empty() ? 1.0 : double(r.rtt.size());
  r.ping_cpu_us /= n;
  r.pong_cpu_us = double(pong_ns) / 1e3 / n;
  return r;
}

std::vector<double> ping_pong(int cpu, int iters) {
  return ping_pong(cpu, iters, Dispatch::waitset, Dispatch::waitset, false).rtt;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void print_ping_reference(int cpu, double rtt4) {
  auto pp = ping_pong(cpu, 2000);
  const double ppm = median(pp);
  std::printf("raw DDS ping-pong (2 processes, control-plane QoS, %s): median %.1f us over %zu round trips\n",
              cpu >= 0 ? ("both on CPU " + std::to_string(cpu)).c_str() : "unpinned", ppm, pp.size());
  std::printf("event round trip (4 robots, session) %.1f us / raw ping-pong = %.2f\n", rtt4,
              ppm > 0 ? rtt4 / ppm : 0.0);
}

void print_dispatch(int cpu, int rounds, int iters) {
  struct Conf {
    Dispatch ping, pong;
    bool batch;
    std::vector<double> rtt, cpu, ping_cpu, pong_cpu;
    int incomplete = 0;
  };
  std::vector<Conf> confs;
  for (bool batch : {true, false})
    for (auto [pi, po] :
         {std::pair{Dispatch::waitset, Dispatch::waitset}, std::pair{Dispatch::waitset, Dispatch::listener},
          std::pair{Dispatch::listener, Dispatch::waitset}, std::pair{Dispatch::listener, Dispatch::listener}})
      confs.push_back({pi, po, batch, {}, {}, {}, {}, 0});
  std::printf(
      "Dispatch of the command / report path (raw DDS ping-pong, 2 processes, control-plane QoS, %s, %d rounds "
      "of %d round trips, configurations alternating within each round):\n",
      cpu >= 0 ? ("both on CPU " + std::to_string(cpu)).c_str() : "unpinned", rounds, iters);
  for (int r = 0; r < rounds; ++r) {
    std::printf("round %d:", r + 1);
    for (auto& c : confs) {
      auto f = ping_pong(cpu, iters, c.ping, c.pong, c.batch);
      if (!f.complete) {
        ++c.incomplete;
        std::printf(" (incomplete)");
        continue;
      }
      c.rtt.push_back(median(f.rtt));
      c.cpu.push_back(f.ping_cpu_us + f.pong_cpu_us);
      c.ping_cpu.push_back(f.ping_cpu_us);
      c.pong_cpu.push_back(f.pong_cpu_us);
      std::printf(" %.1f/%.1f", c.rtt.back(), c.cpu.back());
    }
    std::printf("   (round trip / CPU per round trip, us, in the order below)\n");
    std::fflush(stdout);
  }
  std::printf(
      "| scheduling | ping | pong | round trip (median of rounds) | CPU per round trip, both | ping | pong | rounds "
      "|\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (auto& c : confs)
    std::printf("| %s | %s | %s | %.1f us | %.1f us | %.1f us | %.1f us | %zu%s |\n",
                c.batch ? "SCHED_BATCH" : "SCHED_OTHER", dispatch_name(c.ping), dispatch_name(c.pong), median(c.rtt),
                median(c.cpu), median(c.ping_cpu), median(c.pong_cpu), c.rtt.size(),
                c.incomplete ? (" (" + std::to_string(c.incomplete) + " incomplete)").c_str() : "");
}

}  // namespace bench_testbed
