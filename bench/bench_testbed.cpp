// mrtb-bench-testbed: figures of the DDS testbed on this machine (printed, never asserted).
//   For 2 and 4 robots, medians over R runs of one trial: spawn, discovery, mission, teardown (ms);
//   the round trip of one virtual-time event (wake -> step report, as the world measures it) next to a
//   raw DDS ping-pong (same QoS, same loopback XML, same CPU placement) measured in this program; peak
//   RSS per process (wait4 ru_maxrss).
//   Transport loss: the same R-trial run (4 robots, the allocator, one session) with Cyclone's own
//   packet loss (Internal/Test/XmitLossiness, via testbed.cyclonedds_xml) at 0, 10 % and 30 %: wall
//   time, its ratio to no loss, retransmissions, retry rounds, writes that blocked (> 1 ms, the longest),
//   and whether every outcome equals the in-process one.
//   CPU per trial (--cpu-only 1, also part of the full run): T study trials (4 robots, sessions on, virtual
//   clock) through one DDS session and in-process in the same run: CPU per trial and per event of every
//   process (world, agents: /proc; the orchestrator: getrusage), context switches per event, the event
//   round trip and a raw ping-pong.
//   Scaling (--scaling 1): robots 2, 4, 8, 16 (10 targets) and targets 5, 10, 20, 40 (4 robots) on the
//   19x19 grid, scenarios from the generator (seed 1), T trials each, in-process and DDS: per trial and
//   per event; --data FILE writes the rows as a table for gnuplot (docs/performance.md).
//   --fresh-only 1: only the fresh-process table (testbed.reuse_processes false: spawn, discovery, ...),
//   each outcome checked against in-process.
//   --dispatch 1 (alone, or with --cpu-only / --scaling): the raw ping-pong with each side answering in its waitset loop or in a data-available
//   listener (Cyclone's receive thread), SCHED_BATCH and SCHED_OTHER, R rounds alternating: round trip and
//   CPU per round trip of both processes (what answering on the receive thread would save per hand-off).
//   --baseline 1 adds a row with the CPU levers off (Cyclone WriteBatch false, MRTB_DDS_SCHED_BATCH=0,
//   MRTB_DDS_DISPATCH=waitset), one with the world's and the agents' loops on their main threads
//   (waitset) and one with only the world's on the receive thread (MRTB_DDS_DISPATCH=world).
//   mrtb-bench-testbed [--runs R] [--allocator NAME] [--pin auto|off|CPU] [--loss-only 1] [--xml FRAGMENT]
//                      [--loss-levels 0,100,300] [--cpu-only 1] [--fresh-only 1] [--baseline 1] [--trials T] [--scaling 1] [--data FILE]
//                      [--dispatch 1]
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
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "bench_testbed.hpp"
#include "mrtb/core/scenario.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/testbed/domain_lease.hpp"
#include "mrtb/testbed/runner.hpp"
#include "mrtb/world/outcome_io.hpp"

using namespace mrtb;
using bench_testbed::CondFigures;
using bench_testbed::measure_condition;
using bench_testbed::median;
using bench_testbed::print_cond;
using bench_testbed::print_cond_header;
namespace fs = std::filesystem;

namespace {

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
  long rexmit = 0, retries = 0, served = 0, dups = 0, blocked = 0;
  double blocked_max = 0, start_ms = 0;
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
    if (r == 0) start_ms = runner.last_stats().spawn_ms + runner.last_stats().discovery_ms;
    mission.push_back(runner.last_stats().mission_ms);
    for (auto& p : runner.last_stats().procs) {
      rexmit += std::max(0L, p.rexmit_bytes);
      blocked += p.blocked_writes;
      blocked_max = std::max(blocked_max, p.blocked_write_max_ms);
    }
    retries += runner.last_stats().retries;
    served += runner.last_stats().agent_retries_served;
    dups += runner.last_stats().duplicate_reports + runner.last_stats().agent_duplicates;
    equal += dds::outcomes_equal(run_trial_inproc(spec), out, nullptr) ? 1 : 0;
  }
  const auto t_end = std::chrono::steady_clock::now();
  runner.end_session();
  const auto t1 = std::chrono::steady_clock::now();
  const double ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
  const double end_ms = std::chrono::duration<double, std::milli>(t1 - t_end).count();
  std::printf("%-9.1f %10.0f %8.2f %9.1f %7.1f %12.1f %10ld %8ld %8ld %8ld %8ld %10.1f %8d/%d\n", permille / 10.0, ms,
              base_ms > 0 ? ms / base_ms : 1.0, start_ms, end_ms, median(mission), rexmit, retries, served, dups,
              blocked, blocked_max, equal, ok);
  return ms;
}

