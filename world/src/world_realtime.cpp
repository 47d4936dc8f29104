// The world's real-time mode (testbed.clock realtime; docs/testbed.md "Real time"). The agents run on
// their own clocks (simulated time = wall time since the trial's time 0 / scale, CLOCK_MONOTONIC of the
// one host) and report every step; the world owns grid truth. It merges the agents' step reports in
// simulated-time order — every report carries the step's time and the agent's next step time, a
// promise that nothing of that agent comes earlier — so truth, first completions, credit and
// collisions are applied in time order whatever order DDS delivers the reports in.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "mrtb/sim/realtime_referee.hpp"
#include "mrtb/world/world.hpp"

namespace mrtb::dds {

void World::rt_end(TrialStatus s, const std::string& why) {
  rt_ended_ = true;
  if (s != TrialStatus::Completed) engine_->fail(s, why);
}

// A report in the referee's terms (the IDL action kinds of idl/mrtb_types.idl).
RtStep World::rt_step(const Rep& rep) const {
  RtStep s;
  s.robot = rep.robot;
  s.t_sim = rep.t_sim;
  s.t_next = rep.t_next;
  s.actions.reserve(rep.actions.size());
  for (const auto& a : rep.actions) {
    RtAction x;
    x.seq = a.seq;
    x.category = Category(a.category);
    x.t = a.t;
    if (a.kind == mrtb_dds_ACT_PUBLISH) {
      x.kind = RtAction::Kind::Publish;
      x.bytes = a.x > 0 ? uint32_t(a.x) : 0;  // 0: the referee rejects it (malformed size)
    } else if (a.kind == mrtb_dds_ACT_FATE) {
      x.kind = RtAction::Kind::Fate;
      x.sender = a.x;
      x.delivered = (a.y & 1) != 0;  // bit 0 delivered, bits 2-3 the drop's netem::DropWhy
      x.why = drop_cause(netem::DropWhy((a.y >> 2) & 3));
    } else if (a.kind == mrtb_dds_ACT_MOVE) {
      x.kind = RtAction::Kind::Move;
      x.to = Cell{a.x, a.y};
    } else {
      throw WorldFailure("agent " + robot_name(rep.robot) + ": unknown action kind " + std::to_string(a.kind));
    }
    s.actions.push_back(x);
  }
  return s;
}

// Checks and applies one report (RealtimeReferee), logging the collisions it found.
void World::rt_apply(RealtimeReferee& ref, const Rep& rep, bool is_step) {
  const size_t seen = ref.collisions().size();
  try {
    ref.apply(rt_step(rep), double(mono_ns() - rt_t0_) / (rt_scale_ * 1e9), is_step);
  } catch (const RealtimeViolation& e) {
    throw WorldFailure(e.what());
  }
  for (size_t i = seen; i < ref.collisions().size(); ++i) {
    const CollisionEvent& c = ref.collisions()[i];
    log_->warn("collision at t = {}: robots {} and {} in ({}, {}){}", c.t, robot_name(c.a), robot_name(c.b), c.cell.x,
               c.cell.y, c.swap ? " (swapping cells)" : "");
  }
  for (const auto& a : rep.actions)
    if (a.kind == mrtb_dds_ACT_MOVE) log_truth_.moves.push_back(MoveRecord{rep.robot, Cell{a.x, a.y}, a.t});
}

void World::run_realtime() {
  if (engine_->done()) return;  // failed before its start (begin_agents)
  rt_ended_ = false;
  RealtimeReferee ref(*engine_, sink_);
  ref.scale = rt_scale_;
  try {
    // Time 0 a little in the future, so every agent has its START before it.
    rt_t0_ = mono_ns() + 100000000 + int64_t(n_) * 10000000;
    for (int r = 0; r < n_; ++r) command(r, cmd::Start{sink_ != nullptr, rt_t0_});
    std::vector<Rep> started;
    for (int r = 0; r < n_; ++r)
      started.push_back(expect(r, mrtb_dds_REP_STARTED, 0, progress_timeout_ns() + (rt_t0_ - mono_ns())));
    t_started_ = mono_ns();
    for (int r = 0; r < n_; ++r) rt_apply(ref, started[size_t(r)], false);  // robot ID order, time 0
    std::vector<std::optional<double>> queued(static_cast<size_t>(n_));
    while (!rt_ended_) {
      // The robot whose next report is the earliest possible one (queued or promised).
      for (int r = 0; r < n_; ++r) {
        auto& q = reps_by_robot_[size_t(r)];
        queued[size_t(r)] = q.empty() ? std::nullopt : std::optional<double>(q.front().t_sim);
      }
      const int cand = ref.next_robot(queued);
      auto& q = reps_by_robot_[size_t(cand)];
      if (q.empty()) {
        // Wait for it: its step is due at its promised time; it is silent after the progress floor beyond that.
        const double best = ref.promised(cand);
        const int64_t due_wall = rt_t0_ + int64_t(best * rt_scale_ * 1e9);
        const int64_t t_wait = mono_ns(), stalled_before = stalls_.stalled_ns(t_wait);
        const int64_t due = std::max(due_wall, t_wait) + progress_floor_ns_;
        for (;;) {
          take_all();
          if (!q.empty()) break;
          check_liveliness();
          const int64_t now = mono_ns();
          const int64_t deadline = due + (stalls_.stalled_ns(now) - stalled_before);  // our own stalls do not count
          if (now >= deadline) {
            silent_ = cand;
            char b[160];
            std::snprintf(b, sizeof b, " within %.3g s of its step due at t = %.6g s (simulated)",
                          double(progress_floor_ns_) / 1e9, best);
            throw WorldFailure("agent " + robot_name(cand) + " (process " + agent_process_name(cand) +
                               ") is silent: no report" + b);
          }
          dds_waitset_wait(ws_, nullptr, 0, std::min<int64_t>(deadline - now, 100000000));
        }
        continue;
      }
      Rep rep = std::move(q.front());
      q.pop_front();
      if (rep.kind == mrtb_dds_REP_ERROR) throw WorldFailure(rep.error);  // the shell's own exception text
      if (rep.kind != mrtb_dds_REP_STEP)
        throw WorldFailure("agent " + robot_name(cand) + ": unexpected report kind " + std::to_string(rep.kind));
      rt_apply(ref, rep, true);
      if (sink_) {  // the agent's step details (asked for in START), at the step's time
        if (!rep.detail) throw WorldFailure("agent " + robot_name(cand) + ": step report without the step details");
        check_detail(cand, *rep.detail);
        rep.detail->t = rep.t_sim;
        sink_->step(*rep.detail);
      }
      if (ref.ended()) rt_end(ref.ended()->first, ref.ended()->second);
    }
  } catch (const WorldFailure& e) {
    log_->error("trial failed: {}", e.what());
    rt_end(TrialStatus::Error, e.what());
  }
  rt_events_ = ref.events();
  rt_clock_ = ref.clock();
  rt_bus_ = ref.bus();
  t_end_ = mono_ns();
  if (sink_) sink_->end(EndEvent{rt_clock_, rt_events_, status_name(engine_->status()), engine_->error()});
  log_->info("mission ended (real time, scale {}): {} after {} events, clock {}, {} collisions, {:.1f} ms", rt_scale_,
             status_name(engine_->status()), rt_events_, rt_clock_, engine_->collisions().size(), (t_end_ - t_started_) / 1e6);
}

void World::realtime_outcome(TrialOutcome& out, std::vector<double> lateness_ms, std::vector<double> latency,
                             const std::vector<DeliverySample>& deliveries, long long delivered) {
  out.events = rt_events_;
  out.clock = rt_clock_;
  out.bus = rt_bus_;
  out.rng_draws = 0;
  RealtimeFigures f;
  f.scale = rt_scale_;
  f.latency_ms_p50 = realtime_quantile(latency, 0.5);
  f.latency_ms_p99 = realtime_quantile(latency, 0.99);
  f.delivered_samples = long(delivered);
  const auto& sh = spec_.shell;
  f.min_interval_s = std::max(1e-3, std::min({spec_.scheduler.async_min_delay_s, sh.turn_quarter_s,
                                              sh.collision_intent_settle_s, sh.replan_delay_s, sh.no_goal_delay_s}));
  f.min_delay_s = smallest_emulated_delay(spec_.channel.delay);
  // Delivery per link: late past the tolerance, the pooled lateness over every link.
  f.links = link_deliveries(deliveries, n_, f.scale, f.late_tolerance_ms());
  f.late_samples = 0;
  for (const LinkDelivery& l : f.links) f.late_samples += l.late;
  std::vector<double> due_ms;
  due_ms.reserve(deliveries.size());
  for (const DeliverySample& d : deliveries) due_ms.push_back(d.lateness_s * f.scale * 1e3);
  f.delivery_lateness_ms_p99 = realtime_quantile(due_ms, 0.99);
  // Lateness in wall ms, and as a share of the shortest step interval at the scale (the interval the
  // verdict's timer criterion names): never against the interval a timer slept, which can be ~0.
  f.lateness_ms_p99 = realtime_quantile(lateness_ms, 0.99);
  const double interval_ms = f.min_interval_s * f.scale * 1e3;
  f.lateness_p50 = realtime_quantile(lateness_ms, 0.5) / interval_ms;
  f.lateness_p99 = f.lateness_ms_p99 / interval_ms;
  f.lateness_max = (lateness_ms.empty() ? 0.0 : *std::max_element(lateness_ms.begin(), lateness_ms.end())) / interval_ms;
  out.realtime = f;
}

}  // namespace mrtb::dds
