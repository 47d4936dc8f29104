// The orchestrator's side of mrtb-zygote (mrtb/testbed/zygote.hpp; the zygote: zygote_main.cpp).
#include "mrtb/testbed/zygote.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <thread>

#include "internal.hpp"
#include "mrtb/core/errors.hpp"
#include "mrtb/zygote/proto.hpp"

extern char** environ;

namespace mrtb::dds {

namespace zp = zygote_proto;

namespace {

// The zygote is started by a thread of its own that lives as long as the process: PDEATHSIG (the
// zygote's, and with CLONE_PARENT its children's) fires when the *thread* that forked goes, so it must
// not be a runner's or a campaign worker's thread.
struct State {
  std::mutex mu;  // one request at a time; guards everything below
  std::string bin_dir;
  int sock = -1;
  pid_t pid = -1;
  bool failed = false;  // for the rest of the process: fork+exec
  // the keeper thread's mailbox
  std::mutex kmu;
  std::condition_variable kcv;
  bool keeper = false, want = false, answered = false;
  std::string kexe;
  int ksock = -1;
  pid_t kpid = -1;
  std::string kerr;
};

State& st() {
  static State* s = new State;  // never destroyed: the keeper thread waits on it until exit
  return *s;
}

void keeper_loop(State* s) {
  std::unique_lock<std::mutex> l(s->kmu);
  for (;;) {
    s->kcv.wait(l, [s] { return s->want; });
    s->want = false;
    s->ksock = -1;
    s->kpid = -1;
    s->kerr.clear();
    int sv[2];
    if (::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, sv) != 0) {
      s->kerr = std::string("socketpair: ") + std::strerror(errno);
    } else {
      const std::string parent = std::to_string(::getpid());
      const std::string pad(8192, ' ');  // room for the children's command lines (zygote_main.cpp)
      std::vector<char*> argv{s->kexe.data(), const_cast<char*>("--parent"), const_cast<char*>(parent.c_str()),
                              const_cast<char*>(pad.c_str()), nullptr};
      const pid_t me = ::getpid();
      const pid_t pid = ::fork();
      if (pid == 0) {
        ::setpgid(0, 0);
        ::prctl(PR_SET_PDEATHSIG, SIGKILL);
        if (::getppid() != me) ::_exit(127);
        int nul = ::open("/dev/null", O_RDWR);
        if (nul >= 0) {
          ::dup2(nul, 0);
          ::dup2(nul, 1);
        }
        if (sv[1] == 3)
          ::fcntl(3, F_SETFD, 0);
        else
          ::dup2(sv[1], 3);
        ::close_range(4, ~0U, 0);  // nothing of the orchestrator's (e.g. a run's domain lease) stays with it
        sigset_t none;
        sigemptyset(&none);
        ::sigprocmask(SIG_SETMASK, &none, nullptr);
        ::execve(argv[0], argv.data(), environ);
        ::_exit(127);
      }
      ::close(sv[1]);
      if (pid < 0) {
        s->kerr = std::string("fork: ") + std::strerror(errno);
        ::close(sv[0]);
      } else {
        ::setpgid(pid, pid);
        s->kpid = pid;
        s->ksock = sv[0];
      }
    }
    s->answered = true;
    s->kcv.notify_all();
  }
}

// Kills and reaps a zygote that failed; later spawns fork+exec. Holding s.mu.
void give_up(State& s, const std::string& why) {
  if (!s.failed)
    std::fprintf(stderr, "mrtb: warning: process zygote: %s; starting processes with fork+exec instead\n",
                 why.c_str());
  s.failed = true;
  if (s.sock >= 0) ::close(s.sock);
  s.sock = -1;
  if (s.pid > 0) {
    ::kill(s.pid, SIGKILL);
    int stt = 0;
    while (::waitpid(s.pid, &stt, 0) < 0 && errno == EINTR) {}
  }
  s.pid = -1;
}

// Receives one message (timeout_ms); -1 on error / EOF / timeout.
ssize_t recv_timed(int fd, void* buf, size_t n, int timeout_ms) {
  const int64_t deadline = now_ns() + int64_t(timeout_ms) * 1000000;
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    const int64_t left = (deadline - now_ns()) / 1000000;
    if (left < 0) return -1;
    const int r = ::poll(&p, 1, int(left) + 1);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return -1;
    const ssize_t k = ::recv(fd, buf, n, MSG_DONTWAIT);
    if (k < 0 && (errno == EINTR || errno == EAGAIN)) continue;
    return k > 0 ? k : -1;
  }
}