namespace {

struct Args {
  int runs = 10;
  bool loss_only = false, cpu_only = false, scaling = false, baseline = false, fresh_only = false, dispatch = false;
  int trials = 20;
  std::string data_file;
  std::string alloc = "acbba", pin = "", extra_xml;
  std::vector<int> levels{0, 100, 300};
};

Args parse_args(int argc, char** argv) {
  Args a;
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string k = argv[i];
    if (k == "--runs")
      a.runs = std::atoi(argv[i + 1]);
    else if (k == "--allocator")
      a.alloc = argv[i + 1];
    else if (k == "--pin")
      a.pin = argv[i + 1];
    else if (k == "--loss-only")
      a.loss_only = std::atoi(argv[i + 1]) != 0;
    else if (k == "--fresh-only")
      a.fresh_only = std::atoi(argv[i + 1]) != 0;
    else if (k == "--cpu-only")
      a.cpu_only = std::atoi(argv[i + 1]) != 0;
    else if (k == "--dispatch")
      a.dispatch = std::atoi(argv[i + 1]) != 0;
    else if (k == "--baseline")
      a.baseline = std::atoi(argv[i + 1]) != 0;
    else if (k == "--scaling")
      a.scaling = std::atoi(argv[i + 1]) != 0;
    else if (k == "--trials")
      a.trials = std::max(1, std::atoi(argv[i + 1]));
    else if (k == "--data")
      a.data_file = argv[i + 1];
    else if (k == "--xml")
      a.extra_xml = argv[i + 1];
    else if (k == "--loss-levels") {  // per mille, comma-separated; the first is the reference
      a.levels.clear();
      for (const char* p = argv[i + 1]; *p;) {
        char* e = nullptr;
        a.levels.push_back(int(std::strtol(p, &e, 10)));
        p = *e == ',' ? e + 1 : e;
        if (e == p && *p) break;
      }
    }
  }
  return a;
}

void load_line() {
  double la[3] = {0, 0, 0};
  if (getloadavg(la, 3) > 0) std::printf("load average during the benchmark: %.2f %.2f %.2f\n", la[0], la[1], la[2]);
}

// The sections of the benchmark, each printing its table.
class Bench {
 public:
  explicit Bench(const Args& a) : a_(a) {
    fs::create_directories(base_);
    // o_.bin_dir left empty: MRTB_BIN_DIR from the environment, else this program's own folder (a copied build
    // measures its own binaries)
    o_.pin = a.pin;
  }
  const fs::path& base() const { return base_; }

