// The fatal-signal report of a testbed process: when SIGSEGV, SIGBUS, SIGFPE, SIGILL or SIGABRT ends a
// process, it first writes one summary line and a backtrace, then dies of the same signal (so its exit
// status still says "killed by signal N"). The summary names the allocator call in progress, which the
// plugin adapter marks around every call into a plugin:
//
//   mrtb-agent agent_01: fatal signal 11 (Segmentation fault) in allocator call choose_goal of plugin X
//   mrtb: executable /path/mrtb-zygote    (the file the program's own frames are offsets in)
//   mrtb: backtrace (most recent call first):
//   /path/libx.so(+0x1234)[0x7f...]
//   ...
//   mrtb: end of backtrace
//
// The handler runs on an alternate stack (a stack overflow is reported too) and uses only
// async-signal-safe calls: write(2), and backtrace() / backtrace_symbols_fd() warmed up at install.
#pragma once

#include <string>

namespace mrtb {

// Marks the allocator call in progress on this thread (nests; restores the outer mark). `call` and
// `plugin` must outlive the scope (string literals, a loaded plugin's name).
class AllocatorCallScope {
 public:
  AllocatorCallScope(const char* call, const char* plugin) noexcept;
  ~AllocatorCallScope();
  AllocatorCallScope(const AllocatorCallScope&) = delete;
  AllocatorCallScope& operator=(const AllocatorCallScope&) = delete;

 private:
  const char* prev_call_;
  const char* prev_plugin_;
};

// Installs the report's handlers (once per process; `label` names the process in the summary, e.g.
// "mrtb-agent agent_01", and is copied) and gives the calling thread an alternate signal stack (every
// call: a forked child's thread, or another thread that runs plugin code, calls it again).
void install_fatal_signal_report(const char* label);
// Readies the calling thread for the report, if the process installed it: an alternate signal stack,
// and the fatal signals unblocked (Cyclone creates its threads with every signal blocked, and a fault
// on a thread that blocks its signal kills the process without a handler). For a thread that runs
// plugin code it did not start, e.g. Cyclone's receive thread running an agent's command loop.
void fatal_signal_report_on_this_thread();
// Where the report goes (default 2, the process's stderr: a testbed process's log).
void set_fatal_signal_report_fd(int fd);

// "signal 11 (Segmentation fault)": a signal as reports and failure reasons name it.
std::string describe_signal(int signo);
// The summary of the last report in `text` (a log, a report), from "signal N" to the end of its line:
// "signal 11 (Segmentation fault) in allocator call choose_goal of plugin X"; "" when there is none.
std::string fatal_signal_summary(const std::string& text);
// The same, from the last `tail_bytes` of the file at `path` ("" when it cannot be read).
std::string fatal_signal_summary_of_file(const std::string& path, size_t tail_bytes = 1 << 16);

}  // namespace mrtb