// Starts the zygote for `bin_dir` (holding s.mu); false: failed (s.failed set).
bool start(State& s, const std::string& bin_dir) {
  const std::string exe = bin_dir + "/mrtb-zygote";
  if (::access(exe.c_str(), X_OK) != 0) {
    give_up(s, exe + " not found");
    return false;
  }
  {
    std::unique_lock<std::mutex> l(s.kmu);
    if (!s.keeper) {
      std::thread(keeper_loop, &s).detach();
      s.keeper = true;
    }
    s.kexe = exe;
    s.want = true;
    s.answered = false;
    s.kcv.notify_all();
    s.kcv.wait(l, [&s] { return s.answered; });
    s.sock = s.ksock;
    s.pid = s.kpid;
    if (s.pid < 0) {
      const std::string e = s.kerr;
      l.unlock();
      give_up(s, "cannot start " + exe + ": " + e);
      return false;
    }
  }
  s.bin_dir = bin_dir;
  char hello[256];
  const ssize_t n = recv_timed(s.sock, hello, sizeof hello - 1, 20000);
  if (n <= 0) {
    give_up(s, exe + " did not start");
    return false;
  }
  hello[n] = 0;
  if (std::strcmp(hello, "ok") != 0) {
    give_up(s, exe + ": " + hello);
    return false;
  }
  return true;
}

// The descriptors a fork+exec'd child would inherit: every one without FD_CLOEXEC (0-2 are replaced).
std::vector<int> inheritable_fds() {
  std::vector<int> out;
  DIR* d = ::opendir("/proc/self/fd");
  if (!d) return out;
  const int dfd = ::dirfd(d);
  while (dirent* e = ::readdir(d)) {
    if (e->d_name[0] < '0' || e->d_name[0] > '9') continue;
    const int f = std::atoi(e->d_name);
    if (f <= 2 || f == dfd) continue;
    const int fl = ::fcntl(f, F_GETFD);
    if (fl >= 0 && !(fl & FD_CLOEXEC)) out.push_back(f);
  }
  ::closedir(d);
  return out;
}

}  // namespace

bool zygote_enabled() {
  const char* e = std::getenv("MRTB_ZYGOTE");
  const std::string v = e ? e : "";
  if (v.empty() || v == "on" || v == "1") return true;
  if (v == "off" || v == "0") return false;
  throw InputError("MRTB_ZYGOTE: must be on or off (got '" + v + "')");
}

pid_t zygote_pid() {
  State& s = st();
  std::lock_guard<std::mutex> l(s.mu);
  return s.pid;
}

bool zygote_failed() {
  State& s = st();
  std::lock_guard<std::mutex> l(s.mu);
  return s.failed;
}

