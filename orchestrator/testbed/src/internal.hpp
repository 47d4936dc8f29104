#pragma once
// The DDS runner's parts, shared by its source files (not installed): process supervision
// (supervision.cpp: spawn, reap, wait, teardown), domain leases (domain_lease.cpp), the sessions every
// trial runs in (session.cpp) and the runner itself (runner.cpp).
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <string>
#include <vector>

#include "mrtb/testbed/domain_lease.hpp"
#include "mrtb/testbed/launcher.hpp"
#include "mrtb/testbed/runner.hpp"

namespace mrtb::dds {

int64_t now_ns();
// The failure text of a trial aborted by a stop request (first SIGINT / SIGTERM).
std::string interrupted_text();

uint64_t fresh_run_id();
std::string self_dir();

// ---------------- process supervision ----------------
struct Child {
  ProcessRecord rec;
  int pidfd = -1;
  bool done = false;
  int64_t t_spawn = 0, t_exit = 0;
};
// fork/execve in its own process group, PDEATHSIG, stdout/stderr to `log_path`, pinned to `cpu` (-1:
// not pinned); `ctl_fd` becomes the child's fd 3 (`ctl_on_stdio`: its stdin and stdout instead, and
// only stderr goes to the log); `lease_fd` (the run's DomainLease, > 3) is inherited under its own
// number, so the domain stays reserved while the child lives.
Child spawn(const std::string& name, const std::string& exe, const std::vector<std::string>& args,
            const std::vector<std::string>& env, const std::string& log_path, int cpu, int ctl_fd = -1,
            int lease_fd = -1, bool ctl_on_stdio = false);
// Process k of a Placement (0 = world, r + 1 = agent r) on its host (testbed.hosts; local by default);
// `ctl_fd` (the world's control socket) reaches it as Placement::command arranges for its launcher.
Child spawn_placed(const Placement& pl, int k, const std::string& name, const std::string& exe_name,
                   const std::vector<std::string>& args, const std::vector<std::string>& env, const std::string& wd,
                   int cpu, int lease_fd, int ctl_fd = -1);
bool reap(Child& c, bool block);
std::string how(const ProcessRecord& r);
// Waits (poll on pidfds, at most 100 ms) until a child changes state or `deadline_ns`.
void wait_any(std::vector<Child>& cs, int64_t deadline_ns, int extra_fd = -1);
// SIGTERM to every live child's group, SIGKILL after `grace_s`, reap.
void teardown(std::vector<Child>& cs, double grace_s);
// CPU time (ms) and peak RSS (kB) of a live process so far, from /proc.
void snapshot(Child& c);
// Why a child's exit fails the trial: "world exited with status 3 (see world.log)" / "agent 01 exited
// with signal 11 (Segmentation fault) in allocator call choose_goal of plugin X (see agent_01.log)":
// the allocator call from the fatal-signal report in its log, in the trial's work folder `wd`.
std::string child_failure(size_t i, const Child& c, const std::string& wd);

// ---------------- the runner's files ----------------
std::string processes_yaml(const std::vector<Child>& cs, uint64_t run_id, int domain, int cpu, uint64_t session_id,
                           long session_trial);
std::string read_text(const std::string& p);
void read_timing(const std::string& wd, int64_t t_call, int64_t t_spawn, int64_t t_ret, DdsRunStats& st);
std::string fmt_s(double v);
int choose_cpu(const std::string& pin, int domain);
std::string realtime_pin(const RunConfig& cfg, const std::string& pin);  // testbed.clock realtime: auto = off

// ---------------- sessions: the processes of one trial, or of consecutive compatible trials ----------------
struct DdsRunner::Session {
  DomainLease lease;
  uint64_t id = 0;
  std::string key;
  int robots = 0;
  int cpu = -1;
  double grace_s = 1.0;
  Placement place;
  std::vector<Child> cs;
  int ctl = -1;  // our end of the world's control socket
  std::string rbuf;
  long trials = 0;
  bool broken = false;

  // Per process (as cs): the log file it writes now, open for reading, and its size when the last
  // trial ended. A process moves to a trial's folder only when that trial begins, so what it writes
  // between trials (a crash, say) lands in the previous trial's log, whose folder a campaign removes
  // once that trial succeeded; a failed trial's folder gets those lines (keep_logs).
  struct LogTail {
    int fd = -1;
    long long mark = 0;
  };
  std::vector<LogTail> logs;

  ~Session() {
    kill_all();
    for (auto& l : logs)
      if (l.fd >= 0) ::close(l.fd);
  }
  // After a trial in `wd` that succeeded: from now on the processes' lines go on in wd's logs.
  void follow_logs(const std::string& wd);
  // After a trial in `wd` that failed: every process without a log in wd gets one holding what it wrote
  // since the previous trial ended (its reason may name that log).
  void keep_logs(const std::string& wd);

  bool send_line(const std::string& l) {
    std::string t = l + "\n";
    size_t off = 0;
    while (off < t.size()) {
      ssize_t n = ::send(ctl, t.data() + off, t.size() - off, MSG_NOSIGNAL);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return false;
      off += size_t(n);
    }
    return true;
  }
  // Reads what the socket has (non-blocking); false on EOF / error.
  bool pump() {
    for (;;) {
      char b[1024];
      ssize_t n = ::recv(ctl, b, sizeof b, MSG_DONTWAIT);
      if (n > 0) {
        rbuf.append(b, size_t(n));
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return true;
      return false;
    }
  }
  bool take_line(std::string& l) {
    auto nl = rbuf.find('\n');
    if (nl == std::string::npos) return false;
    l = rbuf.substr(0, nl);
    rbuf.erase(0, nl + 1);
    return true;
  }
  void close_ctl() {
    if (ctl >= 0) ::close(ctl);
    ctl = -1;
  }
  // Orderly end: the world sends QUIT to the agents (BYE, FIN) and exits; what is left after the
  // grace gets SIGTERM, then SIGKILL after the grace again.
  void quit() {
    if (ctl >= 0 && !broken) {
      send_line("quit");
      const int64_t deadline = now_ns() + int64_t(grace_s * 1e9);
      for (;;) {
        bool all = true;
        for (auto& c : cs) all = reap(c, false) && all;
        if (all || now_ns() >= deadline) break;
        wait_any(cs, deadline);
      }
    }
    kill_all();
  }
  void kill_all() {
    close_ctl();
    if (!cs.empty()) teardown(cs, grace_s);
  }
};

}  // namespace mrtb::dds
