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
#include "mrtb/description/text_forms.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/link/cyclone_xml.hpp"
#include "mrtb/orchestrator/signals.hpp"
#include "mrtb/sim/tables.hpp"
#include "mrtb/testbed/run_files.hpp"
#include "mrtb/world/outcome_io.hpp"

extern char** environ;

namespace mrtb::dds {

namespace fs = std::filesystem;

DdsRunner::~DdsRunner() { end_session(); }

uint64_t DdsRunner::session_id() const { return session_ ? session_->id : 0; }

void DdsRunner::end_session() {
  if (!session_) return;
  session_->quit();
  session_.reset();
}

void DdsRunner::Session::follow_logs(const std::string& wd) {
  logs.resize(cs.size());
  for (size_t i = 0; i < cs.size(); ++i) {
    LogTail& l = logs[i];
    const int fd = ::open((wd + "/" + cs[i].rec.name + ".log").c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
    if (fd < 0) continue;  // not moved yet: keep following the old one
    if (l.fd >= 0) ::close(l.fd);
    struct stat st {};
    l.fd = fd;
    l.mark = ::fstat(fd, &st) == 0 ? (long long)st.st_size : 0;
  }
}

void DdsRunner::Session::keep_logs(const std::string& wd) {
  for (size_t i = 0; i < cs.size() && i < logs.size(); ++i) {
    const LogTail& l = logs[i];
    if (l.fd < 0) continue;
    const std::string path = wd + "/" + cs[i].rec.name + ".log";
    const int out = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (out < 0) continue;  // it has its own log in wd (or wd is gone)
    std::string text =
        "# mrtb: " + cs[i].rec.name + " wrote this after its previous trial, before this one began for it\n";
    char buf[65536];
    for (off_t at = off_t(l.mark);;) {
      const ssize_t n = ::pread(l.fd, buf, sizeof buf, at);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      text.append(buf, size_t(n));
      at += n;
    }
    for (size_t off = 0; off < text.size();) {
      const ssize_t n = ::write(out, text.data() + off, text.size() - off);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      off += size_t(n);
    }
    ::close(out);
  }
}

namespace {

// The environment of a session's processes: ours, with the session's Cyclone configuration and run id
// in place of any we have.
std::vector<std::string> session_env(const std::string& xml_path, const std::string& sid) {
  std::vector<std::string> env;
  for (char** e = environ; e && *e; ++e)
    if (std::strncmp(*e, "CYCLONEDDS_URI=", 15) != 0 && std::strncmp(*e, "MRTB_RUN_ID=", 12) != 0) env.push_back(*e);
  env.push_back("CYCLONEDDS_URI=file://" + xml_path);
  env.push_back("MRTB_RUN_ID=" + sid);
  return env;
}

// A fresh session for its first trial in `wd`: the domain lease, the placement and its files, then the
// world and the agents. `slot` holds the session from the first spawn on, so that a failed spawn
// leaves ~Session to tear down whatever was started; it throws on any failure.
void start_session(std::unique_ptr<DdsRunner::Session>& slot, const DdsRunnerOptions& opt, const RunConfig& cfg,
                   const TrialSpec& spec, const std::string& wd, const std::string& key) {
  const double limit = cfg.testbed.wall_clock_limit_s;
  auto s = std::make_unique<DdsRunner::Session>();
  s->lease.acquire(cfg.testbed.domain_base, 30.0);
  s->id = fresh_run_id();
  s->key = key;
  s->robots = spec.robots;
  s->grace_s = cfg.testbed.teardown_grace_s;
  s->cpu = choose_cpu(realtime_pin(cfg, opt.pin), s->lease.domain);
  const std::string sid = run_id_hex(s->id);
  s->place = Placement(cfg.testbed, spec.robots, s->lease.domain, "mrtb-" + sid, opt.bin_dir);
  const std::string xml_path = wd + "/cyclonedds.xml";  // read once, at participant creation
  s->place.write_xml(wd);
  s->place.check(wd);
  const std::vector<std::string> env = session_env(xml_path, sid);
  int sp[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sp) != 0)
    throw std::runtime_error(std::string("socketpair: ") + std::strerror(errno));
  s->ctl = sp[0];
  const std::string timeout = fmt_s(limit + 10);
  // The session's processes take its settings (robots, clock) from its first trial's description.
  const std::vector<std::string> common{"--trial",  wd + "/" + kTrialDescriptionFile, "--run-id", sid,
                                        "--domain", std::to_string(s->lease.domain)};
  std::vector<std::string> wa = common;
  wa.insert(wa.end(), {"--report-timeout", timeout, "--match-timeout", timeout});
  // The control socket: the world's fd 3 (spawn), or on an ssh host the ssh session's stdin / stdout,
  // which the remote shell moves to two fds (Placement::command).
  if (s->place.over_ssh(0))
    wa.insert(wa.end(),
              {"--session-ctl-fd", std::to_string(kSshCtlInFd), "--session-ctl-out-fd", std::to_string(kSshCtlOutFd)});
  else
    wa.insert(wa.end(), {"--session-ctl-fd", "3"});
  slot = std::move(s);  // from here on, ~Session tears down whatever was started
  DdsRunner::Session& S = *slot;
  try {
    S.cs.push_back(spawn_placed(S.place, 0, "world", "mrtb-world", wa, env, wd, S.cpu, S.lease.fd, sp[1]));
  } catch (...) {
    ::close(sp[1]);
    throw;
  }
  ::close(sp[1]);
  for (int r = 0; r < spec.robots; ++r) {
    const std::string name = agent_process_name(r);
    std::vector<std::string> aa = common;
    aa.insert(aa.end(), {"--robot", std::to_string(r), "--idle-timeout", timeout, "--match-timeout", timeout,
                         "--sample-timeout", fmt_s(std::min(10.0, limit))});
    S.cs.push_back(spawn_placed(S.place, r + 1, name, "mrtb-agent", aa, env, wd, S.cpu, S.lease.fd));
  }
}

// How long the world is given, after an agent exited mid-trial, to notice it (the agent's DDS lease,
// with a margin) and write its record of the trial up to then.
constexpr int64_t kWorldRecordGraceNs = 2 * kLeaseDurationNs + 1000000000;

// After an agent exited mid-trial: whether the world still ends the trial `rid` ("done RID"), with its
// record up to the failure in outcome.yaml, before `until`.
bool await_world_record(DdsRunner::Session& S, const std::string& rid, int64_t until) {
  while (now_ns() < until && !S.cs[0].done) {
    if (!S.pump()) return false;
    for (std::string l; S.take_line(l);)
      if (l == "done " + rid) return true;
    if (reap(S.cs[0], false)) return false;
    wait_any(S.cs, until, S.ctl);
  }
  return false;
}

// Watches the trial `rid` handed to the session: "done RID" from the world ends it (""); any process
// exiting, the socket closing or the wall-clock limit fails it (the failure text). When an agent exited
// and the world then ended the trial, `world_record` is set: outcome.yaml holds what happened up to
// the failure, as after any fault the world notices itself.
std::string watch_trial(DdsRunner::Session& S, const std::string& rid, const std::string& wd, int64_t deadline,
                        double limit, bool& world_record) {
  std::string failure;
  bool ctl_closed = false, agent_exited = false;
  while (failure.empty()) {
    if (!S.pump()) {
      ctl_closed = true;
      failure = "world closed its control socket";
    }
    std::string l;
    bool done = false;
    while (S.take_line(l))
      if (l == "done " + rid) done = true;
    if (done) break;
    for (size_t i = 0; i < S.cs.size() && failure.empty(); ++i) {
      Child& c = S.cs[i];
      if (reap(c, false)) {
        failure = child_failure(i, c, wd);
        agent_exited = i > 0;
      }
    }
    if (!failure.empty()) break;
    if (now_ns() >= deadline) {
      failure = "wall-clock limit " + fmt_s(limit) + " s reached";
      break;
    }
    if (stop_requested()) {
      failure = interrupted_text();
      break;
    }
    wait_any(S.cs, deadline, S.ctl);
  }
  // A world process that died shows as a closed socket first: name the process that exited instead.
  if (ctl_closed) {
    const int64_t until = now_ns() + 200000000;
    while (!reap(S.cs[0], false) && now_ns() < until) wait_any(S.cs, until);
    if (S.cs[0].done) failure = child_failure(0, S.cs[0], wd);
  }
  if (agent_exited) world_record = await_world_record(S, rid, std::min(deadline, now_ns() + kWorldRecordGraceNs));
  return failure;
}

// After a trial in `wd`: the session ends (`end`; `failed`: torn down, and wd gets the logs its reason
// may name) or its processes' logs go on in wd; every process's record goes to `stats` and
// processes.yaml.
void settle_session(std::unique_ptr<DdsRunner::Session>& slot, bool end, bool failed, const std::string& wd,
                    uint64_t run_id, DdsRunStats& stats) {
  DdsRunner::Session* S = slot.get();
  if (end) {
    S->broken = failed;
    S->quit();
    S->keep_logs(wd);  // the failed trial's folder gets the logs its reason may name
  } else {
    S->follow_logs(wd);
  }
  for (auto& c : S->cs) {
    snapshot(c);
    read_transport_stats(wd, c.rec);
    stats.procs.push_back(c.rec);
  }
  write_file_atomic(wd + "/processes.yaml", processes_yaml(S->cs, run_id, S->lease.domain, S->cpu, S->id, S->trials),
                    kScratch);
  if (end) slot.reset();
}

}  // namespace

TrialOutcome DdsRunner::run_in_session(const RunConfig& cfg, const TrialSpec& spec, const std::string& wd,
                                       int64_t t_call) {
  const std::string key = session_key(cfg, spec);
  if (session_ && (session_->key != key || session_->robots != spec.robots)) end_session();
  const double limit = cfg.testbed.wall_clock_limit_s;
  const int64_t deadline = t_call + int64_t(limit * 1e9);
  std::string failure;
  const bool fresh = !session_;
  int64_t t0 = now_ns();
  try {
    if (fresh)
      start_session(session_, opt_, cfg, spec, wd, key);
    else
      session_->place.write_xml(wd);  // the session's, for the record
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
  if (failure.empty() && !S->send_line("trial " + rid + " " + wd)) failure = "world's control socket closed";
  bool world_record = false;
  if (failure.empty()) failure = watch_trial(*S, rid, wd, deadline, limit, world_record);
  TrialOutcome out;
  if (failure.empty() || world_record) {
    try {
      out = outcome_from_yaml(read_text(wd + "/outcome.yaml"));
    } catch (const std::exception& e) {
      failure = std::string("world reported the trial done but its outcome is unreadable: ") + e.what();
    }
  }
  // The session ends after a failed trial (its processes are torn down: SIGTERM / SIGKILL), after an
  // Error outcome and, without testbed.reuse_processes, after every trial (orderly: QUIT / FIN).
  const bool end = !failure.empty() || out.status == TrialStatus::Error || !cfg.testbed.reuse_processes;
  if (S) settle_session(session_, end, !failure.empty(), wd, run_id, stats_);
  if (!failure.empty() && world_record && !out.truth) world_record = false;  // its record was unreadable
  if (!failure.empty() && world_record) {
    // The world's record up to the failure, with the orchestrator's reason (the process that exited)
    // first and the world's after it.
    const std::string seen = out.error.empty() ? "" : " (the world: " + out.error + ")";
    out.status = TrialStatus::Error;
    out.error = failure + seen;
  } else if (!failure.empty()) {
    out = failed_outcome(spec, failure);
  }
  const int64_t t_ret = now_ns();
  read_timing(wd, t_call, fresh ? t0 : 0, t_ret, stats_);
  return out;
}

}  // namespace mrtb::dds
