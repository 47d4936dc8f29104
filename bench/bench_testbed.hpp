#pragma once
// Internal to mrtb-bench-testbed: the raw DDS ping-pong and its dispatch table (bench_testbed_pingpong.cpp),
// one measured condition and its row (bench_testbed_condition.cpp).
#include <sys/types.h>

#include <filesystem>
#include <string>
#include <vector>

#include "mrtb/testbed/runner.hpp"

namespace bench_testbed {

// Pins this process to `cpu` (none when cpu < 0).
void pin_self(int cpu);
// Round trips (us) of a raw DDS ping-pong between two processes (Command -> Report, control-plane QoS,
// waitsets), both on `cpu` when cpu >= 0.
std::vector<double> ping_pong(int cpu, int iters);

// Where a process answers the samples it reads: its application thread's waitset loop (the testbed's
// processes today) or the reader's data-available listener, run on Cyclone's receive thread.
enum class Dispatch { waitset, listener };
const char* dispatch_name(Dispatch d);

struct PingPong {
  std::vector<double> rtt;                  // us, one per measured round trip
  double ping_cpu_us = 0, pong_cpu_us = 0;  // CPU per measured round trip of each process (every thread)
  bool complete = false;                    // every round trip answered
};
// The same ping-pong, each side dispatching as given, both processes SCHED_BATCH when sched_batch (as
// the testbed's virtual-time processes run) or SCHED_OTHER.
PingPong ping_pong(int cpu, int iters, Dispatch ping, Dispatch pong, bool sched_batch);
// Prints the raw ping-pong's median round trip and the ratio of the event round trip `rtt4` to it.
void print_ping_reference(int cpu, double rtt4);
// Prints the dispatch table (mrtb-bench-testbed --dispatch 1): every pairing of waitset and listener on
// the two sides under SCHED_BATCH and SCHED_OTHER, `rounds` rounds alternating the configurations
// (A B C ... A B C), `iters` round trips each; round trip and CPU per round trip of both processes.
void print_dispatch(int cpu, int rounds, int iters);

// The median (0 for none).
double median(std::vector<double> v);

double self_cpu_ms();          // this process's CPU time (getrusage), ms
long ctx_switches(pid_t pid);  // voluntary + involuntary context switches of a live process (every thread)
double sched_cpu_ms(pid_t pid);  // CPU time of a live process, ns resolution (its threads' schedstat), ms

// One measured condition: T trials in-process, then the same T trials (plus a first, unmeasured one that
// spawns the session) over DDS through one session. CPU per trial over DDS = the growth of every session
// process's CPU time (/proc, 10 ms ticks, so T trials are summed) plus the orchestrator's own, over the
// T measured trials, divided by T (the session's Cyclone threads live as long as the process).
struct CondFigures {
  int robots = 0, targets = 0, trials = 0, equal = 0;
  double events = 0, msgs = 0;  // per trial (means)
  double inproc_cpu_ms = 0;     // per trial
  double dds_cpu_ms = 0;        // per trial, every process (world + agents + orchestrator)
  double dds_world_ms = 0, dds_agents_ms = 0, dds_orch_ms = 0;
  double ctx_per_event = 0;
  double retries = 0;  // the world's retry rounds per trial (DdsRunStats::retries; none without transport loss is spurious)
  double rtt_us = 0;  // median of the trials' median event round trip
  double first_ms = 0;
  int cpu = -1;
};

CondFigures measure_condition(const std::filesystem::path& base, const mrtb::dds::DdsRunnerOptions& o,
                              const std::string& tag, const std::string& scenario_csv, int robots, int targets,
                              int trials, const std::string& alloc, const std::string& extra_xml);
void print_cond_header();
void print_cond(const CondFigures& f);

}  // namespace bench_testbed
