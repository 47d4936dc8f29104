// mrtb-zygote: a pre-loaded parent for the testbed's processes (docs/testbed.md, "Process launch").
//
//   mrtb-zygote --parent PID [padding]      (fd 3: its socket to the orchestrator; started by zygote.cpp)
//
// It links mrtb-agent's and mrtb-world's code (agent_main, world_main) with libddsc, so its exec and
// dynamic loading (libddsc pulls libcrypto, libssl and iceoryx: ~34,000 relocations) are paid once.
// Per request it forks a child with CLONE_PARENT: the child is the orchestrator's own child (wait4
// status and rusage, pidfd, SIGCHLD as for a fork+exec'd one). The child does what the exec'd process
// would: own process group, PDEATHSIG against the orchestrator, the requested signal mask, CPU
// affinity, descriptors (0 /dev/null, 1 and 2 the log, 3 the control socket, the orchestrator's
// inheritable ones at their numbers), working directory, environment and argv, then runs agent_main or
// world_main. The zygote itself stays single-threaded and never touches DDS (no domain, no threads);
// it dies with the orchestrator (PDEATHSIG, and EOF on its socket).
#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "mrtb/agent/agent_main.hpp"
#include "mrtb/core/fatal_signal.hpp"
#include "mrtb/world/world_main.hpp"
#include "mrtb/zygote/proto.hpp"

extern char** environ;

using namespace mrtb::dds::zygote_proto;

namespace {

constexpr int kSock = 3;
pid_t g_parent = -1;
char* g_args = nullptr;  // our argv area [g_args, g_args + g_args_len): the child's /proc/PID/cmdline
size_t g_args_len = 0;
long g_tid_offset = -1;  // where glibc keeps the thread's tid in its descriptor (see find_tid_offset)

pid_t gettid_raw() { return pid_t(::syscall(SYS_gettid)); }

// A raw clone (CLONE_PARENT is not available through glibc's fork) leaves glibc's cached thread id
// (struct pthread's tid, used by pthread_getschedparam(pthread_self()) and the like, which Cyclone
// calls) at the zygote's value. glibc's own fork has the kernel rewrite it with CLONE_CHILD_SETTID;
// we do the same, after finding the field: the only int of our descriptor equal to our tid, checked in
// a glibc-forked child (where it must hold the child's tid). Not found: the zygote refuses to serve.
bool find_tid_offset(std::string& why) {
  auto* self = reinterpret_cast<char*>(::pthread_self());
  const pid_t me = gettid_raw();
  std::vector<long> cand;
  for (long o = 0; o + long(sizeof(pid_t)) <= 1024; o += long(sizeof(pid_t))) {
    pid_t v;
    std::memcpy(&v, self + o, sizeof v);
    if (v == me) cand.push_back(o);
  }
  if (cand.empty()) {
    why = "no thread id in the thread descriptor";
    return false;
  }
  int p[2];
  if (::pipe(p) != 0) {
    why = "pipe failed";
    return false;
  }
  const pid_t c = ::fork();
  if (c < 0) {
    why = "fork failed";
    return false;
  }
  if (c == 0) {
    const pid_t t = gettid_raw();
    long found = -1;
    int n = 0;
    for (long o : cand) {
      pid_t v;
      std::memcpy(&v, self + o, sizeof v);
      if (v == t) {
        found = o;
        ++n;
      }
    }
    if (n != 1) found = -1;
    (void)!::write(p[1], &found, sizeof found);
    ::_exit(0);
  }
  ::close(p[1]);
  long found = -1;
  if (::read(p[0], &found, sizeof found) != ssize_t(sizeof found)) found = -1;
  ::close(p[0]);
  int st = 0;
  while (::waitpid(c, &st, 0) < 0 && errno == EINTR) {}
  if (found < 0) {
    why = "thread id field of the thread descriptor not identified";
    return false;
  }
  g_tid_offset = found;
  return true;
}

void send_text(const std::string& s) { (void)!::send(kSock, s.data(), s.size(), MSG_NOSIGNAL); }

void reply(pid_t pid, int err) {
  ZygoteReply r;
  r.pid = pid;
  r.err = err;
  (void)!::send(kSock, &r, sizeof r, MSG_NOSIGNAL);
}

// Our argv area shows the child's command line (/proc/PID/cmdline, ps, `mrtb ps`): NUL-separated,
// truncated to the area the orchestrator padded for it.
void set_cmdline(const std::vector<char*>& argv) {
  if (!g_args || g_args_len == 0) return;
  std::memset(g_args, 0, g_args_len);
  size_t off = 0;
  for (char* a : argv) {
    if (!a) break;
    const size_t n = std::strlen(a);
    if (off + n + 1 > g_args_len) break;
    std::memcpy(g_args + off, a, n + 1);
    off += n + 1;
  }
}

[[noreturn]] void child(const ZygoteRequest& rq, const std::vector<int>& fds, const std::string& cwd,
                        std::vector<char*>& argv, std::vector<char*>& envp) {
  // As supervision.cpp's fork child before its execve.
  ::setpgid(0, 0);
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (::getppid() != g_parent) ::_exit(127);
  ::signal(SIGINT, SIG_DFL);
  ::signal(SIGTERM, SIG_DFL);
  ::sigprocmask(SIG_SETMASK, &rq.sigmask, nullptr);
  if (rq.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(rq.cpu, &set);
    ::sched_setaffinity(0, sizeof set, &set);
  }
  // Descriptors: move the received ones above every number in play, close everything else (our
  // socket included), then place them.
  int base = kSock + 1;
  for (size_t i = 0; i < fds.size(); ++i) base = std::max({base, fds[i] + 1, rq.targets[i] + 1});
  std::vector<int> high;
  for (int f : fds) {
    const int h = ::fcntl(f, F_DUPFD_CLOEXEC, base);
    if (h < 0) ::_exit(127);
    high.push_back(h);
  }
  for (int f = 0; f < base; ++f) ::close(f);
  int nul = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  if (nul >= 0 && nul != 0) {
    ::dup2(nul, 0);
    ::close(nul);
  } else if (nul == 0) {
    ::fcntl(0, F_SETFD, 0);
  }
  for (size_t i = 0; i < high.size(); ++i) ::dup2(high[i], rq.targets[i]);  // in order (later wins); clears FD_CLOEXEC
  for (int h : high) ::close(h);
  if (::chdir(cwd.c_str()) != 0) {
    const char msg[] = "mrtb-zygote: chdir failed\n";
    (void)!::write(2, msg, sizeof msg - 1);
    ::_exit(127);
  }
  environ = envp.data();
  const std::string exe = argv[0];
  const std::string base_name = exe.substr(exe.rfind('/') + 1);
  ::prctl(PR_SET_NAME, base_name.c_str());
  set_cmdline(argv);
  const int rc = rq.kind == Kind::World ? mrtb::dds::world_main(int(rq.argc), argv.data())
                                        : mrtb::dds::agent_main(int(rq.argc), argv.data());
  std::exit(rc);
}

// One request: fork the child, reply its pid.
void serve_one(const char* buf, size_t n, const std::vector<int>& fds) {
  ZygoteRequest rq;
  if (n < sizeof rq) return reply(-1, EINVAL);
  std::memcpy(&rq, buf, sizeof rq);
  if (rq.magic != kMagic || rq.nfds != fds.size() || rq.nfds > uint32_t(kMaxFds)) return reply(-1, EINVAL);
  std::vector<std::string> strs;
  size_t off = sizeof rq;
  while (off < n) {
    const char* s = buf + off;
    const size_t len = strnlen(s, n - off);
    if (off + len >= n) return reply(-1, EINVAL);
    strs.emplace_back(s, len);
    off += len + 1;
  }
  if (strs.size() != 1 + size_t(rq.argc) + size_t(rq.envc) || rq.argc == 0) return reply(-1, EINVAL);
  std::vector<char*> argv, envp;
  for (uint32_t i = 0; i < rq.argc; ++i) argv.push_back(strs[1 + i].data());
  argv.push_back(nullptr);
  for (uint32_t i = 0; i < rq.envc; ++i) envp.push_back(strs[1 + rq.argc + i].data());
  envp.push_back(nullptr);
  std::fflush(nullptr);
  auto* ctid = reinterpret_cast<pid_t*>(reinterpret_cast<char*>(::pthread_self()) + g_tid_offset);
  const long r = ::syscall(SYS_clone, CLONE_PARENT | CLONE_CHILD_SETTID | CLONE_CHILD_CLEARTID | SIGCHLD, nullptr,
                           nullptr, ctid, nullptr);
  if (r == 0) child(rq, fds, strs[0], argv, envp);
  reply(r > 0 ? pid_t(r) : -1, r > 0 ? 0 : errno);
}

}  // namespace

