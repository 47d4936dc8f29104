#include "mrtb/dds/runner.hpp"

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
#include <charconv>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include "mrtb/dds/common.hpp"
#include "mrtb/dds/launcher.hpp"
#include "mrtb/dds/outcome_io.hpp"
#include "mrtb/dds/trial_files.hpp"
#include "mrtb/sim/tables.hpp"
#include "mrtb/world/errors.hpp"

extern char** environ;

namespace mrtb::dds {

namespace fs = std::filesystem;

namespace {

// ---------------- children registry for SIGINT / SIGTERM ----------------
constexpr int kMaxChildren = 512;
std::atomic<pid_t> g_children[kMaxChildren];
std::atomic<int> g_active_runs{0};
std::mutex g_sig_mu;
struct sigaction g_old_int, g_old_term;

void on_signal(int sig) {
  for (auto& c : g_children) {
    pid_t p = c.load();
    if (p > 0) ::kill(-p, SIGKILL);
  }
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

void register_child(pid_t p) {
  for (auto& c : g_children) {
    pid_t z = 0;
    if (c.compare_exchange_strong(z, p)) return;
  }
}
void unregister_child(pid_t p) {
  for (auto& c : g_children) {
    pid_t x = p;
    if (c.compare_exchange_strong(x, 0)) return;
  }
}

struct SignalGuard {
  SignalGuard() {
    std::lock_guard<std::mutex> l(g_sig_mu);
    if (g_active_runs++ == 0) {
      struct sigaction sa {};
      sa.sa_handler = on_signal;
      sigemptyset(&sa.sa_mask);
      sigaction(SIGINT, &sa, &g_old_int);
      sigaction(SIGTERM, &sa, &g_old_term);
    }
  }
  ~SignalGuard() {
    std::lock_guard<std::mutex> l(g_sig_mu);
    if (--g_active_runs == 0) {
      sigaction(SIGINT, &g_old_int, nullptr);
      sigaction(SIGTERM, &g_old_term, nullptr);
    }
  }
};

int64_t now_ns() { return mono_ns(); }

// ---------------- domain ids ----------------
// One lock file per domain id, flock'ed for the run (children inherit the descriptor, so a straggler
// keeps its domain reserved). Ids avoid Linux's ephemeral port range (102-214, machine note pitfall 8).
struct DomainLease {
  int fd = -1;
  int domain = -1;
  DomainLease() = default;
  DomainLease(const DomainLease&) = delete;
  ~DomainLease() {
    if (fd >= 0) ::close(fd);
  }
  void acquire(int base, double timeout_s) {
    std::vector<int> cand;
    for (int d = base; d < base + 100 && d <= 232; ++d)
      if (d <= 101 || d >= 215) cand.push_back(d);
    if (cand.empty()) throw InputError("testbed.domain_base: no usable DDS domain id in [" + std::to_string(base) + ", " + std::to_string(base + 100) + ")");
    const char* dir = "/tmp/mrtb-domains";
    ::mkdir(dir, 01777);
    ::chmod(dir, 01777);
    static std::atomic<unsigned> counter{0};
    const unsigned start = unsigned(::getpid()) * 7u + counter++;
    const int64_t deadline = now_ns() + int64_t(timeout_s * 1e9);
    for (;;) {
      for (size_t k = 0; k < cand.size(); ++k) {
        int d = cand[(start + k) % cand.size()];
        std::string path = std::string(dir) + "/" + std::to_string(d) + ".lock";
        int f = ::open(path.c_str(), O_RDWR | O_CREAT, 0666);  // deliberately inherited by the run's children
        if (f < 0) continue;
        if (::flock(f, LOCK_EX | LOCK_NB) == 0) {
          fd = f;
          domain = d;
          return;
        }
        ::close(f);
      }
      if (now_ns() > deadline) throw std::runtime_error("no free DDS domain id (all of /tmp/mrtb-domains locked)");
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
};

uint64_t fresh_run_id() {
  std::random_device rd;
  uint64_t v = (uint64_t(rd()) << 32) ^ rd() ^ uint64_t(now_ns()) ^ (uint64_t(::getpid()) << 16);
  return v ? v : 1;
}

std::string self_dir() {
  std::error_code ec;
  fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : p.parent_path().string();
}

// ---------------- processes ----------------
struct Child {
  ProcessRecord rec;
  int pidfd = -1;
  bool done = false;
  int64_t t_spawn = 0, t_exit = 0;
};

Child spawn(const std::string& name, const std::string& exe, const std::vector<std::string>& args,
            const std::vector<std::string>& env, const std::string& log_path, int cpu, int ctl_fd = -1) {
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
  pid_t pid = ::fork();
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
    int nul = ::open("/dev/null", O_RDONLY);
    if (nul >= 0) ::dup2(nul, 0);
    ::dup2(logfd, 1);
    ::dup2(logfd, 2);
    if (ctl_fd >= 0) {  // the session's control socket becomes fd 3
      if (ctl_fd == 3) ::fcntl(3, F_SETFD, 0);
      else ::dup2(ctl_fd, 3);
    }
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

// Process k of a Placement (0 = world, r + 1 = agent r) on its host (testbed.hosts; local by default).
Child spawn_placed(const Placement& pl, int k, const std::string& name, const std::string& exe_name,
                   const std::vector<std::string>& args, const std::vector<std::string>& env, const std::string& wd,
                   int cpu, int ctl_fd = -1) {
  const LaunchCmd lc = pl.command(k, exe_name, args, env, wd, cpu);
  Child c = spawn(name, lc.exe, lc.args, lc.env, wd + "/" + name + ".log", lc.cpu, ctl_fd);
  note_remote(c.rec.pid, lc);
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
  c.rec.cpu_ms = double(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) * 1e3 + double(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) / 1e3;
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

std::string how(const ProcessRecord& r) {
  if (r.exited) return "exited with status " + std::to_string(r.exit_code);
  return "exited with signal " + std::to_string(r.signal);
}

// Waits (poll on pidfds) until a child changes state or `deadline_ns`.
void wait_any(std::vector<Child>& cs, int64_t deadline_ns, int extra_fd = -1) {
  std::vector<pollfd> fds;
  if (extra_fd >= 0) fds.push_back(pollfd{extra_fd, POLLIN, 0});
  bool no_pidfd = false;
  for (auto& c : cs)
    if (!c.done) {
      if (c.pidfd >= 0) fds.push_back(pollfd{c.pidfd, POLLIN, 0});
      else no_pidfd = true;
    }
  int64_t left = deadline_ns - now_ns();
  if (left <= 0) return;
  int ms = int(std::min<int64_t>(left / 1000000 + 1, no_pidfd ? 2 : 1000));
  if (fds.empty()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(std::min(ms, 2)));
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

std::string processes_yaml(const std::vector<Child>& cs, uint64_t run_id, int domain, int cpu,
                           uint64_t session_id = 0, long session_trial = 0) {
  std::ostringstream o;
  o << "run_id: \"" << run_id_hex(run_id) << "\"\n";
  if (session_id)
    o << "session_id: \"" << run_id_hex(session_id) << "\"   # the processes' --run-id\n"
      << "session_trial: " << session_trial << "   # 1 = the processes were spawned for this trial\n";
  o << "domain_id: " << domain << "\n"
    << "cpu: " << cpu << "\n"
    << "processes:\n";
  for (auto& c : cs) {
    const auto& r = c.rec;
    o << "  - name: " << r.name << "\n"
      << "    pid: " << r.pid << "\n";
    if (r.alive) o << "    state: alive   # kept for the session's next trial; cpu / rss / wall so far\n";
    else if (r.exited) o << "    exit_status: " << r.exit_code << "\n";
    else o << "    signal: " << r.signal << " (" << strsignal(r.signal) << ")\n";
    o << "    terminated_by_orchestrator: " << (r.terminated_by_us ? "true" : "false") << "\n"
      << "    peak_rss_kb: " << r.maxrss_kb << "\n";
    char b[64];
    std::snprintf(b, sizeof b, "%.3f", r.wall_ms);
    o << "    wall_ms: " << b << "\n";
    std::snprintf(b, sizeof b, "%.3f", r.cpu_ms);
    o << "    cpu_ms: " << b << "\n";
    if (r.rexmit_bytes >= 0) {
      std::snprintf(b, sizeof b, "%.3f", r.rexmit_ms);
      o << "    rexmit_bytes: " << r.rexmit_bytes << "   # Cyclone: bytes its writers retransmitted in this trial\n"
        << "    rexmit_ms: " << b << "\n";
    }
  }
  return o.str();
}

std::string read_text(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  if (!f) throw std::runtime_error("cannot read " + p);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

TrialOutcome failed_outcome(const TrialSpec& spec, const std::string& why) {
  TrialOutcome o;
  o.status = TrialStatus::Error;
  o.error = why;
  o.truth = WorldTruth(Grid{spec.grid_side}, spec.scenario.targets, spec.starts);
  o.bus = BusCounters(spec.robots);
  o.shell.assign(size_t(spec.robots), ShellCounters{});
  try {
    o.algorithm = make_allocator(spec.allocator)->name();
  } catch (...) {
  }
  return o;
}

// Fills the timing figures of `st` from the world's timing.yaml (monotonic stamps): spawn and discovery
// when the trial started processes (t_spawn != 0), mission, post (= teardown: mission end to run()
// returning), pre (run() call to time 0) and total (run() call to return).
void read_timing(const std::string& wd, int64_t t_call, int64_t t_spawn, int64_t t_ret, DdsRunStats& st) {
  st.total_ms = double(t_ret - t_call) / 1e6;
  try {
    if (!fs::exists(wd + "/timing.yaml")) return;
    YAML::Node t = YAML::LoadFile(wd + "/timing.yaml");
    const int64_t ready = t["t_ready_ns"].as<int64_t>(), end = t["t_end_ns"].as<int64_t>();
    if (t_spawn) {
      int64_t last_pp = t["t_participant_ns"].as<int64_t>();
      for (auto v : t["agent_t_participant_ns"]) last_pp = std::max(last_pp, v.as<int64_t>());
      st.spawn_ms = double(last_pp - t_spawn) / 1e6;
      st.discovery_ms = double(ready - last_pp) / 1e6;
    }
    st.mission_ms = double(end - ready) / 1e6;
    st.teardown_ms = st.post_ms = double(t_ret - end) / 1e6;
    st.pre_ms = double(ready - t_call) / 1e6;
    st.events = t["events"].as<long>();
    st.event_rtt_us_p50 = t["event_rtt_us_p50"].as<double>();
  } catch (const std::exception&) {
    // timing is informational; an unreadable file leaves the figures at zero
  }
}

// Seconds as the shortest text that reads back to the same double ("2", "0.5", "1234567").
std::string fmt_s(double v) {
  char b[64];
  auto r = std::to_chars(b, b + sizeof b, v);
  return std::string(b, r.ptr);
}

// Why a child's exit fails the trial: "world exited with ..." / "agent 01 killed by signal 6 ...".
std::string child_failure(size_t i, const Child& c) {
  if (i == 0) return "world " + how(c.rec) + " (see world.log)";
  return "agent " + robot_name(int(i - 1)) + " " + how(c.rec) + " (see " + c.rec.name + ".log)";
}

int choose_cpu(const std::string& pin, int domain) {
  if (pin == "off") return -1;
  cpu_set_t set;
  CPU_ZERO(&set);
  if (::sched_getaffinity(0, sizeof set, &set) != 0) return -1;
  std::vector<int> cpus;
  for (int i = 0; i < CPU_SETSIZE; ++i)
    if (CPU_ISSET(i, &set)) cpus.push_back(i);
  if (cpus.empty()) return -1;
  if (pin == "auto" || pin.empty()) return cpus[size_t(domain) % cpus.size()];
  try {
    return std::stoi(pin);
  } catch (...) {
    throw InputError("MRTB_DDS_PIN: must be auto, off or a CPU number (got '" + pin + "')");
  }
}

}  // namespace

DdsRunner::DdsRunner(DdsRunnerOptions o) : opt_(std::move(o)) {
  if (opt_.bin_dir.empty()) {
    const char* b = std::getenv("MRTB_BIN_DIR");
    opt_.bin_dir = b && *b ? b : self_dir();
  }
  if (opt_.pin.empty()) {
    const char* p = std::getenv("MRTB_DDS_PIN");
    opt_.pin = p && *p ? p : "auto";
  }
}

TrialOutcome DdsRunner::run(const RunConfig& cfg, const TrialSpec& spec, const std::string& work_dir) {
  const int64_t t_call = now_ns();
  if (cfg.testbed.clock != "virtual")
    throw InputError(cfg.source_file + ": key 'testbed.clock': '" + cfg.testbed.clock +
                     "' is not implemented yet for the DDS transport (only 'virtual')");
  const std::string world_exe = opt_.bin_dir + "/mrtb-world", agent_exe = opt_.bin_dir + "/mrtb-agent";
  for (auto& e : {world_exe, agent_exe})
    if (::access(e.c_str(), X_OK) != 0) throw std::runtime_error("DDS transport: " + e + " not found (build mrtb-world and mrtb-agent)");
  stats_ = DdsRunStats{};
  fs::create_directories(work_dir);
  const std::string wd = fs::absolute(work_dir).lexically_normal().string();
  write_trial_files(cfg, spec, wd);
  fs::remove(wd + "/outcome.yaml");
  fs::remove(wd + "/timing.yaml");
  if (cfg.testbed.reuse_processes) return run_in_session(cfg, spec, wd, t_call);
  end_session();
  return run_single(cfg, spec, wd, t_call);
}

TrialOutcome DdsRunner::run_single(const RunConfig& cfg, const TrialSpec& spec, const std::string& wd, int64_t t_call) {
  const std::string world_exe = opt_.bin_dir + "/mrtb-world", agent_exe = opt_.bin_dir + "/mrtb-agent";
  SignalGuard sig;
  DomainLease lease;
  lease.acquire(cfg.testbed.domain_base, 30.0);
  const uint64_t run_id = fresh_run_id();
  const std::string rid = run_id_hex(run_id);
  const int cpu = choose_cpu(opt_.pin, lease.domain);
  stats_.run_id = stats_.session_id = run_id;
  stats_.session_trial = 1;
  stats_.domain = lease.domain;
  stats_.cpu = cpu;
  const std::string xml_path = wd + "/cyclonedds.xml";
  const Placement place(cfg.testbed, spec.robots, lease.domain, "mrtb-" + rid, opt_.bin_dir);
  place.write_xml(wd);
  place.check(wd);

  std::vector<std::string> env;
  for (char** e = environ; e && *e; ++e)
    if (std::strncmp(*e, "CYCLONEDDS_URI=", 15) != 0 && std::strncmp(*e, "MRTB_RUN_ID=", 12) != 0) env.push_back(*e);
  env.push_back("CYCLONEDDS_URI=file://" + xml_path);
  env.push_back("MRTB_RUN_ID=" + rid);

  const double limit = cfg.testbed.wall_clock_limit_s;
  const std::string timeout = fmt_s(limit + 10);
  const std::vector<std::string> common{"--config", wd + "/config.yaml", "--trial", wd + "/trial.yaml",
                                        "--run-id", rid, "--domain", std::to_string(lease.domain)};
  std::vector<Child> cs;
  std::string failure;
  const int64_t t0 = now_ns();
  const int64_t deadline = t0 + int64_t(limit * 1e9);
  try {
    std::vector<std::string> wa = common;
    wa.insert(wa.end(), {"--log", wd + "/world.log", "--outcome", wd + "/outcome.yaml", "--timing", wd + "/timing.yaml",
                         "--report-timeout", timeout, "--match-timeout", timeout});
    cs.push_back(spawn_placed(place, 0, "world", "mrtb-world", wa, env, wd, cpu));
    for (int r = 0; r < spec.robots; ++r) {
      const std::string name = agent_process_name(r);
      std::vector<std::string> aa = common;
      aa.insert(aa.end(), {"--robot", std::to_string(r), "--log", wd + "/" + name + ".log", "--idle-timeout", timeout,
                           "--match-timeout", timeout, "--sample-timeout", fmt_s(std::min(10.0, limit))});
      if (r == opt_.crash_agent) aa.insert(aa.end(), {"--crash-at-event", std::to_string(opt_.crash_at_event)});
      if (r == opt_.hang_agent) aa.insert(aa.end(), {"--hang-at-event", std::to_string(opt_.hang_at_event)});
      cs.push_back(spawn_placed(place, r + 1, name, "mrtb-agent", aa, env, wd, cpu));
    }
    // Watch: the world exiting 0 (outcome written) ends the run; anything else failing fails it.
    int64_t world_ok_at = 0, agent_gone_at = 0;
    for (;;) {
      for (auto& c : cs) reap(c, false);
      const Child& w = cs[0];
      if (w.done && !world_ok_at) {
        if (w.rec.exited && w.rec.exit_code == 0) world_ok_at = now_ns();
        else {
          failure = child_failure(0, w);
          break;
        }
      }
      bool agents_done = true;
      for (size_t i = 1; i < cs.size(); ++i) {
        const Child& a = cs[i];
        if (!a.done) {
          agents_done = false;
          continue;
        }
        if (world_ok_at) continue;
        if (!(a.rec.exited && a.rec.exit_code == 0)) {
          failure = child_failure(i, a);
          break;
        }
        if (!agent_gone_at) agent_gone_at = now_ns();
      }
      if (!failure.empty()) break;
      const int64_t t = now_ns();
      if (world_ok_at && (agents_done || t - world_ok_at > int64_t(cfg.testbed.teardown_grace_s * 1e9))) break;
      if (!world_ok_at && agent_gone_at && t - agent_gone_at > int64_t(std::max(1.0, cfg.testbed.teardown_grace_s) * 1e9)) {
        failure = "an agent exited before the world finished";
        break;
      }
      if (t >= deadline) {
        failure = "wall-clock limit " + fmt_s(limit) + " s reached";
        break;
      }
      int64_t until = deadline;
      if (world_ok_at) until = std::min(until, world_ok_at + int64_t(cfg.testbed.teardown_grace_s * 1e9));
      if (agent_gone_at) until = std::min(until, agent_gone_at + int64_t(std::max(1.0, cfg.testbed.teardown_grace_s) * 1e9));
      wait_any(cs, until);
    }
  } catch (const std::exception& e) {
    failure = std::string("launch failed: ") + e.what();
  }
  teardown(cs, cfg.testbed.teardown_grace_s);
  const int64_t t_reaped = now_ns();
  for (auto& c : cs) {
    read_transport_stats(wd, c.rec);
    stats_.procs.push_back(c.rec);
  }
  write_file_atomic(wd + "/processes.yaml", processes_yaml(cs, run_id, lease.domain, cpu));

  TrialOutcome out;
  if (failure.empty()) {
    try {
      out = outcome_from_yaml(read_text(wd + "/outcome.yaml"));
    } catch (const std::exception& e) {
      failure = std::string("world exited 0 but its outcome is unreadable: ") + e.what();
    }
  }
  if (!failure.empty()) out = failed_outcome(spec, failure);

  read_timing(wd, t_call, t0, t_reaped, stats_);
  return out;
}

// ---------------- sessions: one set of processes for consecutive compatible trials ----------------

namespace {

// CPU time (ms) and peak RSS (kB) of a live process so far, from /proc.
void snapshot(Child& c) {
  c.rec.alive = !c.done;
  if (c.done) return;
  c.rec.wall_ms = double(now_ns() - c.t_spawn) / 1e6;
  std::ifstream st("/proc/" + std::to_string(c.rec.pid) + "/stat");
  std::string all((std::istreambuf_iterator<char>(st)), std::istreambuf_iterator<char>());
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

}  // namespace

struct DdsRunner::Session {
  SignalGuard sig;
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

  ~Session() { kill_all(); }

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
  // Orderly end: the world sends QUIT to the agents and exits; SIGTERM / SIGKILL whatever is left.
  void quit() {
    if (ctl >= 0 && !broken) {
      send_line("quit");
      const int64_t deadline = now_ns() + int64_t(std::min(grace_s, 1.0) * 1e9);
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

DdsRunner::~DdsRunner() { end_session(); }

uint64_t DdsRunner::session_id() const { return session_ ? session_->id : 0; }

void DdsRunner::end_session() {
  if (!session_) return;
  session_->quit();
  session_.reset();
}

TrialOutcome DdsRunner::run_in_session(const RunConfig& cfg, const TrialSpec& spec, const std::string& wd, int64_t t_call) {
  const std::string world_exe = opt_.bin_dir + "/mrtb-world", agent_exe = opt_.bin_dir + "/mrtb-agent";
  const std::string key = session_key(cfg, spec);
  if (session_ && (session_->key != key || session_->robots != spec.robots)) end_session();
  const double limit = cfg.testbed.wall_clock_limit_s;
  const int64_t deadline = t_call + int64_t(limit * 1e9);
  std::string failure;
  const bool fresh = !session_;
  int64_t t0 = now_ns();
  try {
    if (fresh) {
      auto s = std::make_unique<Session>();
      s->lease.acquire(cfg.testbed.domain_base, 30.0);
      s->id = fresh_run_id();
      s->key = key;
      s->robots = spec.robots;
      s->grace_s = cfg.testbed.teardown_grace_s;
      s->cpu = choose_cpu(opt_.pin, s->lease.domain);
      const std::string sid = run_id_hex(s->id);
      s->place = Placement(cfg.testbed, spec.robots, s->lease.domain, "mrtb-" + sid, opt_.bin_dir);
      const std::string xml_path = wd + "/cyclonedds.xml";  // read once, at participant creation
      s->place.write_xml(wd);
      s->place.check(wd);
      std::vector<std::string> env;
      for (char** e = environ; e && *e; ++e)
        if (std::strncmp(*e, "CYCLONEDDS_URI=", 15) != 0 && std::strncmp(*e, "MRTB_RUN_ID=", 12) != 0) env.push_back(*e);
      env.push_back("CYCLONEDDS_URI=file://" + xml_path);
      env.push_back("MRTB_RUN_ID=" + sid);
      int sp[2];
      if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sp) != 0)
        throw std::runtime_error(std::string("socketpair: ") + std::strerror(errno));
      s->ctl = sp[0];
      const std::string timeout = fmt_s(limit + 10);
      const std::vector<std::string> common{"--config", wd + "/config.yaml", "--run-id", sid, "--domain",
                                            std::to_string(s->lease.domain)};
      std::vector<std::string> wa = common;
      wa.insert(wa.end(), {"--log", wd + "/world.log", "--session-ctl-fd", "3", "--report-timeout", timeout,
                           "--match-timeout", timeout});
      session_ = std::move(s);  // from here on, ~Session tears down whatever was started
      try {
        session_->cs.push_back(spawn_placed(session_->place, 0, "world", "mrtb-world", wa, env, wd, session_->cpu, sp[1]));
      } catch (...) {
        ::close(sp[1]);
        throw;
      }
      ::close(sp[1]);
      for (int r = 0; r < spec.robots; ++r) {
        const std::string name = agent_process_name(r);
        std::vector<std::string> aa = common;
        aa.insert(aa.end(), {"--session", "--robot", std::to_string(r), "--log", wd + "/" + name + ".log",
                             "--match-timeout", timeout, "--sample-timeout", fmt_s(std::min(10.0, limit))});
        session_->cs.push_back(spawn_placed(session_->place, r + 1, name, "mrtb-agent", aa, env, wd, session_->cpu));
      }
    } else {
      session_->place.write_xml(wd);  // the session's, for the record
    }
  } catch (const std::exception& e) {
    failure = std::string("launch failed: ") + e.what();
  }
  Session* S = session_.get();
  const uint64_t run_id = fresh_run_id();
  const std::string rid = run_id_hex(run_id);
  stats_.run_id = run_id;
  if (S) {
    stats_.session_id = S->id;
    stats_.domain = S->lease.domain;
    stats_.cpu = S->cpu;
    stats_.session_trial = ++S->trials;
    stats_.reused = !fresh;
  }
  if (failure.empty()) {
    char line[128];
    std::snprintf(line, sizeof line, "trial %s %d %ld %d %ld ", rid.c_str(), opt_.crash_agent, opt_.crash_at_event,
                  opt_.hang_agent, opt_.hang_at_event);
    if (!S->send_line(line + wd)) failure = "world's control socket closed";
  }
  // Watch: "done RID" from the world ends the trial; any process exiting, the socket closing or the
  // wall-clock limit fails it (and ends the session).
  bool ctl_closed = false;
  while (failure.empty()) {
    if (!S->pump()) {
      ctl_closed = true;
      failure = "world closed its control socket";
    }
    std::string l;
    bool done = false;
    while (S->take_line(l))
      if (l == "done " + rid) done = true;
    if (done) break;
    for (size_t i = 0; i < S->cs.size() && failure.empty(); ++i) {
      Child& c = S->cs[i];
      if (reap(c, false)) failure = child_failure(i, c);
    }
    if (!failure.empty()) break;
    if (now_ns() >= deadline) {
      failure = "wall-clock limit " + fmt_s(limit) + " s reached";
      break;
    }
    wait_any(S->cs, deadline, S->ctl);
  }
  // A world process that died shows as a closed socket first: name the process that exited instead.
  if (S && ctl_closed) {
    const int64_t until = now_ns() + 200000000;
    while (!reap(S->cs[0], false) && now_ns() < until) wait_any(S->cs, until);
    if (S->cs[0].done) failure = child_failure(0, S->cs[0]);
  }
  TrialOutcome out;
  if (failure.empty()) {
    try {
      out = outcome_from_yaml(read_text(wd + "/outcome.yaml"));
    } catch (const std::exception& e) {
      failure = std::string("world reported the trial done but its outcome is unreadable: ") + e.what();
    }
  }
  const bool end = !failure.empty() || out.status == TrialStatus::Error;
  if (S) {
    if (end) {
      S->broken = !failure.empty();
      S->quit();  // a failed trial: teardown (SIGTERM / SIGKILL); an Error outcome: orderly
    }
    for (auto& c : S->cs) {
      snapshot(c);
      read_transport_stats(wd, c.rec);
      stats_.procs.push_back(c.rec);
    }
    write_file_atomic(wd + "/processes.yaml", processes_yaml(S->cs, run_id, S->lease.domain, S->cpu, S->id, S->trials));
    if (end) session_.reset();
  }
  if (!failure.empty()) out = failed_outcome(spec, failure);
  const int64_t t_ret = now_ns();
  read_timing(wd, t_call, fresh ? t0 : 0, t_ret, stats_);
  return out;
}

void register_dds_runner() {
  register_runner("dds", [] { return std::make_unique<DdsRunner>(); });
}

std::vector<std::string> find_testbed_processes(const std::string& run_id_hex) {
  std::vector<std::string> out;
  std::error_code ec;
  for (auto& d : fs::directory_iterator("/proc", ec)) {
    const std::string pid = d.path().filename().string();
    if (pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos) continue;
    std::error_code e2;
    fs::path exe = fs::read_symlink(d.path() / "exe", e2);
    std::string name = e2 ? std::string() : exe.filename().string();
    std::string args;
    {
      std::ifstream f(d.path() / "cmdline", std::ios::binary);
      std::string a;
      while (std::getline(f, a, '\0')) args += (args.empty() ? "" : " ") + a;
    }
    if (name.empty()) {  // not ours to read, or a zombie: fall back to argv[0]
      name = fs::path(args.substr(0, args.find(' '))).filename().string();
    }
    if (name != "mrtb-world" && name != "mrtb-agent") continue;
    if (!run_id_hex.empty() && args.find(run_id_hex) == std::string::npos) continue;
    out.push_back(pid + " " + name + " " + args);
  }
  return out;
}

}  // namespace mrtb::dds