  // CPU per study trial (4 robots, sessions on), in-process beside it; returns the event round trip.
  double cpu_section() {
    std::printf(
        "CPU per study trial (4 robots, %s B=3, Bernoulli 0.25, study trials 1..%d, one DDS session, virtual "
        "clock; DDS = world + agents + orchestrator; ctx/ev = context switches of the session's processes per "
        "event; rnd/tr = the world's retry rounds per trial, without transport loss each one spurious):\n",
        a_.alloc.c_str(), a_.trials);
    print_cond_header();
    if (a_.baseline) {  // the CPU levers off: Cyclone writes unbatched, SCHED_OTHER, the waitset event loop
      ::setenv("MRTB_DDS_SCHED_BATCH", "0", 1);
      ::setenv("MRTB_DDS_DISPATCH", "waitset", 1);
      CondFigures b = measure_condition(base_, o_, "cpu4-base",
                                        std::string(MRTB_SOURCE_DIR) + "/configs/scenarios/known_visit_10target_300.csv",
                                        4, 10, a_.trials, a_.alloc,
                                        a_.extra_xml + "<Internal><WriteBatch>false</WriteBatch></Internal>");
      ::unsetenv("MRTB_DDS_SCHED_BATCH");
      ::unsetenv("MRTB_DDS_DISPATCH");
      std::printf("(levers off: WriteBatch false, SCHED_OTHER, the waitset event loop; event round trip %.1f us)\n",
                  b.rtt_us);
      print_cond(b);
    }
    if (a_.baseline) {  // the loops on their main threads, as before the dispatch on the receive thread
      ::setenv("MRTB_DDS_DISPATCH", "waitset", 1);
      CondFigures w = measure_condition(base_, o_, "cpu4-waitset",
                                        std::string(MRTB_SOURCE_DIR) + "/configs/scenarios/known_visit_10target_300.csv",
                                        4, 10, a_.trials, a_.alloc, a_.extra_xml);
      ::setenv("MRTB_DDS_DISPATCH", "world", 1);
      CondFigures wo = measure_condition(base_, o_, "cpu4-world",
                                         std::string(MRTB_SOURCE_DIR) + "/configs/scenarios/known_visit_10target_300.csv",
                                         4, 10, a_.trials, a_.alloc, a_.extra_xml);
      ::unsetenv("MRTB_DDS_DISPATCH");
      std::printf("(the world's and the agents' loops on their main threads, MRTB_DDS_DISPATCH=waitset; event round "
                  "trip %.1f us)\n",
                  w.rtt_us);
      print_cond(w);
      std::printf("(only the world's event loop on the receive thread, MRTB_DDS_DISPATCH=world; event round trip "
                  "%.1f us)\n",
                  wo.rtt_us);
      print_cond(wo);
    }
    CondFigures f = measure_condition(base_, o_, "cpu4",
                                      std::string(MRTB_SOURCE_DIR) + "/configs/scenarios/known_visit_10target_300.csv", 4,
                                      10, a_.trials, a_.alloc, a_.extra_xml);
    print_cond(f);
    std::printf(
        "DDS / in-process CPU per trial: %.0fx; first trial of the session (spawn + discovery + trial): %.0f ms wall\n\n",
        f.inproc_cpu_ms > 0 ? f.dds_cpu_ms / f.inproc_cpu_ms : 0.0, f.first_ms);
    cpu_ = f.cpu;
    return f.rtt_us;
  }

  void ping_section(double rtt4) { bench_testbed::print_ping_reference(cpu_, rtt4); }

  // The raw ping-pong with waitset or receive-thread dispatch on each side (bench_testbed_pingpong.cpp).
  void dispatch_section(int iters) {
    // Both processes on one CPU, as the runner places a run's processes (--pin CPU, else CPU 0; --pin off: unpinned).
    const int cpu = a_.pin == "off" ? -1
                    : (!a_.pin.empty() && std::isdigit(static_cast<unsigned char>(a_.pin[0])) ? std::atoi(a_.pin.c_str())
                                                                                               : 0);
    bench_testbed::print_dispatch(cpu, a_.runs, iters);
  }

  void scaling_section() {
    std::FILE* df = a_.data_file.empty() ? nullptr : std::fopen(a_.data_file.c_str(), "w");
    if (df)
      std::fprintf(df,
                   "# sweep robots targets events_per_trial msgs_per_event inproc_ms_per_trial inproc_us_per_event "
                   "dds_ms_per_trial dds_us_per_event dds_us_per_msg ctx_per_event equal trials\n");
    std::printf(
        "scaling (19x19 grid, generated scenarios seed 1, %s B=3, Bernoulli 0.25, %d trials per row, one "
        "DDS session per row):\n",
        a_.alloc.c_str(), a_.trials);
    print_cond_header();
    struct Row {
      const char* sweep;
      int r, t;
    };
    const std::vector<Row> rows{{"robots", 2, 10}, {"robots", 4, 10},  {"robots", 8, 10}, {"robots", 16, 10},
                                {"targets", 4, 5}, {"targets", 4, 20}, {"targets", 4, 40}};
    std::vector<std::string> by_robots, by_targets;
    for (auto& row : rows) {
      const std::string line = scaling_row(row.r, row.t);
      if (row.t == 10) by_robots.push_back(std::string("robots ") + line);
      if (row.r == 4) by_targets.push_back(std::string("targets ") + line);  // 4 robots, 10 targets: both
    }
    if (df) {  // two gnuplot data blocks: index 0 = the robots sweep, index 1 = the targets sweep
      std::sort(by_targets.begin(), by_targets.end(), [](const std::string& a, const std::string& b) {
        return std::atoi(a.c_str() + 10) < std::atoi(b.c_str() + 10);  // "targets 4 T ..."
      });
      for (auto& l : by_robots) std::fputs(l.c_str(), df);
      std::fputs("\n\n", df);
      for (auto& l : by_targets) std::fputs(l.c_str(), df);
    }
    if (df) std::fclose(df);
    std::printf(
        "(msgs/ev = messages published per event; us/msg = DDS CPU per published message; each is\n"
        " delivered to robots-1 peers; rnd/tr = the world's retry rounds per trial)\n");
  }

