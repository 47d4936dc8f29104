// mrtb-bench-testbed: one measured condition (CPU per trial and per event of a DDS session against the
// in-process runner, context switches, retry rounds, round trip) and its table row.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "bench_testbed.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/testbed/runner.hpp"
#include "mrtb/world/outcome_io.hpp"

using namespace mrtb;
namespace fs = std::filesystem;

namespace bench_testbed {

double self_cpu_ms() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return (double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) * 1e3 + double(u.ru_utime.tv_usec + u.ru_stime.tv_usec) / 1e3);
}

// Voluntary + involuntary context switches of a live process (every thread), from /proc.
long ctx_switches(pid_t pid) {
  long total = 0;
  std::error_code ec;
  for (auto& t : fs::directory_iterator("/proc/" + std::to_string(pid) + "/task", ec)) {
    std::ifstream f(t.path() / "status");
    std::string line;
    while (std::getline(f, line))
      if (line.rfind("voluntary_ctxt_switches:", 0) == 0 || line.rfind("nonvoluntary_ctxt_switches:", 0) == 0)
        total += std::atol(line.c_str() + line.find(':') + 1);
  }
  return total;
}

// CPU time of a live process in ms, ns resolution: the sum of its threads' /proc/PID/task/TID/schedstat
// run times (the /proc/PID/stat figures of ProcessRecord count 10 ms ticks).
double sched_cpu_ms(pid_t pid) {
  double ns = 0;
  std::error_code ec;
  for (auto& t : fs::directory_iterator("/proc/" + std::to_string(pid) + "/task", ec)) {
    std::ifstream f(t.path() / "schedstat");
    double run = 0;
    if (f >> run) ns += run;
  }
  return ns / 1e6;
}

CondFigures measure_condition(const fs::path& base, const dds::DdsRunnerOptions& o, const std::string& tag,
                              const std::string& scenario_csv, int robots, int targets, int trials,
                              const std::string& alloc, const std::string& extra_xml) {
  const std::string cfgp = (base / ("cond-" + tag + ".yaml")).string();
  std::ofstream(cfgp) << "mission: {grid_size: 19, robots: " << robots << ", scenario_file: " << scenario_csv
                      << ", num_trials: " << trials + 1 << "}\n"
                      << "allocator: {name: " << alloc << ", bundle_length: 3}\n"
                      << "channel: {model: bernoulli, p: 0.25}\n"
                      << "caps: {max_events: 20000, max_stagnant_events: 2000}\n"
                      << "testbed: {reuse_processes: true}\n";
  RunConfig cfg = load_run_config(cfgp);
  cfg.testbed.cyclonedds_xml = extra_xml;
  auto scs = load_selected_scenarios(cfg);
  CondFigures f;
  f.robots = robots;
  f.targets = targets;
  std::vector<TrialSpec> specs;
  for (auto& sc : scs) specs.push_back(make_trial_spec(cfg, sc));
  std::vector<TrialOutcome> ref;
  const double c0 = self_cpu_ms();
  for (size_t i = 1; i < specs.size(); ++i) ref.push_back(run_trial_inproc(specs[i]));
  f.inproc_cpu_ms = (self_cpu_ms() - c0) / double(std::max<size_t>(1, ref.size()));
  dds::DdsRunner runner(o);
  const auto t0 = std::chrono::steady_clock::now();
  TrialOutcome first = runner.run(cfg, specs[0], (base / tag / "first").string());
  f.first_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (first.status == TrialStatus::Error) {
    std::printf("  %s: first trial failed: %s\n", tag.c_str(), first.error.c_str());
    return f;
  }
  auto proc_cpu = [&](double& world, double& agents) {
    world = agents = 0;
    for (auto& p : runner.last_stats().procs) (p.name == "world" ? world : agents) += sched_cpu_ms(p.pid);
  };
  auto ctx = [&] {
    long n = 0;
    for (auto& p : runner.last_stats().procs) n += ctx_switches(p.pid);
    return n;
  };
  f.cpu = runner.last_stats().cpu;
  double w0, a0;
  proc_cpu(w0, a0);
  const long x0 = ctx();
  const double o0 = self_cpu_ms();
  std::vector<double> rtt;
  double events = 0, msgs = 0, retries = 0;
  for (size_t i = 1; i < specs.size(); ++i) {
    TrialOutcome out = runner.run(cfg, specs[i], (base / tag / std::to_string(i)).string());
    if (out.status == TrialStatus::Error) {
      std::printf("  %s: trial %zu failed: %s\n", tag.c_str(), i, out.error.c_str());
      return f;
    }
    ++f.trials;
    f.equal += dds::outcomes_equal(ref[i - 1], out, nullptr) ? 1 : 0;
    rtt.push_back(runner.last_stats().event_rtt_us_p50);
    retries += double(runner.last_stats().retries);
    events += double(out.events);
    msgs += double(out.bus.sent_total);
  }
  const double o1 = self_cpu_ms();
  const long x1 = ctx();
  double w1, a1;
  proc_cpu(w1, a1);
  runner.end_session();
  const double T = std::max(1, f.trials);
  f.events = events / T;
  f.retries = retries / T;
  f.msgs = msgs / T;
  f.dds_world_ms = (w1 - w0) / T;
  f.dds_agents_ms = (a1 - a0) / T;
  f.dds_orch_ms = (o1 - o0) / T;
  f.dds_cpu_ms = f.dds_world_ms + f.dds_agents_ms + f.dds_orch_ms;
  f.ctx_per_event = events > 0 ? double(x1 - x0) / events : 0;
  f.rtt_us = median(rtt);
  return f;
}

void print_cond_header() {
  std::printf("%-6s %-7s %7s %9s %8s %11s %10s %10s %9s %9s %8s %8s %8s %7s %7s %6s\n", "robots", "targets",
              "trials", "events/tr", "msgs/ev", "inproc_ms", "inproc_us", "dds_ms/tr", "dds_us/ev", "us/msg", "world",
              "agents", "orch", "ctx/ev", "rnd/tr", "equal");
}
void print_cond(const CondFigures& f) {
  const double ev = std::max(1.0, f.events);
  std::printf("%-6d %-7d %7d %9.0f %8.2f %11.2f %10.1f %10.1f %9.1f %9.1f %8.1f %8.1f %8.1f %7.1f %7.1f %3d/%d\n",
              f.robots, f.targets, f.trials, f.events, f.msgs / ev, f.inproc_cpu_ms, 1e3 * f.inproc_cpu_ms / ev,
              f.dds_cpu_ms, 1e3 * f.dds_cpu_ms / ev, f.msgs > 0 ? 1e3 * f.dds_cpu_ms / f.msgs : 0.0, f.dds_world_ms,
              f.dds_agents_ms, f.dds_orch_ms, f.ctx_per_event, f.retries, f.equal, f.trials);
}

}  // namespace bench_testbed
