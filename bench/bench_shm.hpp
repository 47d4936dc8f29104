#pragma once
// Internal to mrtb-bench-shm: what the launcher (bench_shm.cpp) and the roles it starts as child
// processes (bench_shm_roles.cpp: coordinator, agents, probes) share.
#include <dds/dds.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

namespace bench_shm {

inline int64_t now_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return int64_t(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
inline int64_t cpu_ns() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return int64_t(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
inline int64_t ctx_switches() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_nvcsw + ru.ru_nivcsw;
}
[[noreturn]] inline void die(const std::string& m) {
  std::fprintf(stderr, "mrtb-bench-shm: %s\n", m.c_str());
  std::fflush(stderr);
  _exit(1);
}
inline dds_return_t ck(dds_return_t rc, const char* what) {
  if (rc < 0) die(std::string(what) + ": " + dds_strretcode(rc));
  return rc;
}

// The options of a role (a child process).
struct RoleArgs {
  std::string role;  // coord | agent
  int id = 0;        // agent id
  int agents = 4;
  int msgs = 2;
  long events = 20000;
  long warmup = 500;
  bool shm_qos = false;  // keep-last depth D, ignorelocal none (what iceoryx needs)
  int depth = 64;
  bool cmd_topics = false;  // a command topic per agent instead of a partition per agent
};

// The coordinator, an agent, and the two probes (docs: the comment of bench_shm.cpp).
int run_agent(const RoleArgs& a);
int run_coord(const RoleArgs& a);
int run_probe(const RoleArgs& a);
int run_probe_e2e(bool writer);

}  // namespace bench_shm