  void loss_section() {
    std::printf(
        "transport loss (Cyclone Internal/Test/XmitLossiness on every process; %d trials, 4 robots, %s B=3, "
        "one session, each outcome checked against in-process):\n",
        a_.runs, a_.alloc.c_str());
    std::printf("%-9s %10s %8s %9s %7s %12s %10s %8s %8s %8s %8s %10s %10s\n", "loss_%", "wall_ms", "x_no_loss",
                "start_ms", "end_ms", "mission_ms", "rexmit_B", "retries", "served", "dups", "blocked", "blk_max_ms",
                "equal");
    double b0 = 0;
    for (size_t i = 0; i < a_.levels.size(); ++i) {
      const double ms = loss_row(base_, o_, a_.alloc, a_.runs, a_.levels[i], a_.extra_xml, b0);
      if (i == 0) b0 = ms;
    }
    std::printf(
        "(start_ms = spawn + discovery of the first trial; end_ms = the session's end: QUIT, BYE, FIN,\n"
        " every process reaped; mission_ms = median; blocked = reliable writes over 1 ms, all processes and\n"
        " trials; blk_max_ms = the longest)\n\n");
  }

  // Fresh processes per trial (testbed.reuse_processes false): spawn .. teardown, 2 and 4 robots.
  void fresh_section() {
    std::printf("mrtb-bench-testbed: %d runs per size, allocator %s, bernoulli 0.25, trial 0..%d of the study file\n",
                a_.runs, a_.alloc.c_str(), a_.runs - 1);
    std::printf("%-7s %9s %10s %9s %10s %12s %8s %12s %10s %10s %10s %10s\n", "robots", "spawn_ms", "discov_ms",
                "mission", "teardown", "non-mission", "events", "event_rtt_us", "rss_world", "rss_agent", "cpu_world",
                "cpu_agent");
    for (int n : {2, 4}) fresh_row(n);
  }

  // Sessions (testbed.reuse_processes: true): consecutive trials on one set of processes.
  void session_section() {
    std::printf(
        "\nwith process reuse (one session, %d consecutive trials after the first; medians over the reused trials):\n",
        a_.runs);
    std::printf("%-7s %12s %12s %12s %9s %12s %10s %14s\n", "robots", "first_total", "pre_ms", "post_ms", "mission",
                "event_rtt_us", "runs/s", "overhead/trial");
    for (int n : {2, 4}) session_row(n);
    std::printf(
        "(pre = run() called -> the world's time 0; post = mission ended -> run() returns; runs/s = reused trials\n"
        " back to back on one session, single thread)\n\n");
  }

  double rtt4() const { return rtt4_; }
  int fresh_ok() const { return fresh_ok_; }
  int fresh_equal() const { return fresh_equal_; }

 private:
  // One row of the scaling table (printed) and its line for the data file.
  std::string scaling_row(int robots, int targets) {
    const std::string csv =
        (base_ / ("gen-" + std::to_string(robots) + "-" + std::to_string(targets) + ".csv")).string();
    {
      std::ofstream f(csv);
      write_scenarios_csv(f, generate_scenarios(19, a_.trials + 1, targets, robots, 1));
    }
    CondFigures f = measure_condition(base_, o_, "s" + std::to_string(robots) + "-" + std::to_string(targets), csv,
                                      robots, targets, a_.trials, a_.alloc, a_.extra_xml);
    print_cond(f);
    std::fflush(stdout);
    const double ev = std::max(1.0, f.events);
    char line[256];
    std::snprintf(line, sizeof line, "%d %d %.1f %.3f %.3f %.2f %.2f %.2f %.2f %.2f %d %d\n", f.robots, f.targets,
                  f.events, f.msgs / ev, f.inproc_cpu_ms, 1e3 * f.inproc_cpu_ms / ev, f.dds_cpu_ms,
                  1e3 * f.dds_cpu_ms / ev, f.msgs > 0 ? 1e3 * f.dds_cpu_ms / f.msgs : 0.0, f.ctx_per_event, f.equal,
                  f.trials);
    return line;
  }

