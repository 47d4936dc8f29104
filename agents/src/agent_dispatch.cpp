// The agent's command loop run by the thread that has its input (docs/testbed.md "Dispatch"). The
// loop (Agent::serve, unchanged blocking code, and its real-time clock) runs in a fiber; where it
// would wait in a waitset it suspends, naming what it waits for and until when. A data-available listener on
// the readers resumes it on Cyclone's receive thread when what it waits for arrives: a WAKE is taken,
// stepped and reported where its packet is received, and no thread of this process is woken for it
// (the waitset loop wakes the main thread for every command, a second hand-off on the run's one CPU).
// The main thread only keeps the deadline (the idle timeout, a sample's timeout, the wait for FIN; in
// real time the next step's due time, so real-time steps run on it) and resumes the loop when it
// passes; and it is woken when the loop ends. One mutex orders the two.
//
// A step that has to wait midway (a collision backoff's draw, a sample announced but not yet
// delivered) suspends where it is and goes on when the draw reply or the sample arrives: the fiber
// keeps the step's frames, so the shell and allocators stay plain calls. The commands, their order
// and every answer are the same code as the waitset loop's, so outcomes are byte for byte the same
// in either (DdsDispatch.*).
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <exception>
#include <string>
#include <utility>
#include <vector>

#include "mrtb/agent/agent.hpp"
#include "mrtb/core/fatal_signal.hpp"

namespace mrtb::dds {

namespace {
// MRTB_DDS_DISPATCH: unset, the world's event loop and the agents' command loops run on the receive
// thread; "waitset": both on their main threads; "world": only the world's on the receive thread.
bool dispatch_on_receive() {
  const char* d = std::getenv("MRTB_DDS_DISPATCH");
  if (!d) return true;
  const std::string v(d);
  return v != "waitset" && v != "world";
}
constexpr int64_t kMainLooksAtLeastNs = int64_t(3600e9);  // an idle main thread looks once an hour
constexpr int64_t kAckPollNs = 1000000;                   // a full writer history: tried again every 1 ms
}  // namespace

void Agent::run() {
  if (!receive_dispatch_ || !Fiber::supported() || !dispatch_on_receive()) {
    serve();
    return;
  }
  run_dispatched();
}

void Agent::run_dispatched() {
  fiber_ = std::make_unique<Fiber>([this] { serve(); });
  // Before the first resume: a listener call finds nothing waited for yet and returns; the first
  // resume takes whatever arrived before.
  if (!set_listeners(true)) {
    set_listeners(false);
    fiber_.reset();
    throw AgentFatal("cannot set the readers' listeners");
  }
  {
    std::unique_lock<std::mutex> lk(fib_mu_);
    resume_locked();
    while (!fiber_->done()) {
      const int64_t now = mono_ns();
      if (fib_deadline_ <= now) {
        resume_locked();
        continue;
      }
      main_wakes_at_ = std::min(fib_deadline_, now + kMainLooksAtLeastNs);
      fib_cv_.wait_for(lk, std::chrono::nanoseconds(main_wakes_at_ - now));
      main_wakes_at_ = 0;
    }
  }
  // Outside the lock: a listener call in progress may be waiting for it (it returns at once now).
  set_listeners(false);
  if (std::exception_ptr e = std::exchange(fib_error_, nullptr)) std::rethrow_exception(e);
}

bool Agent::set_listeners(bool on) {
  dds_listener_t* l = nullptr;
  if (on) {
    l = dds_create_listener(this);
    dds_lset_data_available(l, &Agent::on_available);
  }
  std::vector<dds_entity_t> readers;  // every reader a waitset waits for
  for (const auto& w : waits_)
    if (std::find(readers.begin(), readers.end(), w.second) == readers.end()) readers.push_back(w.second);
  dds_return_t rc = DDS_RETCODE_OK;
  for (dds_entity_t rd : readers) rc = std::min(rc, dds_set_listener(rd, l));
  if (l) dds_delete_listener(l);
  return rc >= 0;
}

// From the loop, in the fiber: wait() for `ws` until `deadline`.
void Agent::suspend_until(dds_entity_t ws, int64_t deadline) {
  fib_ws_ = ws;
  fib_deadline_ = deadline;
  fiber_->suspend();
}

// From reliable_write, in the fiber, while a writer's history is full: the acknowledgements that free
// it arrive on the receive thread, so the loop goes on on the main thread, a millisecond from now
// (the listener does not resume it: it waits for nothing it delivers).
void Agent::wait_for_acks(void* arg) {
  auto* a = static_cast<Agent*>(arg);
  a->suspend_until(0, mono_ns() + kAckPollNs);
}

void Agent::on_available(dds_entity_t rd, void* arg) { static_cast<Agent*>(arg)->dispatch(rd); }

// On Cyclone's receive thread: resumes the loop if the waitset it would wait in waits for `rd` (the
// readers attached to it: Agent::attach), so it wakes for what the waitset loop would wake for; e.g.
// data samples wait in their reader while it waits for a command.
void Agent::dispatch(dds_entity_t rd) {
  std::lock_guard<std::mutex> lk(fib_mu_);
  if (!fiber_ || fiber_->done() || fib_ws_ == 0) return;
  const std::pair<dds_entity_t, dds_entity_t> w{fib_ws_, rd};
  if (std::find(waits_.begin(), waits_.end(), w) != waits_.end()) resume_locked();
}

// Runs the loop until it waits again or ends (never lets an exception into Cyclone's thread). The
// main thread is woken only when the loop has ended or now waits for an earlier deadline than the one
// the main thread sleeps until.
void Agent::resume_locked() {
  fatal_signal_report_on_this_thread();  // the allocator may be a plugin: its crash is reported from here too
  WriteWaitScope writes(&Agent::wait_for_acks, this);
  try {
    fiber_->resume();
  } catch (...) {
    fib_error_ = std::current_exception();
  }
  if (fiber_->done() || fib_deadline_ < main_wakes_at_) fib_cv_.notify_one();
}

}  // namespace mrtb::dds
