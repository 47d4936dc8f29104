#include "mrtb/sim/realtime_referee.hpp"

#include <cmath>
#include <cstdio>

#include "mrtb/core/cell.hpp"

namespace mrtb {

namespace {
std::string cell_text(Cell c) { return "(" + std::to_string(c.x) + ", " + std::to_string(c.y) + ")"; }
}  // namespace

RealtimeReferee::RealtimeReferee(TrialEngine& engine, EventSink* sink)
    : e_(engine),
      sink_(sink),
      spec_(engine.spec()),
      n_(engine.spec().robots),
      bus_(engine.spec().robots),
      horizon_(size_t(n_), 0.0),
      last_move_t_(size_t(n_), -1e300),
      next_seq_(size_t(n_), 1),
      // Stagnation in simulated time: the simulated span of max_stagnant_events events at the mean step.
      stagnation_s_(double(engine.spec().caps.max_stagnant_events) * engine.spec().scheduler.async_step_mean_s /
                    double(engine.spec().robots)),
      progress_completed_(engine.truth().completed_count()),
      progress_pos_(engine.truth().positions()) {}

int RealtimeReferee::next_robot(const std::vector<std::optional<double>>& queued) const {
  int cand = -1;
  double best = 0;
  for (int r = 0; r < n_; ++r) {
    const auto& q = queued[size_t(r)];
    const double t = q ? *q : horizon_[size_t(r)];
    if (cand < 0 || t < best) cand = r, best = t;
  }
  return cand;
}

void RealtimeReferee::apply(const RtStep& s, double now_sim, bool is_step) {
  const int rid = s.robot;
  if (rid < 0 || rid >= n_) throw RealtimeViolation("report of unknown robot " + std::to_string(rid));
  const std::string who = "agent " + robot_name(rid);
  const double t = s.t_sim;
  if (end_) throw RealtimeViolation(who + ": report after the trial ended");
  if (t + 1e-9 < horizon_[size_t(rid)])
    throw RealtimeViolation(who + ": step at t = " + std::to_string(t) + " before its announced next step " +
                            std::to_string(horizon_[size_t(rid)]));
  if (!(s.t_next > t)) throw RealtimeViolation(who + ": next step time not after the step's time");
  // Timing consistent with the scale: a step is not reported before its wall time (tolerance 1 ms).
  if (t > now_sim + kFutureToleranceWallS / scale)
    throw RealtimeViolation(who + ": step at t = " + std::to_string(t) + " reported at t = " + std::to_string(now_sim) +
                            " (from the future: clocks not consistent with the scale)");
  horizon_[size_t(rid)] = s.t_next;
  const Grid grid{spec_.grid_side};
  for (const RtAction& a : s.actions) {
    switch (a.kind) {
      case RtAction::Kind::Publish: {
        if (int(a.category) >= kCategoryCount) throw RealtimeViolation(who + ": malformed publish action (category)");
        if (a.seq != next_seq_[size_t(rid)])
          throw RealtimeViolation(who + ": publish seq " + std::to_string(a.seq) + ", expected " +
                                  std::to_string(next_seq_[size_t(rid)]));
        ++next_seq_[size_t(rid)];
        if (a.bytes == 0) throw RealtimeViolation(who + ": malformed publish action (size)");
        count_publish(bus_, rid, a.category, e_.channel().is_protected(channel_category(a.category)), a.bytes);
        if (sink_) sink_->publish(PublishEvent{rid, a.seq, a.category, a.bytes, t});
        break;
      }
      case RtAction::Kind::Fate: {
        const int snd = a.sender;
        if (snd < 0 || snd >= n_ || snd == rid || int(a.category) >= kCategoryCount)
          throw RealtimeViolation(who + ": malformed fate action");
        const bool prot = e_.channel().is_protected(channel_category(a.category));
        if (!a.delivered && prot)  // control of the shim: a protected category is never subject to loss
          throw RealtimeViolation(who + ": reports a dropped sample of protected category " +
                                  netem::category_label(channel_category(a.category)));
        if (a.delivered)
          count_delivered(bus_, snd, rid, prot);
        else
          count_dropped(bus_, snd, rid);
        if (sink_) sink_->fate(FateEvent{snd, a.seq, rid, a.delivered, a.t, a.delivered ? DropCause::Model : a.why});
        break;
      }
      case RtAction::Kind::Move: {
        const Cell to = a.to;
        const Cell from = e_.truth().position(rid);
        if (!grid.in_bounds(to)) throw RealtimeViolation(who + ": move off the grid");
        if (manhattan(from, to) != 1)
          throw RealtimeViolation(who + ": move from " + cell_text(from) + " to " + cell_text(to) +
                                  " is not to an adjacent cell");
        if (std::fabs(a.t - t) > 1e-9) throw RealtimeViolation(who + ": move time differs from its step's time");
        if (t - last_move_t_[size_t(rid)] < spec_.scheduler.async_min_delay_s - 1e-6)
          throw RealtimeViolation(who + ": two moves " + std::to_string(t - last_move_t_[size_t(rid)]) +
                                  " simulated s apart (the scheduler's minimum is " +
                                  std::to_string(spec_.scheduler.async_min_delay_s) + " s)");
        // Collisions are the engine's rule for every move (CollisionWatch), reported before the move.
        e_.apply_move(rid, to, t, sink_);
        last_move_t_[size_t(rid)] = t;
        break;
      }
    }
  }
  if (is_step) after_step(t);
}

// Counts the event and ends the trial when every target is done, on stagnation, or at the event cap.
void RealtimeReferee::after_step(double t) {
  events_ += 1;
  clock_ = t;
  const WorldTruth& tr = e_.truth();
  if (tr.all_completed()) {
    end_.emplace(TrialStatus::Completed, "");
    return;
  }
  if (tr.completed_count() != progress_completed_ || tr.positions() != progress_pos_) {
    progress_completed_ = tr.completed_count();
    progress_pos_ = tr.positions();
    progress_t_ = t;
  } else if (t - progress_t_ >= stagnation_s_) {
    char b[120];
    std::snprintf(b, sizeof b, "no progress for %.6g simulated s", t - progress_t_);
    end_.emplace(TrialStatus::Stagnation, b);
    return;
  }
  if (events_ >= spec_.caps.max_events)
    end_.emplace(TrialStatus::EventCap, "event cap " + std::to_string(spec_.caps.max_events) + " reached");
}

}  // namespace mrtb
