#pragma once
// One signal design for the whole program (`mrtb run`, `mrtb campaign`, either transport).
//
// First SIGINT / SIGTERM: stop_requested() turns true. Whoever starts work checks it: no new run
// starts, a run in flight ends (the DDS runner aborts its trial and tears its processes down), the
// campaign syncs its journal, and the command exits 128 + signal (130 for Ctrl-C).
// Second SIGINT / SIGTERM: abort now. The handler SIGKILLs the process group of every registered child
// process (the testbed's world and agents) and exits 128 + signal at once: still no orphans.
//
// Handlers are installed by a StopSignals guard (the commands hold one while they work); runners only
// register their children and poll stop_requested(). Everything here is async-signal-safe where the
// handler uses it (atomics, kill, write, _exit).
#include <sys/types.h>

namespace mrtb {

class StopSignals {
 public:
  // Installs the handlers and clears an earlier stop request; `what` names the command in the message
  // printed on the first signal (e.g. "mrtb campaign"). Restores the previous handlers on destruction.
  explicit StopSignals(const char* what);
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
};

// Cooperative stop, as the first signal does (also used to stop on a fatal error; signo 0 counts as 2).
void request_stop(int signo = 2) noexcept;
void reset_stop() noexcept;
bool stop_requested() noexcept;
int stop_signal() noexcept;  // the signal of the first request, 0 when none

// Child processes the second signal kills (by process group: each child leads its own group).
void register_child(pid_t pid) noexcept;
void unregister_child(pid_t pid) noexcept;

}  // namespace mrtb
