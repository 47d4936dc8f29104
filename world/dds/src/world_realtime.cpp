// The world's real-time mode (testbed.clock realtime; docs/testbed.md "Real time"). The agents run on
// their own clocks (simulated time = wall time since the trial's time 0 / scale, CLOCK_MONOTONIC of the
// one host) and report every step; the world owns grid truth. It merges the agents' step reports in
// simulated-time order — every report carries the step's time and the agent's next step time, a
// promise that nothing of that agent comes earlier — so truth, first completions, credit and
// collisions are applied in time order whatever order DDS delivers the reports in.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "mrtb/dds/world.hpp"

namespace mrtb::dds {

namespace {
double quantile(std::vector<double>& v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[size_t(std::llround(p * double(v.size() - 1)))];
}
}  // namespace

void World::rt_end(TrialStatus s, const std::string& why) {
  rt_ended_ = true;
  if (s != TrialStatus::Completed) engine_->fail(s, why);
}

void World::run_realtime() {
  if (engine_->done()) return;  // failed before its start (begin_agents)
  rt_ended_ = false;
  rt_events_ = rt_collisions_ = 0;
  rt_clock_ = rt_progress_t_ = 0;
  rt_bus_ = BusCounters(n_);
  rt_horizon_.assign(size_t(n_), 0.0);
  rt_last_move_t_.assign(size_t(n_), -1e300);
  rt_prev_cell_ = spec_.starts;
  rt_progress_completed_ = engine_->truth().completed_count();
  rt_progress_pos_ = engine_->truth().positions();
  const auto& sc = spec_.scheduler;
  // Stagnation in simulated time: the simulated span of max_stagnant_events events at the mean step.
  const double stagnation_s = double(spec_.caps.max_stagnant_events) * sc.async_step_mean_s / double(n_);
  try {
    // Time 0 a little in the future, so every agent has its START before it.
    rt_t0_ = mono_ns() + 100000000 + int64_t(n_) * 10000000;
    for (int r = 0; r < n_; ++r) command(r, mrtb_dds_CMD_START, sink_ ? 1 : 0, 0.0, double(rt_t0_));  // 1: details
    std::vector<Rep> started;
    for (int r = 0; r < n_; ++r)
      started.push_back(expect(r, mrtb_dds_REP_STARTED, 0, progress_timeout_ns() + (rt_t0_ - mono_ns())));
    t_started_ = mono_ns();
    for (int r = 0; r < n_; ++r) rt_apply(started[size_t(r)]);  // robot ID order, time 0
    while (!rt_ended_) {
      // The robot whose next report is the earliest possible one (queued or promised).
      int cand = -1;
      double best = 0;
      for (int r = 0; r < n_; ++r) {
        auto& q = reps_by_robot_[size_t(r)];
        const double t = q.empty() ? rt_horizon_[size_t(r)] : q.front().t_sim;
        if (cand < 0 || t < best) cand = r, best = t;
      }
      auto& q = reps_by_robot_[size_t(cand)];
      if (q.empty()) {
        // Wait for it: its step is due at `best`; it is silent after the progress floor beyond that.
        const int64_t due_wall = rt_t0_ + int64_t(best * rt_scale_ * 1e9);
        const int64_t deadline = std::max(due_wall, mono_ns()) + progress_floor_ns_;
        for (;;) {
          take_all();
          if (!q.empty()) break;
          check_liveliness(cand);
          const int64_t now = mono_ns();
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
      rt_apply(rep);
      rt_events_ += 1;
      rt_clock_ = rep.t_sim;
      if (sink_) {  // the agent's step details (asked for in START), at the step's time
        if (!rep.detail) throw WorldFailure("agent " + robot_name(cand) + ": step report without the step details");
        check_detail(cand, *rep.detail);
        rep.detail->t = rep.t_sim;
        sink_->step(*rep.detail);
      }
      const WorldTruth& tr = engine_->truth();
      if (tr.all_completed()) {
        rt_end(TrialStatus::Completed, "");
        break;
      }
      if (tr.completed_count() != rt_progress_completed_ || tr.positions() != rt_progress_pos_) {
        rt_progress_completed_ = tr.completed_count();
        rt_progress_pos_ = tr.positions();
        rt_progress_t_ = rep.t_sim;
      } else if (rep.t_sim - rt_progress_t_ >= stagnation_s) {
        char b[120];
        std::snprintf(b, sizeof b, "no progress for %.6g simulated s", rep.t_sim - rt_progress_t_);
        rt_end(TrialStatus::Stagnation, b);
        break;
      }
      if (rt_events_ >= spec_.caps.max_events) {
        rt_end(TrialStatus::EventCap, "event cap " + std::to_string(spec_.caps.max_events) + " reached");
        break;
      }
    }
  } catch (const WorldFailure& e) {
    log_->error("trial failed: {}", e.what());
    rt_end(TrialStatus::Error, e.what());
  }
  t_end_ = mono_ns();
  if (sink_) sink_->end(EndEvent{rt_clock_, rt_events_, status_name(engine_->status()), engine_->error()});
  log_->info("mission ended (real time, scale {}): {} after {} events, clock {}, {} collisions, {:.1f} ms", rt_scale_,
             status_name(engine_->status()), rt_events_, rt_clock_, rt_collisions_, (t_end_ - t_started_) / 1e6);
}

// One report's actions in the order the agent made them, checked against world truth.
void World::rt_apply(const Rep& rep) {
  const int rid = rep.robot;
  const std::string who = "agent " + robot_name(rid);
  const double t = rep.t_sim;
  if (t + 1e-9 < rt_horizon_[size_t(rid)])
    throw WorldFailure(who + ": step at t = " + std::to_string(t) + " before its announced next step " +
                       std::to_string(rt_horizon_[size_t(rid)]));
  if (!(rep.t_next > t)) throw WorldFailure(who + ": next step time not after the step's time");
  // Timing consistent with the scale: a step is not reported before its wall time (tolerance 1 ms).
  const double now_sim = double(mono_ns() - rt_t0_) / (rt_scale_ * 1e9);
  if (t > now_sim + 1e-3 / rt_scale_)
    throw WorldFailure(who + ": step at t = " + std::to_string(t) + " reported at t = " + std::to_string(now_sim) +
                       " (from the future: clocks not consistent with the scale)");
  rt_horizon_[size_t(rid)] = rep.t_next;
  const Grid grid{spec_.grid_side};
  for (auto& a : rep.actions) {
    if (a.kind == mrtb_dds_ACT_PUBLISH) {
      if (a.category >= kCategoryCount) throw WorldFailure(who + ": malformed publish action (category)");
      if (a.seq != next_seq_[size_t(rid)])
        throw WorldFailure(who + ": publish seq " + std::to_string(a.seq) + ", expected " +
                           std::to_string(next_seq_[size_t(rid)]));
      ++next_seq_[size_t(rid)];
      if (a.x <= 0) throw WorldFailure(who + ": malformed publish action (size)");
      const Category c = Category(a.category);
      count_publish(rt_bus_, rid, c, engine_->channel().is_protected(channel_category(c)), uint32_t(a.x));
      if (sink_) sink_->publish(PublishEvent{rid, a.seq, c, uint32_t(a.x), t});
    } else if (a.kind == mrtb_dds_ACT_FATE) {
      const int s = a.x;
      if (s < 0 || s >= n_ || s == rid || a.category >= kCategoryCount)
        throw WorldFailure(who + ": malformed fate action");
      const bool delivered = (a.y & 1) != 0;
      const Category c = Category(a.category);
      const bool prot = engine_->channel().is_protected(channel_category(c));
      if (!delivered && prot)  // control of the shim: a protected category is never subject to loss
        throw WorldFailure(who + ": reports a dropped sample of protected category " +
                           netem::category_label(channel_category(c)));
      if (delivered)
        count_delivered(rt_bus_, s, rid, prot);
      else
        count_dropped(rt_bus_, s, rid);
      if (sink_)
        sink_->fate(FateEvent{s, a.seq, rid, delivered, a.t,
                              delivered ? DropCause::Model : drop_cause(netem::DropWhy((a.y >> 2) & 3))});
    } else if (a.kind == mrtb_dds_ACT_MOVE) {
      const Cell to{a.x, a.y};
      const Cell from = engine_->truth().position(rid);
      if (!grid.in_bounds(to)) throw WorldFailure(who + ": move off the grid");
      if (manhattan(from, to) != 1)
        throw WorldFailure(who + ": move from (" + std::to_string(from.x) + ", " + std::to_string(from.y) + ") to (" +
                           std::to_string(to.x) + ", " + std::to_string(to.y) + ") is not to an adjacent cell");
      if (std::fabs(a.t - t) > 1e-9) throw WorldFailure(who + ": move time differs from its step's time");
      if (t - rt_last_move_t_[size_t(rid)] < spec_.scheduler.async_min_delay_s - 1e-6)
        throw WorldFailure(who + ": two moves " + std::to_string(t - rt_last_move_t_[size_t(rid)]) +
                           " simulated s apart (the scheduler's minimum is " +
                           std::to_string(spec_.scheduler.async_min_delay_s) + " s)");
      // Collisions: another robot in the cell now; a swap when it has just come from ours.
      for (int o = 0; o < n_; ++o) {
        if (o == rid || engine_->truth().position(o) != to) continue;
        const bool swap =
            rt_prev_cell_[size_t(o)] == from && t - rt_last_move_t_[size_t(o)] < spec_.scheduler.async_max_delay_s;
        ++rt_collisions_;
        log_->warn("collision at t = {}: robots {} and {} in ({}, {}){}", t, robot_name(rid), robot_name(o), to.x, to.y,
                   swap ? " (swapping cells)" : "");
        if (sink_) sink_->collision(CollisionEvent{t, rid, o, to, swap});
      }
      const MoveEvent moved = engine_->apply_move_event(rid, to, t);  // the engine has no sink in real time
      log_truth_.moves.push_back(MoveRecord{rid, to, t});
      rt_prev_cell_[size_t(rid)] = from;
      rt_last_move_t_[size_t(rid)] = t;
      if (sink_) sink_->move(moved);
    } else {
      throw WorldFailure(who + ": unknown action kind " + std::to_string(a.kind));
    }
  }
}

void World::realtime_outcome(TrialOutcome& out, std::vector<double> lateness, std::vector<double> lateness_ms,
                             std::vector<double> latency, long long late) {
  out.events = rt_events_;
  out.clock = rt_clock_;
  out.bus = rt_bus_;
  out.rng_draws = 0;
  RealtimeFigures f;
  f.scale = rt_scale_;
  f.lateness_p50 = quantile(lateness, 0.5);
  f.lateness_p99 = quantile(lateness, 0.99);
  f.lateness_max = lateness.empty() ? 0.0 : lateness.back();
  f.lateness_ms_p99 = quantile(lateness_ms, 0.99);
  f.latency_ms_p50 = quantile(latency, 0.5);
  f.latency_ms_p99 = quantile(latency, 0.99);
  f.late_samples = long(late);
  f.collisions = rt_collisions_;
  const auto& sh = spec_.shell;
  f.min_interval_s = std::max(1e-3, std::min({spec_.scheduler.async_min_delay_s, sh.turn_quarter_s,
                                              sh.collision_intent_settle_s, sh.replan_delay_s, sh.no_goal_delay_s}));
  out.realtime = f;
}

}  // namespace mrtb::dds
