#include "mrtb/core/fatal_signal.hpp"

#include <execinfo.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <mutex>
#include <vector>

namespace mrtb {

namespace {

// Static TLS (initial-exec): readable from a signal handler without any allocation.
struct CallMark {
  const char* call;
  const char* plugin;
};
__attribute__((tls_model("initial-exec"))) thread_local CallMark t_mark{nullptr, nullptr};

constexpr int kSignals[] = {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT};
std::atomic<int> g_report_fd{2};
std::atomic<bool> g_installed{false};
char g_label[96] = "mrtb";
char g_exe[512] = "";  // the executable's path: the file the program's frames are offsets in

// The names glibc's strsignal gives, for the signals a report or an exit status usually shows; a
// constant table, so the handler can use it.
const char* signal_text(int s) {
  switch (s) {
    case SIGSEGV: return "Segmentation fault";
    case SIGBUS: return "Bus error";
    case SIGFPE: return "Floating point exception";
    case SIGILL: return "Illegal instruction";
    case SIGABRT: return "Aborted";
    case SIGKILL: return "Killed";
    case SIGTERM: return "Terminated";
    case SIGINT: return "Interrupt";
    case SIGHUP: return "Hangup";
    case SIGQUIT: return "Quit";
    case SIGPIPE: return "Broken pipe";
    case SIGTRAP: return "Trace/breakpoint trap";
    case SIGSYS: return "Bad system call";
    case SIGXCPU: return "CPU time limit exceeded";
    case SIGXFSZ: return "File size limit exceeded";
    case SIGUSR1: return "User defined signal 1";
    case SIGUSR2: return "User defined signal 2";
    case SIGALRM: return "Alarm clock";
    default: return nullptr;
  }
}

// Appends to a fixed buffer without allocating (the handler's only formatting).
struct Buf {
  char b[512];
  size_t n = 0;
  void s(const char* t) {
    while (t && *t && n < sizeof b) b[n++] = *t++;
  }
  void u(unsigned long v) {
    char d[24];
    int k = 0;
    do {
      d[k++] = char('0' + v % 10);
      v /= 10;
    } while (v && k < 24);
    while (k > 0 && n < sizeof b) b[n++] = d[--k];
  }
  void x(unsigned long v) {
    s("0x");
    char d[20];
    int k = 0;
    do {
      d[k++] = "0123456789abcdef"[v & 0xf];
      v >>= 4;
    } while (v && k < 20);
    while (k > 0 && n < sizeof b) b[n++] = d[--k];
  }
};

void write_all(int fd, const char* p, size_t n) {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return;
    p += w;
    n -= size_t(w);
  }
}

void on_fatal(int signo, siginfo_t* si, void*) {
  const int saved_errno = errno;
  const int fd = g_report_fd.load();
  Buf line;
  line.s(g_label);
  line.s(": fatal signal ");
  line.u(unsigned(signo));
  const char* text = signal_text(signo);
  line.s(" (");
  line.s(text ? text : "unknown");
  line.s(")");
  const CallMark m = t_mark;
  if (m.call) {
    line.s(" in allocator call ");
    line.s(m.call);
    if (m.plugin) {
      line.s(" of plugin ");
      line.s(m.plugin);
    }
  }
  if ((signo == SIGSEGV || signo == SIGBUS) && si) {
    line.s(", address ");
    line.x(reinterpret_cast<unsigned long>(si->si_addr));
  }
  line.s(", pid ");
  line.u(unsigned(::getpid()));
  line.s("\n");
  write_all(fd, line.b, line.n);
  // A zygote-forked process names its frames after the program it became (argv[0]), but they are
  // offsets in the zygote's executable: say which file that is.
  Buf exe;
  exe.s("mrtb: executable ");
  exe.s(g_exe[0] ? g_exe : "unknown");
  exe.s("\n");
  write_all(fd, exe.b, exe.n);
  static const char head[] = "mrtb: backtrace (most recent call first):\n";
  write_all(fd, head, sizeof head - 1);
  void* frames[64];
  const int nf = ::backtrace(frames, 64);
  ::backtrace_symbols_fd(frames, nf, fd);
  static const char tail[] = "mrtb: end of backtrace\n";
  write_all(fd, tail, sizeof tail - 1);
  // The default action now: the signal is re-raised (a fault re-executes the faulting instruction).
  ::signal(signo, SIG_DFL);
  errno = saved_errno;
  ::raise(signo);
}

void alt_stack_for_this_thread() {
  thread_local bool has = false;
  if (has) return;
  // Room for the handler and the unwinder (and at least what this kernel asks for). Never freed (the
  // thread may fault at any time); kept in a list so that it is never a leak either.
  const size_t size = std::max<size_t>(64 * 1024, size_t(MINSIGSTKSZ) * 4);
  static std::mutex mu;
  static auto* stacks = new std::vector<std::unique_ptr<char[]>>;
  stack_t ss{};
  {
    std::lock_guard<std::mutex> lock(mu);
    stacks->push_back(std::make_unique<char[]>(size));
    ss.ss_sp = stacks->back().get();
  }
  ss.ss_size = size;
  ss.ss_flags = 0;
  if (::sigaltstack(&ss, nullptr) == 0) has = true;
}

}  // namespace

