// The virtual-clock event loop answered on Cyclone's receive thread (docs/testbed.md "Dispatch"): the
// report readers' data-available listener takes each report where it arrives and, for the current
// event, answers it at once: a DRAW with its DRAW_REPLY, a STEP by accounting it and writing the next
// event's WAKE. No thread of this process is woken per report (the waitset loop wakes the main thread
// for each, a second hand-off per report on the run's one CPU). The main thread only keeps time: the
// progress deadline, the agents' liveliness and the retry rounds of an overdue report, the same
// ReportWait a waitset wait keeps; and it is woken when the trial ends. The events and every decision
// are the same code in the same order as the waitset loop's (begin_event, event_report, EventCursor).
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <exception>
#include <stdexcept>
#include <string>
#include <utility>

#include "mrtb/world/world.hpp"

namespace mrtb::dds {

void World::on_reports_available(dds_entity_t, void* arg) { static_cast<World*>(arg)->dispatch_reports(); }

void World::dispatch_reports() {
  std::lock_guard<std::mutex> lk(disp_mu_);
  if (!disp_active_ || disp_done_) return;
  dispatch_drain();
}

void World::dispatch_drain() {
  try {
    take_all();
    while (!disp_done_) {
      auto& q = reps_by_robot_[size_t(ev_rid_)];
      if (q.empty()) return;
      Rep rep = std::move(q.front());
      q.pop_front();
      report_taken(*disp_wait_);
      if (auto res = event_report(rep)) {
        if (!disp_cursor_->finish(ev_rid_, *res) || !start_next_event()) disp_done_ = true;
      } else {
        disp_wait_.emplace(start_wait(ev_rid_, progress_timeout_ns(), ev_, true));  // the STEP after a DRAW
      }
    }
  } catch (...) {  // never into Cyclone's thread
    dispatch_failed(std::current_exception());
  }
  if (disp_done_) disp_cv_.notify_one();  // the main thread is woken only at the trial's end
}

bool World::start_next_event() {
  int rid;
  double clock;
  if (!disp_cursor_->next(rid, clock)) return false;
  begin_event(rid, clock, engine_->inbox(rid));
  disp_wait_.emplace(start_wait(rid, progress_timeout_ns(), ev_, true));
  return true;
}

void World::dispatch_failed(std::exception_ptr e) {
  try {
    std::rethrow_exception(e);
  } catch (const WorldFailure& f) {
    fail_trial(f);
  } catch (...) {  // e.g. a failed write: run_dispatched rethrows it on the main thread
    disp_error_ = e;
  }
  disp_done_ = true;
}

void World::run_dispatched() {
  {
    std::unique_lock<std::mutex> lk(disp_mu_);
    disp_done_ = false;
    disp_error_ = nullptr;
    disp_cursor_.emplace(*engine_);
    if (!start_next_event()) return;
    disp_active_ = true;
  }
  dds_listener_t* l = dds_create_listener(this);
  dds_lset_data_available(l, &World::on_reports_available);
  const dds_return_t set = std::min(dds_set_listener(r_rep_, l), dds_set_listener(r_rep_retry_, l));
  dds_delete_listener(l);
  {
    std::unique_lock<std::mutex> lk(disp_mu_);
    if (set < 0) {
      disp_error_ = std::make_exception_ptr(std::runtime_error(std::string("set the report listeners: ") +
                                                               dds_strretcode(set)));
      disp_done_ = true;
    }
    int64_t gave_way_for = -1;  // the retry round this thread gave way before
    while (!disp_done_) {
      dispatch_drain();  // what arrived before the listeners were set, or whose listener call has not run yet
      if (disp_done_) break;
      // Before a retry round, give way once. The run's processes share one CPU, so a report may be late
      // only because that CPU is busy with them (at 16 robots, the peers taking the last step's samples
      // before the woken agent runs): every runnable thread runs first, and the event may be over when
      // this thread looks again. Without it a 16-robot trial ran ~150 retry rounds, each a nudge to up
      // to 15 senders, none for a lost packet (docs/performance.md).
      const int64_t round = disp_wait_->rounds.next();
      if (round <= mono_ns() && round != gave_way_for) {
        gave_way_for = round;
        lk.unlock();
        ::sched_yield();
        lk.lock();
        continue;
      }
      int64_t wait_ns;
      try {
        wait_ns = overdue(*disp_wait_);
      } catch (...) {
        dispatch_failed(std::current_exception());
        break;
      }
      disp_cv_.wait_for(lk, std::chrono::nanoseconds(std::max<int64_t>(wait_ns, 0)));
    }
    disp_active_ = false;
  }
  // Unset outside the lock (a listener call in progress may be waiting for it); a call that still runs
  // after disp_active_ went false takes nothing and answers nothing.
  dds_set_listener(r_rep_, nullptr);
  dds_set_listener(r_rep_retry_, nullptr);
  disp_cursor_.reset();
  disp_wait_.reset();
  // What the waitset loop would have let through (anything but a WorldFailure), from this thread.
  if (std::exception_ptr e = std::exchange(disp_error_, nullptr)) std::rethrow_exception(e);
}

}  // namespace mrtb::dds
