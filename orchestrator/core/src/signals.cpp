#include "mrtb/orchestrator/signals.hpp"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <mutex>

namespace mrtb {

namespace {
constexpr int kMaxChildren = 1024;
std::atomic<pid_t> g_children[kMaxChildren];
std::atomic<int> g_stop{0};
std::atomic<int> g_signals{0};
char g_message[160];
std::mutex g_mu;
int g_installed = 0;
struct sigaction g_old_int, g_old_term;

void on_signal(int signo) {
  if (g_signals.fetch_add(1) > 0) {
    // Second signal: abort now, but take the testbed's processes along.
    for (auto& c : g_children) {
      const pid_t p = c.load();
      if (p > 0) ::kill(-p, SIGKILL);
    }
    static const char msg[] = "\nmrtb: aborted\n";
    (void)!::write(2, msg, sizeof msg - 1);
    ::_exit(128 + signo);
  }
  g_stop.store(signo);
  (void)!::write(2, g_message, std::strlen(g_message));
}
}  // namespace

StopSignals::StopSignals(const char* what) {
  std::lock_guard<std::mutex> l(g_mu);
  g_signals.store(0);
  g_stop.store(0);
  std::snprintf(g_message, sizeof g_message, "\n%s: stopping (ending the runs in flight; Ctrl-C again to abort)\n",
                what);
  if (g_installed++ == 0) {
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0;
    sigaction(SIGINT, &sa, &g_old_int);
    sigaction(SIGTERM, &sa, &g_old_term);
  }
}

StopSignals::~StopSignals() {
  std::lock_guard<std::mutex> l(g_mu);
  if (--g_installed == 0) {
    sigaction(SIGINT, &g_old_int, nullptr);
    sigaction(SIGTERM, &g_old_term, nullptr);
  }
}

void request_stop(int signo) noexcept { g_stop.store(signo ? signo : 2); }
void reset_stop() noexcept {
  g_stop.store(0);
  g_signals.store(0);
}
bool stop_requested() noexcept { return g_stop.load() != 0; }
int stop_signal() noexcept { return g_stop.load(); }

void register_child(pid_t p) noexcept {
  for (auto& c : g_children) {
    pid_t z = 0;
    if (c.compare_exchange_strong(z, p)) return;
  }
}

void unregister_child(pid_t p) noexcept {
  for (auto& c : g_children) {
    pid_t x = p;
    if (c.compare_exchange_strong(x, 0)) return;
  }
}

}  // namespace mrtb
