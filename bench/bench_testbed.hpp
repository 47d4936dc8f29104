#pragma once
// Internal to mrtb-bench-testbed: the raw DDS ping-pong and its dispatch table (bench_testbed_pingpong.cpp).
#include <vector>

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

}  // namespace bench_testbed
