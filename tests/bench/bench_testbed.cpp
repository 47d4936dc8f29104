// mrtb-bench-testbed: figures of the DDS testbed on this machine (printed, never asserted).
//   For 2 and 4 robots, medians over R runs of one trial: spawn, discovery, mission, teardown (ms);
//   the round trip of one virtual-time event (wake -> step report, as the world measures it) next to a
//   raw DDS ping-pong (same QoS, same loopback XML, same CPU placement) measured in this program; peak
//   RSS per process (wait4 ru_maxrss).
//   Transport loss: the same R-trial run (4 robots, the allocator, one session) with Cyclone's own
//   packet loss (Internal/Test/XmitLossiness, via testbed.cyclonedds_xml) at 0, 10 % and 30 %: wall
//   time, its ratio to no loss, retransmissions, and whether every outcome equals the in-process one.
//   mrtb-bench-testbed [--runs R] [--allocator NAME] [--pin auto|off|CPU] [--loss-only 1] [--xml FRAGMENT]
//                      [--loss-levels 0,100,300]
#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "mrtb/dds/common.hpp"
#include "mrtb/dds/outcome_io.hpp"
#include "mrtb/dds/runner.hpp"
#include "mrtb/orchestrator/config.hpp"

using namespace mrtb;
namespace fs = std::filesystem;

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int lock_domain(int& fd) {
  ::mkdir("/tmp/mrtb-domains", 01777);
  for (int d = 101; d >= 0; --d) {
    std::string p = "/tmp/mrtb-domains/" + std::to_string(d) + ".lock";
    int f = ::open(p.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
    if (f < 0) continue;
    if (::flock(f, LOCK_EX | LOCK_NB) == 0) {
      fd = f;
      return d;
    }
    ::close(f);
  }
  return -1;
}

void pin_self(int cpu) {
  if (cpu < 0) return;
  cpu_set_t s;
  CPU_ZERO(&s);
  CPU_SET(cpu, &s);
  sched_setaffinity(0, sizeof s, &s);
}

// Raw ping-pong: Command (ping) -> Report (pong), control-plane QoS, waitsets, two processes.
std::vector<double> ping_pong(int cpu, int iters) {
  int lfd = -1;
  const int domain = lock_domain(lfd);
  const std::string dir = (fs::temp_directory_path() / ("mrtb-bench-pp-" + std::to_string(::getpid()))).string();
  fs::create_directories(dir);
  const std::string xml = dir + "/cyclonedds.xml";
  std::ofstream(xml) << dds::cyclone_xml(domain, "mrtb-bench-pp-" + std::to_string(::getpid()), 4);
  ::setenv("CYCLONEDDS_URI", ("file://" + xml).c_str(), 1);
  cpu_set_t old;
  sched_getaffinity(0, sizeof old, &old);
  const uint64_t rid = 0xbe4c4;
  pid_t child = ::fork();
  if (child == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    pin_self(cpu);
    dds_entity_t pp = dds_create_participant(dds_domainid_t(domain), nullptr, nullptr);
    dds_entity_t tc = dds_create_topic(pp, &mrtb_dds_Command_desc, dds::kCmdTopic, nullptr, nullptr);
    dds_entity_t tr = dds_create_topic(pp, &mrtb_dds_Report_desc, dds::kReportTopic, nullptr, nullptr);
    dds_qos_t* q = dds::control_qos(dds::endpoint_tag(rid, "pong"));
    dds_entity_t rd = dds_create_reader(pp, tc, q, nullptr), wr = dds_create_writer(pp, tr, q, nullptr);
    dds_entity_t ws = dds_create_waitset(pp), rc = dds_create_readcondition(rd, DDS_ANY_STATE);
    dds_waitset_attach(ws, rc, 0);
    mrtb_dds_Report rep{};
    rep.run_id = rid;
    rep.algorithm = const_cast<char*>("");
    rep.error = const_cast<char*>("");
    for (;;) {
      dds_waitset_wait(ws, nullptr, 0, DDS_SECS(10));
      void* buf[8] = {nullptr};
      dds_sample_info_t info[8];
      int n = dds_take(rd, buf, info, 8, 8);
      if (n <= 0) continue;
      bool quit = false;
      for (int i = 0; i < n; ++i) {
        if (!info[i].valid_data) continue;
        auto* c = static_cast<mrtb_dds_Command*>(buf[i]);
        if (c->kind == mrtb_dds_CMD_STOP) quit = true;
        rep.event = c->event;
        dds_write(wr, &rep);
      }
      dds_return_loan(rd, buf, n);
      if (quit) break;
    }
    dds_delete(pp);
    ::_exit(0);
  }
  pin_self(cpu);
  dds_entity_t pp = dds_create_participant(dds_domainid_t(domain), nullptr, nullptr);
  dds_entity_t tc = dds_create_topic(pp, &mrtb_dds_Command_desc, dds::kCmdTopic, nullptr, nullptr);
  dds_entity_t tr = dds_create_topic(pp, &mrtb_dds_Report_desc, dds::kReportTopic, nullptr, nullptr);
  dds_qos_t* q = dds::control_qos(dds::endpoint_tag(rid, "ping"));
  dds_entity_t wr = dds_create_writer(pp, tc, q, nullptr), rd = dds_create_reader(pp, tr, q, nullptr);
  dds_entity_t ws = dds_create_waitset(pp), rc = dds_create_readcondition(rd, DDS_ANY_STATE);
  dds_waitset_attach(ws, rc, 0);
  const std::set<std::string> peer{dds::endpoint_tag(rid, "pong")};
  for (int k = 0; k < 20000; ++k) {  // both ways matched (the pong's reader also sees us: it replies)
    if (dds::covers(dds::matched_tags_of_writer(wr), peer) && dds::covers(dds::matched_tags_of_reader(rd), peer)) break;
    ::usleep(200);
  }
  ::usleep(50000);
  std::vector<double> rtt;
  mrtb_dds_Command c{};
  c.run_id = rid;
  c.kind = mrtb_dds_CMD_WAKE;
  for (int i = 0; i < iters + 200; ++i) {
    c.event = i;
    const int64_t t0 = dds::mono_ns();
    dds_write(wr, &c);
    bool got = false;
    while (!got) {
      dds_waitset_wait(ws, nullptr, 0, DDS_SECS(2));
      void* buf[8] = {nullptr};
      dds_sample_info_t info[8];
      int n = dds_take(rd, buf, info, 8, 8);
      for (int k = 0; k < n; ++k)
        if (info[k].valid_data && static_cast<mrtb_dds_Report*>(buf[k])->event == i) got = true;
      if (n > 0) dds_return_loan(rd, buf, n);
      if (n <= 0 && dds::mono_ns() - t0 > 2000000000LL) break;
    }
    if (i >= 200) rtt.push_back(double(dds::mono_ns() - t0) / 1e3);
  }
  c.kind = mrtb_dds_CMD_STOP;
  dds_write(wr, &c);
  int st;
  ::waitpid(child, &st, 0);
  dds_delete(pp);
  sched_setaffinity(0, sizeof old, &old);
  ::unsetenv("CYCLONEDDS_URI");
  ::close(lfd);
  fs::remove_all(dir);
  return rtt;
}

}  // namespace

