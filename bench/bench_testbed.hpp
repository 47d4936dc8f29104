#pragma once
// Internal to mrtb-bench-testbed: the raw DDS ping-pong (bench_testbed_pingpong.cpp).
#include <vector>

namespace bench_testbed {

// Pins this process to `cpu` (none when cpu < 0).
void pin_self(int cpu);
// Round trips (us) of a raw DDS ping-pong between two processes (Command -> Report, control-plane QoS,
// waitsets), both on `cpu` when cpu >= 0.
std::vector<double> ping_pong(int cpu, int iters);

}  // namespace bench_testbed
