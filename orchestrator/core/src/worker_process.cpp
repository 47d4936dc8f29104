#include "mrtb/orchestrator/worker_process.hpp"

#include <signal.h>
#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "mrtb/orchestrator/signals.hpp"
#include "mrtb/sim/tables.hpp"
#include "mrtb/core/fatal_signal.hpp"

namespace mrtb {

namespace {

// Frames on the socket: the request is <u64 length><bytes>; the reply is 'R' (or 'E': the handler
// threw) then <u64 length><bytes>. Anything else the worker writes is its fatal-signal report, read to
// the end of the stream.
constexpr char kReply = 'R', kError = 'E';
constexpr int kSock = 3;  // the worker's socket

bool send_all(int fd, const void* data, size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::send(fd, p, n, MSG_NOSIGNAL);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= size_t(w);
  }
  return true;
}

// false on end of stream or error before `n` bytes.
bool recv_all(int fd, void* data, size_t n) {
  char* p = static_cast<char*>(data);
  while (n > 0) {
    const ssize_t r = ::recv(fd, p, n, 0);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return false;
    p += r;
    n -= size_t(r);
  }
  return true;
}

// One send per frame: <u64 length><bytes>, after an optional kind byte.
bool send_frame(int fd, const std::string& s, char kind = 0) {
  std::string buf;
  buf.reserve(s.size() + 9);
  if (kind) buf += kind;
  const uint64_t n = s.size();
  buf.append(reinterpret_cast<const char*>(&n), sizeof n);
  buf += s;
  return send_all(fd, buf.data(), buf.size());
}

bool recv_frame(int fd, std::string& s) {
  uint64_t n = 0;
  if (!recv_all(fd, &n, sizeof n) || n > (uint64_t(1) << 34)) return false;
  s.resize(size_t(n));
  return recv_all(fd, s.data(), s.size());
}

[[noreturn]] void serve(const WorkerProcess::Handler& handler) {
  std::string req, rep;
  for (;;) {
    if (!recv_frame(kSock, req)) ::_exit(0);  // the campaign closed its end
    char kind = kReply;
    try {
      rep = handler(req);
    } catch (const std::exception& e) {
      kind = kError;
      rep = e.what();
    } catch (...) {
      kind = kError;
      rep = "unknown exception";
    }
    if (!send_frame(kSock, rep, kind)) ::_exit(0);
  }
}

// The fork server's control socket (SOCK_SEQPACKET, fd 3 in the server). Requests: 'S' (spawn a
// worker; the reply is its pid, with its socket attached), 'W' + pid (reap that worker, which has
// ended or is ending; the reply is its wait status).
constexpr char kSpawn = 'S', kWait = 'W';

bool send_with_fd(int sock, const void* data, size_t n, int fd) {
  iovec iov{const_cast<void*>(data), n};
  alignas(cmsghdr) char cbuf[CMSG_SPACE(sizeof(int))] = {};
  msghdr m{};
  m.msg_iov = &iov;
  m.msg_iovlen = 1;
  if (fd >= 0) {
    m.msg_control = cbuf;
    m.msg_controllen = sizeof cbuf;
    cmsghdr* c = CMSG_FIRSTHDR(&m);
    c->cmsg_level = SOL_SOCKET;
    c->cmsg_type = SCM_RIGHTS;
    c->cmsg_len = CMSG_LEN(sizeof(int));
    std::memcpy(CMSG_DATA(c), &fd, sizeof fd);
  }
  for (;;) {
    const ssize_t w = ::sendmsg(sock, &m, MSG_NOSIGNAL);
    if (w < 0 && errno == EINTR) continue;
    return w == ssize_t(n);
  }
}

// One message of exactly `n` bytes, and the descriptor attached to it (-1 if none); false on error or
// end of stream.
bool recv_with_fd(int sock, void* data, size_t n, int* fd) {
  iovec iov{data, n};
  alignas(cmsghdr) char cbuf[CMSG_SPACE(sizeof(int))];
  msghdr m{};
  m.msg_iov = &iov;
  m.msg_iovlen = 1;
  m.msg_control = cbuf;
  m.msg_controllen = sizeof cbuf;
  ssize_t r;
  do {
    r = ::recvmsg(sock, &m, MSG_CMSG_CLOEXEC);
  } while (r < 0 && errno == EINTR);
  if (fd) *fd = -1;
  for (cmsghdr* c = CMSG_FIRSTHDR(&m); r > 0 && c; c = CMSG_NXTHDR(&m, c))
    if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_RIGHTS) {
      int got;
      std::memcpy(&got, CMSG_DATA(c), sizeof got);
      if (fd)
        *fd = got;
      else
        ::close(got);
    }
  return r == ssize_t(n);
}

// The fork server: single-threaded for its whole life, so every fork it makes is safe.
[[noreturn]] void serve_spawns(const WorkerProcess::Handler& handler) {
  for (;;) {
    char msg[1 + sizeof(pid_t)];
    ssize_t n;
    do {
      n = ::recv(kSock, msg, sizeof msg, 0);
    } while (n < 0 && errno == EINTR);
    if (n <= 0) {  // the campaign is done with us: wait for the workers (their sockets are closed)
      while (::waitpid(-1, nullptr, 0) > 0 || errno == EINTR) {}
      ::_exit(0);
    }
    if (msg[0] == kWait && n == ssize_t(sizeof msg)) {
      pid_t pid;
      std::memcpy(&pid, msg + 1, sizeof pid);
      int st = 0;
      while (::waitpid(pid, &st, 0) < 0 && errno == EINTR) {}
      (void)send_with_fd(kSock, &st, sizeof st, -1);
      continue;
    }
    if (msg[0] != kSpawn) continue;
    int sv[2];
    pid_t pid = -1;
    if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) == 0) {
      const pid_t server = ::getpid();
      pid = ::fork();
      if (pid == 0) {
        ::prctl(PR_SET_PDEATHSIG, SIGKILL);
        if (::getppid() != server) ::_exit(0);
        ::dup2(sv[1], kSock);  // in place of the server's control socket
        ::close_range(kSock + 1, ~0U, 0);
        install_fatal_signal_report("mrtb worker");
        set_fatal_signal_report_fd(kSock);
        serve(handler);
      }
      ::close(sv[1]);
      (void)send_with_fd(kSock, &pid, sizeof pid, pid > 0 ? sv[0] : -1);
      ::close(sv[0]);
    } else {
      (void)send_with_fd(kSock, &pid, sizeof pid, -1);
    }
  }
}

}  // namespace