// R trials of one config through one runner (a session) with `permille` transport loss; prints a row.
double loss_row(const fs::path& base, const dds::DdsRunnerOptions& o, const std::string& alloc, int runs, int permille,
                const std::string& extra_xml, double base_ms) {
  const std::string cfgp = (base / ("loss" + std::to_string(permille) + ".yaml")).string();
  std::ofstream(cfgp) << "mission: {grid_size: 19, robots: 4, scenario_file: " << MRTB_SOURCE_DIR
                      << "/configs/scenarios/known_visit_10target_300.csv, num_trials: " << runs << "}\n"
                      << "allocator: {name: " << alloc << ", bundle_length: 3}\n"
                      << "channel: {model: bernoulli, p: 0.25}\n";
  RunConfig cfg = load_run_config(cfgp);
  cfg.testbed.cyclonedds_xml = extra_xml;
  if (permille > 0)
    cfg.testbed.cyclonedds_xml +=
        "<Internal><Test><XmitLossiness>" + std::to_string(permille) + "</XmitLossiness></Test></Internal>";
  auto scs = load_selected_scenarios(cfg);
  dds::DdsRunner runner(o);
  long rexmit = 0, nudges = 0;
  int equal = 0, ok = 0;
  std::vector<double> mission;
  const auto t0 = std::chrono::steady_clock::now();
  for (int r = 0; r < runs && r < int(scs.size()); ++r) {
    TrialSpec spec = make_trial_spec(cfg, scs[size_t(r)]);
    TrialOutcome out = runner.run(cfg, spec, (base / ("l" + std::to_string(permille)) / std::to_string(r)).string());
    if (out.status == TrialStatus::Error) {
      std::printf("  run %d failed: %s\n", r, out.error.c_str());
      continue;
    }
    ++ok;
    mission.push_back(runner.last_stats().mission_ms);
    for (auto& p : runner.last_stats().procs) rexmit += std::max(0L, p.rexmit_bytes);
    nudges += runner.last_stats().nudges;
    equal += dds::outcomes_equal(run_trial_inproc(spec), out, nullptr) ? 1 : 0;
  }
  runner.end_session();
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::printf("%-9.1f %10.0f %8.2f %12.1f %10ld %8ld %8d/%d\n", permille / 10.0, ms, base_ms > 0 ? ms / base_ms : 1.0,
              median(mission), rexmit, nudges, equal, ok);
  return ms;
}