pid_t zygote_spawn(const std::vector<std::string>& argv, const std::vector<std::string>& env, int log_fd, int ctl_fd,
                   int cpu, int keep_fd) {
  if (argv.empty() || !zygote_enabled()) return -1;
  const std::string& exe = argv[0];
  const auto slash = exe.rfind('/');
  if (slash == std::string::npos) return -1;
  const std::string dir = exe.substr(0, slash), name = exe.substr(slash + 1);
  zp::ZygoteRequest rq;
  if (name == "mrtb-agent")
    rq.kind = zp::Kind::Agent;
  else if (name == "mrtb-world")
    rq.kind = zp::Kind::World;
  else
    return -1;
  State& s = st();
  std::lock_guard<std::mutex> l(s.mu);
  if (s.failed) return -1;
  if (s.pid > 0 && s.bin_dir != dir) return -1;  // another build's binaries: exec them
  if (s.pid <= 0 && !start(s, dir)) return -1;

  // The descriptors go with the request. Another thread of the orchestrator may close one of the
  // listed inheritable ones (a file it had open for a moment) before sendmsg: EBADF, then the
  // request is built again from a fresh list (it is this request's problem, not the zygote's).
  ssize_t sent = -1;
  size_t msg_size = 0;
  for (int attempt = 0; attempt < 8; ++attempt) {
    std::vector<int> fds, targets;
    for (int f : inheritable_fds()) {
      fds.push_back(f);
      targets.push_back(f);
    }
    fds.insert(fds.end(), {log_fd, log_fd});
    targets.insert(targets.end(), {1, 2});
    if (ctl_fd >= 0) {
      fds.push_back(ctl_fd);
      targets.push_back(3);
    }
    if (keep_fd > 3) {
      fds.push_back(keep_fd);
      targets.push_back(keep_fd);
    }
    if (fds.size() > size_t(zp::kMaxFds)) return -1;
    rq.cpu = cpu;
    rq.nfds = uint32_t(fds.size());
    for (size_t i = 0; i < targets.size(); ++i) rq.targets[i] = targets[i];
    ::pthread_sigmask(SIG_SETMASK, nullptr, &rq.sigmask);
    rq.argc = uint32_t(argv.size());
    rq.envc = uint32_t(env.size());
    std::string msg(reinterpret_cast<const char*>(&rq), sizeof rq);
    char cwd[4096];
    if (!::getcwd(cwd, sizeof cwd)) return -1;
    msg.append(cwd, std::strlen(cwd) + 1);
    for (auto& a : argv) msg.append(a.c_str(), a.size() + 1);
    for (auto& e : env) msg.append(e.c_str(), e.size() + 1);
    if (msg.size() > zp::kMaxMessage) return -1;
    msg_size = msg.size();

    std::vector<char> cbuf(CMSG_SPACE(sizeof(int) * fds.size()));
    iovec iov{msg.data(), msg.size()};
    msghdr m{};
    m.msg_iov = &iov;
    m.msg_iovlen = 1;
    m.msg_control = cbuf.data();
    m.msg_controllen = cbuf.size();
    cmsghdr* c = CMSG_FIRSTHDR(&m);
    c->cmsg_level = SOL_SOCKET;
    c->cmsg_type = SCM_RIGHTS;
    c->cmsg_len = CMSG_LEN(sizeof(int) * fds.size());
    std::memcpy(CMSG_DATA(c), fds.data(), sizeof(int) * fds.size());
    do {
      sent = ::sendmsg(s.sock, &m, MSG_NOSIGNAL);
    } while (sent < 0 && errno == EINTR);
    if (!(sent < 0 && errno == EBADF && fds.size() > 2 + (ctl_fd >= 0 ? 1u : 0u) + (keep_fd > 3 ? 1u : 0u))) break;
  }
  if (sent < 0 && errno == EMSGSIZE) return -1;  // this request only
  if (sent < 0 && errno == EBADF) return -1;     // a descriptor kept vanishing: this request only
  if (sent != ssize_t(msg_size)) {
    give_up(s, std::string("request failed (") + std::strerror(errno) + ")");
    return -1;
  }
  zp::ZygoteReply rep;
  const ssize_t n = recv_timed(s.sock, &rep, sizeof rep, 20000);
  if (n != ssize_t(sizeof rep)) {
    give_up(s, "no answer (zygote gone)");
    return -1;
  }
  if (rep.pid <= 0) return -1;  // clone refused (e.g. EAGAIN); fork+exec says why
  return rep.pid;
}

}  // namespace mrtb::dds