AllocatorCallScope::AllocatorCallScope(const char* call, const char* plugin) noexcept
    : prev_call_(t_mark.call), prev_plugin_(t_mark.plugin) {
  t_mark.plugin = plugin;
  t_mark.call = call;
  std::atomic_signal_fence(std::memory_order_seq_cst);
}

AllocatorCallScope::~AllocatorCallScope() {
  std::atomic_signal_fence(std::memory_order_seq_cst);
  t_mark.call = prev_call_;
  t_mark.plugin = prev_plugin_;
}

void install_fatal_signal_report(const char* label) {
  alt_stack_for_this_thread();
  if (label) std::snprintf(g_label, sizeof g_label, "%s", label);
  const ssize_t n = ::readlink("/proc/self/exe", g_exe, sizeof g_exe - 1);
  g_exe[n > 0 ? size_t(n) : 0] = '\0';
  if (g_installed.exchange(true)) return;
  void* warm[4];
  (void)::backtrace(warm, 4);  // loads the unwinder now, not inside the handler
  struct sigaction sa {};
  sa.sa_sigaction = on_fatal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_SIGINFO | SA_ONSTACK | SA_RESETHAND;
  for (int s : kSignals) ::sigaction(s, &sa, nullptr);
}

void fatal_signal_report_on_this_thread() {
  thread_local bool ready = false;
  if (ready || !g_installed.load()) return;
  ready = true;
  alt_stack_for_this_thread();
  sigset_t set;
  sigemptyset(&set);
  for (int s : kSignals) sigaddset(&set, s);
  ::pthread_sigmask(SIG_UNBLOCK, &set, nullptr);
}

void set_fatal_signal_report_fd(int fd) { g_report_fd.store(fd); }

std::string describe_signal(int signo) {
  const char* t = signal_text(signo);
  std::string s = "signal " + std::to_string(signo);
  if (t) s += std::string(" (") + t + ")";
  return s;
}

std::string fatal_signal_summary(const std::string& text) {
  static const std::string key = ": fatal signal ";
  const size_t at = text.rfind(key);
  if (at == std::string::npos) return "";
  const size_t from = at + 2 + std::strlen("fatal ");
  size_t end = text.find('\n', from);
  if (end == std::string::npos) end = text.size();
  std::string s = text.substr(from, end - from);
  // The address and pid are for the log reader; a failure reason stays the same from run to run.
  if (const size_t a = s.find(", address "); a != std::string::npos) s.erase(a);
  if (const size_t p = s.find(", pid "); p != std::string::npos) s.erase(p);
  return s;
}

std::string fatal_signal_summary_of_file(const std::string& path, size_t tail_bytes) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return "";
  f.seekg(0, std::ios::end);
  const std::streamoff size = f.tellg();
  if (size <= 0) return "";
  const std::streamoff from = size > std::streamoff(tail_bytes) ? size - std::streamoff(tail_bytes) : 0;
  f.seekg(from);
  std::string text(size_t(size - from), '\0');
  f.read(text.data(), std::streamsize(text.size()));
  text.resize(size_t(f.gcount()));
  return fatal_signal_summary(text);
}

}  // namespace mrtb
