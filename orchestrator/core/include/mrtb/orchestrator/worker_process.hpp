#pragma once
// A worker process forked from this one that answers requests in order over a socket: in-process runs
// execute there, so that a crash of one run (a plugin's segfault, abort, stack overflow) costs that run
// only. The worker runs the caller's function on the memory this process had when start() was called
// (the loaded campaign, config and plugins): only the requests and the replies cross, as bytes. A
// worker that dies ends the request it was on with how it died and its fatal-signal report
// (mrtb/core/fatal_signal.hpp); the requests queued after it go to a fresh worker.
//
// Workers are forked by a fork server that start() forks once: a single-threaded copy of this process
// that forks each worker (the first, and one after every death), so that no worker is ever forked from
// a process whose other threads may hold a lock (an allocator's, say) that the worker then needs.
// Call start() before this process starts its other threads. The server and its workers form one
// process group (registered with mrtb/orchestrator/signals.hpp: a second Ctrl-C kills it; the first
// lets the requests in flight finish), ignore SIGINT and SIGTERM, die with the thread that called
// start() (PDEATHSIG, via the server) and keep no descriptor of this process but 0, 1 and 2.
#include <sys/types.h>

#include <deque>
#include <functional>
#include <string>

namespace mrtb {

class WorkerProcess {
 public:
  // Runs in the worker, once per request; an exception becomes Reply::error. It may use only what
  // exists when start() is called.
  using Handler = std::function<std::string(const std::string& request)>;
  explicit WorkerProcess(Handler handler) : handler_(std::move(handler)) {}
  ~WorkerProcess();  // ends the worker and the server, and reaps them
  WorkerProcess(const WorkerProcess&) = delete;
  WorkerProcess& operator=(const WorkerProcess&) = delete;

  // Forks the fork server (once; submit() does it if this was not called). Throws std::runtime_error.
  void start();

  struct Reply {
    bool ok = false;     // the handler returned: `data` is its reply
    std::string data;
    std::string error;   // the handler threw: its message (the worker lives on)
    int signal = 0;      // the worker died of this signal ...
    int exit_code = -1;  // ... or exited with this status (when it died without a signal)
    std::string report;  // what it wrote before dying: its fatal-signal report, if any
    bool died() const { return !ok && error.empty(); }
    // "exited with signal 11 (Segmentation fault) in allocator call choose_goal of plugin X" (the
    // report's summary when it matches the signal), "exited with status 3", ...
    std::string death() const;
  };
  // Queues a request (forking a worker first if there is none). Requests are answered in order;
  // queueing the next one before collecting keeps the worker busy while this process files a reply.
  void submit(std::string request);
  // The reply to the oldest request not yet collected (blocks).
  Reply collect();
  size_t in_flight() const { return queued_.size(); }
  Reply call(std::string request) {
    submit(std::move(request));
    return collect();
  }

 private:
  void spawn();  // a worker from the server; sends it every queued request
  Reply lost();  // the worker is gone: reap it (through the server) and say how it ended
  int reap(pid_t pid);
  Handler handler_;
  pid_t server_ = -1, pid_ = -1;
  int ctl_ = -1, sock_ = -1;        // to the server; to the worker
  std::deque<std::string> queued_;  // submitted, not yet collected (front: the one being answered)
};

// A failed request as a failure reason: "worker process exited with signal 11 (Segmentation fault) in
// allocator call choose_goal of plugin X (see SHOWN/crash.log)", its fatal-signal report and backtrace
// written to DIR/crash.log (DIR is created) when it left one; "worker process failed: ..." when the
// handler threw.
std::string worker_failure(const WorkerProcess::Reply& r, const std::string& dir, const std::string& shown);

}  // namespace mrtb
