#include "internal.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <atomic>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include "mrtb/core/errors.hpp"
#include "mrtb/core/fatal_signal.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/orchestrator/signals.hpp"
#include "mrtb/sim/tables.hpp"
#include "mrtb/testbed/zygote.hpp"
#include "mrtb/world/outcome_io.hpp"

extern char** environ;

namespace mrtb::dds {

namespace fs = std::filesystem;

Child spawn(const std::string& name, const std::string& exe, const std::vector<std::string>& args,
            const std::vector<std::string>& env, const std::string& log_path, int cpu, int ctl_fd, int lease_fd,
            bool ctl_on_stdio) {
  std::vector<char*> argv, envp;
  argv.push_back(const_cast<char*>(exe.c_str()));
  for (auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  for (auto& e : env) envp.push_back(const_cast<char*>(e.c_str()));
  envp.push_back(nullptr);
  int logfd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0644);
  if (logfd < 0) throw std::runtime_error("cannot create " + log_path + ": " + std::strerror(errno));
  const pid_t parent = ::getpid();
  Child c;
  c.rec.name = name;
  c.t_spawn = now_ns();
  // The zygote's fork of the same program (mrtb/testbed/zygote.hpp), else fork + exec.
  std::vector<std::string> av{exe};
  av.insert(av.end(), args.begin(), args.end());
  pid_t pid = ctl_on_stdio ? -1 : zygote_spawn(av, env, logfd, ctl_fd, cpu, lease_fd);
  c.rec.launch = pid > 0 ? "zygote" : "exec";
  if (pid <= 0) pid = ::fork();
  if (pid < 0) {
    ::close(logfd);
    throw std::runtime_error("fork failed: " + std::string(std::strerror(errno)));
  }
  if (pid == 0) {
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);
    ::signal(SIGINT, SIG_DFL);
    ::signal(SIGTERM, SIG_DFL);
    if (cpu >= 0) {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(cpu, &set);
      ::sched_setaffinity(0, sizeof set, &set);
    }
    const bool stdio_ctl = ctl_on_stdio && ctl_fd >= 0;
    if (stdio_ctl) {  // the control socket on stdin and stdout (ssh forwards them), stderr to the log
      ::dup2(ctl_fd, 0);
      ::dup2(ctl_fd, 1);
    } else {
      int nul = ::open("/dev/null", O_RDONLY);
      if (nul >= 0) ::dup2(nul, 0);
      ::dup2(logfd, 1);
    }
    ::dup2(logfd, 2);
    if (ctl_fd >= 0 && !stdio_ctl) {  // the session's control socket becomes fd 3
      if (ctl_fd == 3)
        ::fcntl(3, F_SETFD, 0);
      else
        ::dup2(ctl_fd, 3);
    }
    if (lease_fd > 3) ::fcntl(lease_fd, F_SETFD, 0);
    ::execve(exe.c_str(), argv.data(), envp.data());
    const char msg[] = "exec failed\n";
    (void)!::write(2, msg, sizeof msg - 1);
    ::_exit(127);
  }
  ::setpgid(pid, pid);
  ::close(logfd);
  register_child(pid);
  c.rec.pid = pid;
  c.pidfd = int(::syscall(SYS_pidfd_open, pid, 0));
  return c;
}

bool reap(Child& c, bool block) {
  if (c.done) return true;
  int st = 0;
  rusage ru{};
  pid_t r = ::wait4(c.rec.pid, &st, block ? 0 : WNOHANG, &ru);
  if (r != c.rec.pid) return false;
  c.done = true;
  c.t_exit = now_ns();
  c.rec.wall_ms = double(c.t_exit - c.t_spawn) / 1e6;
  c.rec.maxrss_kb = ru.ru_maxrss;
  c.rec.cpu_ms =
      double(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) * 1e3 + double(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) / 1e3;
  if (WIFEXITED(st)) {
    c.rec.exited = true;
    c.rec.exit_code = WEXITSTATUS(st);
  } else if (WIFSIGNALED(st)) {
    c.rec.signal = WTERMSIG(st);
  }
  if (c.pidfd >= 0) ::close(c.pidfd);
  c.pidfd = -1;
  unregister_child(c.rec.pid);
  if (c.rec.terminated_by_us) signal_remote(c.rec.pid, SIGKILL);  // an ssh client we ended: its process on the host too
  forget_remote(c.rec.pid);
  return true;
}