std::string WorkerProcess::Reply::death() const {
  if (signal == 0) return "exited with status " + std::to_string(exit_code);
  const std::string sig = describe_signal(signal);
  const std::string summary = fatal_signal_summary(report);
  return "exited with " + (summary.rfind(sig, 0) == 0 ? summary : sig);
}

void WorkerProcess::start() {
  if (server_ > 0) return;
  int sv[2];
  if (::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, sv) != 0)
    throw std::runtime_error(std::string("worker process: socketpair: ") + std::strerror(errno));
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int e = errno;
    ::close(sv[0]);
    ::close(sv[1]);
    throw std::runtime_error(std::string("worker process: fork: ") + std::strerror(e));
  }
  if (pid == 0) {
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(0);
    ::signal(SIGINT, SIG_IGN);  // the campaign decides; its workers inherit this
    ::signal(SIGTERM, SIG_IGN);
    // Only the control socket (as fd 3) and 0, 1, 2: no journal, nothing else of the campaign's.
    ::dup2(sv[1], kSock);
    ::close_range(kSock + 1, ~0U, 0);
    serve_spawns(handler_);
  }
  ::close(sv[1]);
  ::setpgid(pid, pid);
  register_child(pid);
  server_ = pid;
  ctl_ = sv[0];
}

void WorkerProcess::spawn() {
  start();
  const char msg = kSpawn;
  pid_t pid = -1;
  int fd = -1;
  if (!send_with_fd(ctl_, &msg, 1, -1) || !recv_with_fd(ctl_, &pid, sizeof pid, &fd) || pid <= 0 || fd < 0) {
    if (fd >= 0) ::close(fd);
    throw std::runtime_error("worker process: the fork server could not start a worker");
  }
  pid_ = pid;
  sock_ = fd;
  for (const std::string& r : queued_)
    if (!send_frame(sock_, r)) break;  // it died already: collect() finds out
}

int WorkerProcess::reap(pid_t pid) {
  char msg[1 + sizeof(pid_t)];
  msg[0] = kWait;
  std::memcpy(msg + 1, &pid, sizeof pid);
  int st = -1;
  if (!send_with_fd(ctl_, msg, sizeof msg, -1) || !recv_with_fd(ctl_, &st, sizeof st, nullptr)) st = -1;
  return st;
}

WorkerProcess::Reply WorkerProcess::lost() {
  Reply r;
  // Whatever it wrote before it died (its report), to the end of the stream.
  char buf[4096];
  for (;;) {
    const ssize_t n = ::recv(sock_, buf, sizeof buf, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    if (r.report.size() < (1u << 20)) r.report.append(buf, size_t(n));
  }
  ::close(sock_);
  sock_ = -1;
  const int st = reap(pid_);
  pid_ = -1;
  if (st != -1 && WIFSIGNALED(st)) r.signal = WTERMSIG(st);
  if (st != -1 && WIFEXITED(st)) r.exit_code = WEXITSTATUS(st);
  return r;
}

void WorkerProcess::submit(std::string request) {
  queued_.push_back(std::move(request));
  if (pid_ < 0)
    spawn();  // sends the queue
  else
    (void)send_frame(sock_, queued_.back());  // a dead worker: collect() finds out
}

WorkerProcess::Reply WorkerProcess::collect() {
  if (queued_.empty()) throw std::logic_error("WorkerProcess::collect: nothing submitted");
  if (pid_ < 0) spawn();
  Reply r;
  char kind = 0;
  if (!recv_all(sock_, &kind, 1)) {
    r = lost();
  } else if (kind != kReply && kind != kError) {
    r = lost();
    r.report.insert(r.report.begin(), kind);
  } else if (!recv_frame(sock_, kind == kReply ? r.data : r.error)) {
    r = lost();
  } else {
    r.ok = kind == kReply;
  }
  queued_.pop_front();  // answered (or died on it); the rest go to the next worker
  return r;
}

WorkerProcess::~WorkerProcess() {
  if (pid_ > 0) {
    if (!queued_.empty()) ::kill(pid_, SIGKILL);  // nobody will collect what it is working on
    ::close(sock_);  // the worker sees the end of its requests and exits
    (void)reap(pid_);
  }
  if (server_ > 0) {
    ::close(ctl_);  // the server waits for its workers and exits
    int st = 0;
    while (::waitpid(server_, &st, 0) < 0 && errno == EINTR) {}
    unregister_child(server_);
  }
}

std::string worker_failure(const WorkerProcess::Reply& r, const std::string& dir, const std::string& shown) {
  if (!r.died()) return "worker process failed: " + r.error;
  std::string why = "worker process " + r.death();
  if (!r.report.empty()) {
    std::filesystem::create_directories(dir);
    write_file_atomic((std::filesystem::path(dir) / "crash.log").string(), r.report);
    why += " (see " + shown + "/crash.log)";
  }
  return why;
}

}  // namespace mrtb