int main(int argc, char** argv) {
  mrtb::install_fatal_signal_report("mrtb-zygote");  // its children inherit the handlers (and re-label)
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], "--parent") == 0) g_parent = pid_t(std::atol(argv[i + 1]));
  if (g_parent <= 0 || ::fcntl(kSock, F_GETFD) < 0) {
    std::fprintf(stderr, "mrtb-zygote: started by the orchestrator only (--parent PID, fd 3)\n");
    return 2;
  }
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (::getppid() != g_parent) return 0;
  g_args = argv[0];
  g_args_len = size_t(argv[argc - 1] + std::strlen(argv[argc - 1]) + 1 - argv[0]);
  {
    // Our own line without the padding the orchestrator added for the children's.
    std::string exe = argv[0], parent = std::to_string(g_parent);
    std::vector<char*> own{exe.data(), const_cast<char*>("--parent"), parent.data(), nullptr};
    set_cmdline(own);
  }
  std::string why;
  if (!find_tid_offset(why)) {
    send_text("unsupported: " + why);
    return 1;
  }
  send_text("ok");
  std::vector<char> buf(kMaxMessage);
  for (;;) {
    alignas(cmsghdr) char cbuf[CMSG_SPACE(sizeof(int) * kMaxFds)];
    iovec iov{buf.data(), buf.size()};
    msghdr m{};
    m.msg_iov = &iov;
    m.msg_iovlen = 1;
    m.msg_control = cbuf;
    m.msg_controllen = sizeof cbuf;
    const ssize_t n = ::recvmsg(kSock, &m, MSG_CMSG_CLOEXEC);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return 0;  // the orchestrator closed its end or is gone
    std::vector<int> fds;
    for (cmsghdr* c = CMSG_FIRSTHDR(&m); c; c = CMSG_NXTHDR(&m, c))
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_RIGHTS) {
        const size_t k = (c->cmsg_len - CMSG_LEN(0)) / sizeof(int);
        for (size_t i = 0; i < k; ++i) {
          int f;
          std::memcpy(&f, CMSG_DATA(c) + i * sizeof(int), sizeof f);
          fds.push_back(f);
        }
      }
    if (::getppid() != g_parent) return 0;
    if (m.msg_flags & (MSG_TRUNC | MSG_CTRUNC))
      reply(-1, EMSGSIZE);
    else
      serve_one(buf.data(), size_t(n), fds);
    for (int f : fds) ::close(f);
  }
}