int main(int argc, char** argv) {
  int runs = 10;
  bool loss_only = false;
  std::string alloc = "acbba", pin = "", extra_xml;
  std::vector<int> levels{0, 100, 300};
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string k = argv[i];
    if (k == "--runs")
      runs = std::atoi(argv[i + 1]);
    else if (k == "--allocator")
      alloc = argv[i + 1];
    else if (k == "--pin")
      pin = argv[i + 1];
    else if (k == "--loss-only")
      loss_only = std::atoi(argv[i + 1]) != 0;
    else if (k == "--xml")
      extra_xml = argv[i + 1];
    else if (k == "--loss-levels") {  // per mille, comma-separated; the first is the reference
      levels.clear();
      for (const char* p = argv[i + 1]; *p;) {
        char* e = nullptr;
        levels.push_back(int(std::strtol(p, &e, 10)));
        p = *e == ',' ? e + 1 : e;
        if (e == p && *p) break;
      }
    }
  }
  const fs::path base = fs::temp_directory_path() / ("mrtb-bench-testbed-" + std::to_string(::getpid()));
  fs::create_directories(base);
  dds::DdsRunnerOptions o;
  o.bin_dir = MRTB_BIN_DIR;
  o.pin = pin;
  int cpu = -1;
  {
    std::printf(
        "transport loss (Cyclone Internal/Test/XmitLossiness on every process; %d trials, 4 robots, %s B=3, "
        "one session, each outcome checked against in-process):\n",
        runs, alloc.c_str());
    std::printf("%-9s %10s %8s %12s %10s %8s %10s\n", "loss_%", "wall_ms", "x_no_loss", "mission_ms", "rexmit_B",
                "nudges", "equal");
    double b0 = 0;
    for (size_t i = 0; i < levels.size(); ++i) {
      const double ms = loss_row(base, o, alloc, runs, levels[i], extra_xml, b0);
      if (i == 0) b0 = ms;
    }
    std::printf("\n");
    if (loss_only) {
      fs::remove_all(base);
      return 0;
    }
  }
  std::printf("mrtb-bench-testbed: %d runs per size, allocator %s, bernoulli 0.25, trial 0..%d of the study file\n",
              runs, alloc.c_str(), runs - 1);
  std::printf("%-7s %9s %10s %9s %10s %12s %8s %12s %10s %10s %10s %10s\n", "robots", "spawn_ms", "discov_ms",
              "mission", "teardown", "non-mission", "events", "event_rtt_us", "rss_world", "rss_agent", "cpu_world",
              "cpu_agent");
  double rtt4 = 0;
  for (int n : {2, 4}) {
    const std::string cfgp = (base / ("cfg" + std::to_string(n) + ".yaml")).string();
    std::ofstream(cfgp) << "mission: {grid_size: 19, robots: " << n << ", scenario_file: " << MRTB_SOURCE_DIR
                        << "/configs/scenarios/known_visit_10target_300.csv, num_trials: " << runs << "}\n"
                        << "allocator: {name: " << alloc << ", bundle_length: 3}\n"
                        << "channel: {model: bernoulli, p: 0.25}\n";
    RunConfig cfg = load_run_config(cfgp);
    cfg.testbed.reuse_processes = false;  // this table: one process set per run (spawn .. teardown)
    auto scs = load_selected_scenarios(cfg);
    dds::DdsRunner runner(o);
    std::vector<double> sp, di, mi, te, nm, rt, ev;
    std::vector<double> rss_w, rss_a, cpu_w, cpu_a;
    for (int r = 0; r < runs && r < int(scs.size()); ++r) {
      TrialSpec spec = make_trial_spec(cfg, scs[size_t(r)]);
      TrialOutcome out = runner.run(cfg, spec, (base / ("n" + std::to_string(n)) / std::to_string(r)).string());
      const auto& s = runner.last_stats();
      if (out.status == TrialStatus::Error) {
        std::printf("  run %d failed: %s\n", r, out.error.c_str());
        continue;
      }
      cpu = s.cpu;
      sp.push_back(s.spawn_ms);
      di.push_back(s.discovery_ms);
      mi.push_back(s.mission_ms);
      te.push_back(s.teardown_ms);
      nm.push_back(s.spawn_ms + s.discovery_ms + s.teardown_ms);
      rt.push_back(s.event_rtt_us_p50);
      ev.push_back(double(s.events));
      for (auto& p : s.procs) {
        (p.name == "world" ? rss_w : rss_a).push_back(double(p.maxrss_kb) / 1024.0);
        (p.name == "world" ? cpu_w : cpu_a).push_back(p.cpu_ms);
      }
    }
    double rss_agent_max = rss_a.empty() ? 0 : *std::max_element(rss_a.begin(), rss_a.end());
    std::printf("%-7d %9.1f %10.1f %9.1f %10.1f %12.1f %8.0f %12.1f %8.1fMB %8.1fMB %8.1fms %8.1fms\n", n, median(sp),
                median(di), median(mi), median(te), median(nm), median(ev), median(rt), median(rss_w), rss_agent_max,
                median(cpu_w), median(cpu_a));
    if (n == 4) rtt4 = median(rt);
  }
  // Sessions (testbed.reuse_processes: true): consecutive trials on one set of processes.
  std::printf(
      "\nwith process reuse (one session, %d consecutive trials after the first; medians over the reused trials):\n",
      runs);
  std::printf("%-7s %12s %12s %12s %9s %12s %10s %14s\n", "robots", "first_total", "pre_ms", "post_ms", "mission",
              "event_rtt_us", "runs/s", "overhead/trial");
  for (int n : {2, 4}) {
    const std::string cfgp = (base / ("cfgs" + std::to_string(n) + ".yaml")).string();
    std::ofstream(cfgp) << "mission: {grid_size: 19, robots: " << n << ", scenario_file: " << MRTB_SOURCE_DIR
                        << "/configs/scenarios/known_visit_10target_300.csv, num_trials: " << runs + 1 << "}\n"
                        << "allocator: {name: " << alloc << ", bundle_length: 3}\n"
                        << "channel: {model: bernoulli, p: 0.25}\n"
                        << "testbed: {reuse_processes: true}\n";
    RunConfig cfg = load_run_config(cfgp);
    auto scs = load_selected_scenarios(cfg);
    dds::DdsRunner runner(o);
    std::vector<double> pre, post, mi, rt, ov;
    double first = 0, wall = 0;
    int ok = 0;
    for (int r = 0; r <= runs && r < int(scs.size()); ++r) {
      TrialSpec spec = make_trial_spec(cfg, scs[size_t(r)]);
      const auto t0 = std::chrono::steady_clock::now();
      TrialOutcome out = runner.run(cfg, spec, (base / ("s" + std::to_string(n)) / std::to_string(r)).string());
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      const auto& s = runner.last_stats();
      if (out.status == TrialStatus::Error) {
        std::printf("  run %d failed: %s\n", r, out.error.c_str());
        continue;
      }
      if (!s.reused) {
        first = ms;
        continue;
      }
      wall += ms;
      ++ok;
      pre.push_back(s.pre_ms);
      post.push_back(s.post_ms);
      mi.push_back(s.mission_ms);
      rt.push_back(s.event_rtt_us_p50);
      ov.push_back(s.pre_ms + s.post_ms);
    }
    std::printf("%-7d %10.1fms %12.2f %12.2f %9.1f %12.1f %10.1f %12.2fms\n", n, first, median(pre), median(post),
                median(mi), median(rt), ok ? 1e3 * ok / wall : 0.0, median(ov));
  }
  std::printf(
      "(pre = run() called -> the world's time 0; post = mission ended -> run() returns; runs/s = reused trials\n"
      " back to back on one session, single thread)\n\n");
  auto pp = ping_pong(cpu, 2000);
  const double ppm = median(pp);
  std::printf("raw DDS ping-pong (2 processes, control-plane QoS, %s): median %.1f us over %zu round trips\n",
              cpu >= 0 ? ("both on CPU " + std::to_string(cpu)).c_str() : "unpinned", ppm, pp.size());
  std::printf("event round trip (4 robots) / raw ping-pong = %.2f\n", ppm > 0 ? rtt4 / ppm : 0.0);
  std::printf(
      "(non-mission = spawn + discovery + teardown; rss_agent = the largest agent peak RSS over all runs;\n"
      " cpu_* = median user+system CPU time of a process over its whole life)\n");
  double la[3] = {0, 0, 0};
  if (getloadavg(la, 3) > 0) std::printf("load average during the benchmark: %.2f %.2f %.2f\n", la[0], la[1], la[2]);
  fs::remove_all(base);
  return 0;
}