  // The study config for n robots with `trials` trials (and process reuse when `reuse`).
  RunConfig study_config(const std::string& name, int n, int trials, bool reuse) {
    const std::string cfgp = (base_ / (name + std::to_string(n) + ".yaml")).string();
    std::ofstream(cfgp) << "mission: {grid_size: 19, robots: " << n << ", scenario_file: " << MRTB_SOURCE_DIR
                        << "/configs/scenarios/known_visit_10target_300.csv, num_trials: " << trials << "}\n"
                        << "allocator: {name: " << a_.alloc << ", bundle_length: 3}\n"
                        << "channel: {model: bernoulli, p: 0.25}\n"
                        << (reuse ? "testbed: {reuse_processes: true}\n" : "");
    return load_run_config(cfgp);
  }

  void fresh_row(int n) {
    RunConfig cfg = study_config("cfg", n, a_.runs, false);
    cfg.testbed.reuse_processes = false;  // this table: one process set per run (spawn .. teardown)
    auto scs = load_selected_scenarios(cfg);
    dds::DdsRunner runner(o_);
    std::vector<double> sp, di, mi, te, nm, rt, ev;
    std::vector<double> rss_w, rss_a, cpu_w, cpu_a;
    for (int r = 0; r < a_.runs && r < int(scs.size()); ++r) {
      TrialSpec spec = make_trial_spec(cfg, scs[size_t(r)]);
      TrialOutcome out = runner.run(cfg, spec, (base_ / ("n" + std::to_string(n)) / std::to_string(r)).string());
      const auto& s = runner.last_stats();
      if (out.status == TrialStatus::Error) {
        std::printf("  run %d failed: %s\n", r, out.error.c_str());
        continue;
      }
      cpu_ = s.cpu;
      ++fresh_ok_;
      fresh_equal_ += dds::outcomes_equal(run_trial_inproc(spec), out, nullptr) ? 1 : 0;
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
    if (n == 4) rtt4_ = median(rt);
  }

  void session_row(int n) {
    RunConfig cfg = study_config("cfgs", n, a_.runs + 1, true);
    auto scs = load_selected_scenarios(cfg);
    dds::DdsRunner runner(o_);
    std::vector<double> pre, post, mi, rt, ov;
    double first = 0, wall = 0;
    int ok = 0;
    for (int r = 0; r <= a_.runs && r < int(scs.size()); ++r) {
      TrialSpec spec = make_trial_spec(cfg, scs[size_t(r)]);
      const auto t0 = std::chrono::steady_clock::now();
      TrialOutcome out = runner.run(cfg, spec, (base_ / ("s" + std::to_string(n)) / std::to_string(r)).string());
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

  const Args& a_;
  const fs::path base_ = fs::temp_directory_path() / ("mrtb-bench-testbed-" + std::to_string(::getpid()));
  dds::DdsRunnerOptions o_;
  int cpu_ = -1;
  double rtt4_ = 0;
  int fresh_ok_ = 0, fresh_equal_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  const Args a = parse_args(argc, argv);
  Bench b(a);
  if (a.dispatch || a.cpu_only || a.scaling) {
    double la[3] = {0, 0, 0};
    if (getloadavg(la, 3) > 0) std::printf("load average at the start: %.2f %.2f %.2f\n", la[0], la[1], la[2]);
    if (a.dispatch) b.dispatch_section(2000);
    if (a.cpu_only) b.ping_section(b.cpu_section());
    if (a.scaling) b.scaling_section();
    load_line();
    fs::remove_all(b.base());
    return 0;
  }
  if (!a.fresh_only) {
    b.loss_section();
    if (a.loss_only) {
      if (!std::getenv("MRTB_BENCH_KEEP")) fs::remove_all(b.base());  // MRTB_BENCH_KEEP=1: keep the trial folders
      return 0;
    }
  }
  b.fresh_section();
  if (a.fresh_only) {
    std::printf(
        "(spawn = first fork -> the last participant created; discovery = -> every endpoint matched and\n"
        " the ready barrier passed; outcomes checked against in-process: %d/%d equal)\n",
        b.fresh_equal(), b.fresh_ok());
    load_line();
    fs::remove_all(b.base());
    return 0;
  }
  b.session_section();
  const double rtt_s = b.cpu_section();
  b.ping_section(rtt_s);
  std::printf("(fresh processes, 4 robots: event round trip %.1f us)\n", b.rtt4());
  std::printf(
      "(non-mission = spawn + discovery + teardown; rss_agent = the largest agent peak RSS over all runs;\n"
      " cpu_* = median user+system CPU time of a process over its whole life)\n");
  load_line();
  fs::remove_all(b.base());
  return 0;
}