Child spawn_placed(const Placement& pl, int k, const std::string& name, const std::string& exe_name,
                   const std::vector<std::string>& args, const std::vector<std::string>& env, const std::string& wd,
                   int cpu, int lease_fd, int ctl_fd) {
  const LaunchCmd lc = pl.command(k, exe_name, args, env, wd, cpu, ctl_fd >= 0);
  Child c = spawn(name, lc.exe, lc.args, lc.env, wd + "/" + name + ".log", lc.cpu, ctl_fd, lease_fd, lc.ctl_on_stdio);
  note_remote(c.rec.pid, lc);
  return c;
}

std::string how(const ProcessRecord& r) {
  if (r.exited) return "exited with status " + std::to_string(r.exit_code);
  return "exited with " + describe_signal(r.signal);
}

// Waits (poll on pidfds) until a child changes state or `deadline_ns`.
void wait_any(std::vector<Child>& cs, int64_t deadline_ns, int extra_fd) {
  std::vector<pollfd> fds;
  if (extra_fd >= 0) fds.push_back(pollfd{extra_fd, POLLIN, 0});
  bool no_pidfd = false;
  for (auto& c : cs)
    if (!c.done) {
      if (c.pidfd >= 0)
        fds.push_back(pollfd{c.pidfd, POLLIN, 0});
      else
        no_pidfd = true;
    }
  int64_t left = deadline_ns - now_ns();
  if (left <= 0) return;
  int ms = int(std::min<int64_t>(left / 1000000 + 1, no_pidfd ? 10 : 100));
  if (fds.empty()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(std::min(ms, 10)));
    return;
  }
  ::poll(fds.data(), fds.size(), ms);
}

void teardown(std::vector<Child>& cs, double grace_s) {
  bool any = false;
  for (auto& c : cs) {
    reap(c, false);
    if (!c.done) {
      signal_remote(c.rec.pid, SIGTERM);
      ::kill(-c.rec.pid, SIGTERM);
      c.rec.terminated_by_us = true;
      any = true;
    }
  }
  if (any) {
    const int64_t deadline = now_ns() + int64_t(grace_s * 1e9);
    for (;;) {
      bool all = true;
      for (auto& c : cs) all = reap(c, false) && all;
      if (all || now_ns() >= deadline) break;
      wait_any(cs, deadline);
    }
  }
  for (auto& c : cs) {
    if (!c.done) {
      ::kill(-c.rec.pid, SIGKILL);
      reap(c, true);
    }
    ::kill(-c.rec.pid, SIGKILL);  // anything left in its process group
  }
}

void snapshot(Child& c) {
  c.rec.alive = !c.done;
  if (c.done) return;
  c.rec.wall_ms = double(now_ns() - c.t_spawn) / 1e6;
  std::ifstream st("/proc/" + std::to_string(c.rec.pid) + "/stat");
  std::ostringstream text;
  text << st.rdbuf();  // a read error (the process exited meanwhile: ESRCH) ends the text; it never throws
  const std::string all = text.str();
  auto rp = all.rfind(')');
  if (rp != std::string::npos) {
    std::istringstream in(all.substr(rp + 2));
    std::string f;
    unsigned long long ut = 0, stt = 0;
    for (int i = 3; i <= 15 && (in >> f); ++i) {
      if (i == 14) ut = std::stoull(f);
      if (i == 15) stt = std::stoull(f);
    }
    c.rec.cpu_ms = double(ut + stt) * 1000.0 / double(::sysconf(_SC_CLK_TCK));
  }
  std::ifstream ss("/proc/" + std::to_string(c.rec.pid) + "/status");
  std::string line;
  while (std::getline(ss, line))
    if (line.rfind("VmHWM:", 0) == 0) c.rec.maxrss_kb = std::atol(line.c_str() + 6);
}

std::string child_failure(size_t i, const Child& c, const std::string& wd) {
  std::string what = how(c.rec);
  if (!c.rec.exited && c.rec.signal > 0) {
    // Its fatal-signal report in its log names the allocator call it died in (and has the backtrace).
    const std::string s = fatal_signal_summary_of_file(wd + "/" + c.rec.name + ".log");
    if (s.rfind(describe_signal(c.rec.signal), 0) == 0) what = "exited with " + s;
  }
  if (i == 0) return "world " + what + " (see world.log)";
  return "agent " + robot_name(int(i - 1)) + " " + what + " (see " + c.rec.name + ".log)";
}

}  // namespace mrtb::dds
