// The world's end of the control link to each agent (mrtb/link/control_link.hpp): commands out
// (numbered by cseq, kept for re-sends, copied at once when copies are on), reports in (each rseq once
// and in the agent's order, whichever path brought it; a copy that releases one counts towards the
// copies switch), and the retry rounds of an overdue report (docs/testbed.md "Transport loss").
#include <algorithm>
#include <cstdio>

#include "mrtb/world/world.hpp"

namespace mrtb::dds {

void World::command(int r, CommandBody body) {
  auto& out = links_[size_t(r)].out;
  Command c;
  c.run_id = run_id_;
  c.robot = r;
  c.cseq = out.next_seq();
  c.copies = copies_.on();
  c.body = std::move(body);
  to_idl(c, out.last());  // built in the link's kept message, for re-sends (retry())
  out.write(cmd_writers_[size_t(r)], copies_.on());
}

void World::wake(int r, long long event, double clock, const std::vector<Envelope>& deliver,
                 const std::vector<Envelope>& drop) {
  cmd::Wake w{event, clock, {}, {}};
  w.deliver.reserve(deliver.size());
  for (auto& e : deliver) w.deliver.emplace_back(e.sender, e.seq);
  w.drop.reserve(drop.size());
  for (auto& e : drop) w.drop.emplace_back(e.sender, e.seq);
  command(r, std::move(w));
}

long long World::duplicate_reports() const {
  long long d = 0;
  for (auto& l : links_) d += l.in.duplicates();
  return d - rep_dups_at_begin_;
}

void World::take_all() {
  take_stream<mrtb_dds_Report, 16>(r_rep_, r_rep_retry_,
                                   [&](const mrtb_dds_Report& s, bool via_copy) { on_report(s, via_copy); });
}

// A report's header and its kind's own fields (idl/mrtb_types.idl ReportU); a kind without a body
// (BEGUN, BYE) or of no known kind is the header alone.
World::Rep World::to_rep(const mrtb_dds_Report& s) {
  Rep r;
  r.robot = s.robot;
  r.run_id = s.run_id;
  r.kind = s.body._d;
  r.event = s.event;
  const auto& u = s.body._u;
  auto actions = [&](const dds_sequence_mrtb_dds_Action& a) { r.actions.assign(a._buffer, a._buffer + a._length); };
  switch (s.body._d) {
    case mrtb_dds_REP_READY:
      r.t_participant = u.ready.t_participant_ns;
      r.t_matched = u.ready.t_matched_ns;
      break;
    case mrtb_dds_REP_STARTED:
      actions(u.started.actions);
      r.t_next = u.started.t_next;
      break;
    case mrtb_dds_REP_DRAW:
      actions(u.draw.actions);
      r.draw_hi = u.draw.draw_hi;
      break;
    case mrtb_dds_REP_STEP: {
      const auto& x = u.step;
      actions(x.actions);
      r.result.reason = StepReason(x.reason);
      r.result.moved = x.moved;
      r.result.time_cost_s = x.time_cost_s;
      r.t_sim = x.t_sim;
      r.t_next = x.t_next;
      if (x.detail._length == 1) {
        const auto& d = x.detail._buffer[0];
        StepEvent e;
        e.robot = s.robot;
        e.pos = Cell{d.pos.x, d.pos.y};
        e.heading = Cell{d.heading.x, d.heading.y};
        e.reason = r.result.reason;
        e.moved = r.result.moved;
        if (d.has_goal) e.goal = Cell{d.goal.x, d.goal.y};
        for (uint32_t k = 0; k < d.bundle._length; ++k)
          e.bundle.push_back(Cell{d.bundle._buffer[k].x, d.bundle._buffer[k].y});
        for (uint32_t k = 0; k < d.path._length; ++k) e.path.push_back(Cell{d.path._buffer[k].x, d.path._buffer[k].y});
        r.detail = std::move(e);
      }
      break;
    }
    case mrtb_dds_REP_COUNTERS: {
      const auto& x = u.counters;
      r.counters = from_idl(x.counters);
      r.algorithm = x.algorithm ? x.algorithm : "";
      r.foreign = x.foreign_samples;
      r.discarded = x.discarded_samples;
      r.malformed = x.malformed_samples;
      r.retries_served = x.retries_served;
      r.duplicates = x.duplicates;
      r.lateness_ms.assign(x.lateness_ms._buffer, x.lateness_ms._buffer + x.lateness_ms._length);
      r.latency_ms.assign(x.latency_ms._buffer, x.latency_ms._buffer + x.latency_ms._length);
      // The three sequences run in step (the agent writes them together).
      const uint32_t nd =
          std::min({x.delivery_sender._length, x.delivery_delay_s._length, x.delivery_lateness_s._length});
      for (uint32_t k = 0; k < nd; ++k)
        r.deliveries.push_back(DeliverySample{x.delivery_sender._buffer[k], s.robot, x.delivery_delay_s._buffer[k],
                                              x.delivery_lateness_s._buffer[k]});
      r.delivered_samples = x.delivered_samples;
      break;
    }
    case mrtb_dds_REP_ERROR: r.error = u.error.error ? u.error.error : ""; break;
    default: break;
  }
  return r;
}

// A report from either path: each rseq once and in the agent's order (the link's receiver). A copy
// that released its report means the reliable original was lost in transport.
void World::on_report(const mrtb_dds_Report& s, bool via_copy) {
  if (s.robot < 0 || s.robot >= n_) {
    log_->warn("report with robot id {} out of range ignored", s.robot);
    return;
  }
  const bool copy_first = links_[size_t(s.robot)].in.push(s.rseq, to_rep(s), via_copy, [&](Rep&& x) {
    if (x.run_id != run_id_) {
      if (foreign_++ < 10) log_->warn("report of another run ({}) ignored", run_id_hex(x.run_id));
      return;
    }
    if (x.kind == mrtb_dds_REP_ERROR) log_->error("agent {} reports: {}", robot_name(x.robot), x.error);
    reps_by_robot_[size_t(x.robot)].push_back(std::move(x));
  });
  if (copy_first && copies_.copy_first()) {
    copies_from_event_ = engine_ ? engine_->events() : 0;
    log_->info("transport loss: {} reports recovered only by their copy; copies of everything from now on",
               copies_.copy_first_count());
  }
}

// Transport loss (docs/testbed.md, "Transport loss"): the testbed is lock-step, so after a lost
// packet nothing more is written on that writer and reliable DDS would wait for a periodic heartbeat
// to learn of it. When a report is overdue, a retry round re-sends, as best-effort copies, whatever the
// wait can hang on, so that one round trip recovers it: our last command to `r` (a lost WAKE /
// DRAW_REPLY / STOP / START / BEGIN) on the command retry topic; by a nudge to `r`, its last report
// if we lack it (a lost report); by a nudge to each sender of the samples `r` must deliver in this
// WAKE, those samples, to `r` (a lost data sample). Every copy keeps its original's identity (cseq,
// rseq, (sender, seq)) and every receiver takes each once, in order (control_link.hpp, netem_shim.hpp):
// outcomes stay byte-identical, and the reliable original arriving later is dropped as a duplicate.
// The round also heartbeats the reliable writers (ControlWriters::heartbeat), so the reliable streams
// close their gaps too: the next sample on such a writer would wait behind the gap. Everything here is
// best effort: a lost copy or nudge costs nothing but the next round; the reliable path remains the
// guarantee.
void World::retry(int r) {
  ++retries_;
  if (links_[size_t(r)].out.resend(cmd_writers_[size_t(r)])) cmd_writers_[size_t(r)].heartbeat();
  nudge_write(r, mrtb_dds_NUDGE_REPORT);
  for (auto& [s, seqs] : retry_refs_) nudge_write(s, mrtb_dds_NUDGE_DATA, r, &seqs);
}

void World::nudge_write(int r, uint8_t writers, int target, const std::vector<uint32_t>* seqs) {
  mrtb_dds_Nudge n{};
  n.run_id = run_id_;
  n.robot = r;
  n.writers = writers;
  n.rseq = links_[size_t(r)].in.first_lacking();  // NUDGE_REPORT: the first report we lack
  n.target = target;
  if (seqs) {
    n.seqs._buffer = const_cast<uint32_t*>(seqs->data());
    n.seqs._length = n.seqs._maximum = uint32_t(seqs->size());
  }
  // Advisory: a failure only loses the hint. Flushed at once (Internal/WriteBatch, see write_flushed).
  dds_write(w_nudge_[size_t(r)], &n);
  dds_write_flush(w_nudge_[size_t(r)]);
}

// `event` > 0: waiting for that event's report under the progress timeout; a silent agent fails the
// trial with a reason naming it (the timeout, or its writer's lost DDS liveliness).
World::Rep World::wait_report(int r, int64_t timeout_ns, long long event, bool retry_when_overdue) {
  ReportWait w = start_wait(r, timeout_ns, event, retry_when_overdue);
  auto& q = reps_by_robot_[size_t(r)];
  for (;;) {
    if (!q.empty()) {
      Rep x = std::move(q.front());
      q.pop_front();
      report_taken(w);
      return x;
    }
    take_all();
    if (!q.empty()) continue;
    dds_waitset_wait(ws_, nullptr, 0, overdue(w));
  }
}

World::ReportWait World::start_wait(int r, int64_t timeout_ns, long long event, bool retry) {
  const int64_t t = mono_ns();
  return ReportWait{r, event, t, timeout_ns, stalls_.stalled_ns(t),
                    RetryRounds(t, times_.retry_after(r), times_.retry_interval_max(r), retry)};
}

void World::report_taken(const ReportWait& w) {
  if (w.rounds.rounds() > 0) retry_recover_ns_ += mono_ns() - w.rounds.first_round();
}

int64_t World::overdue(ReportWait& w) {
  if (w.event >= 0) check_liveliness();
  const int64_t now = mono_ns();
  // our own stalls do not count
  const int64_t deadline = w.start + w.timeout + (stalls_.stalled_ns(now) - w.stalled_before);
  if (now >= deadline) {
    if (w.event < 0)
      throw WorldFailure("no report from agent " + robot_name(w.r) + " within " +
                         std::to_string(w.timeout / 1000000000) + " s");
    silent_ = w.r;
    char b[160];
    std::snprintf(b, sizeof b, " within %.3g s (progress timeout: max(%.3g s, 100 x the median event time %.3g ms))",
                  double(w.timeout) / 1e9, double(progress_floor_ns_) / 1e9, double(times_.median()) / 1e6);
    throw WorldFailure("agent " + robot_name(w.r) + " (process " + agent_process_name(w.r) +
                       ") is silent: no report for " +
                       (w.event > 0 ? "event " + std::to_string(w.event) : std::string("the trial's start")) + b);
  }
  if (w.rounds.due(now)) {
    if (w.rounds.rounds() == 1) ++retried_waits_;
    retry(w.r);
  }
  return std::min<int64_t>({deadline - now, w.rounds.next() - now, 100000000});
}

}  // namespace mrtb::dds
