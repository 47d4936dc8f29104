// The agent's real-time clock (testbed.clock realtime; docs/testbed.md "Real time"): the same Agent,
// RobotShell and allocator as in virtual time, driven by the agent's own timer instead of the world's
// WAKE commands. The netem shim (mrtb/netem/netem_shim.hpp) decides every arriving sample with the
// channel model (local, counter-based decisions: a fate does not depend on arrival order) and holds a
// delivered sample until its due time (publish time + drawn delay, simulated seconds); every other
// draw comes from the agent's own stream (realtime_agent_seed), so timing is the only source of
// run-to-run variation.
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <optional>

#include "mrtb/agent/agent.hpp"

namespace mrtb::dds {

double Agent::rt_now() const { return double(mono_ns() - rt_t0_) / (rt_scale_ * 1e9); }

void Agent::run_realtime(const cmd::Start& start) {
  shim_.start_realtime(spec_.channel, robots_, rid_, spec_.seed, spec_.scenario.trial_id);
  rt_rng_ = std::make_unique<PyRandom>(realtime_agent_seed(spec_.seed, rid_));
  rt_t0_ = start.t0_ns;
  rt_active_ = true;
  auto stop_pending = [&] {
    for (auto& c : cmds_)
      if (std::holds_alternative<cmd::Stop>(c.body) || std::holds_alternative<cmd::Quit>(c.body)) return true;
    return false;
  };
  // Sleeps until simulated time `t` (monotonic clock), taking samples and commands as they arrive
  // (the latency figure is stamped at the take). False when the world's STOP came first.
  auto sleep_until = [&](double t) {
    const int64_t at = rt_t0_ + int64_t(t * rt_scale_ * 1e9);
    for (;;) {
      take_all();
      if (stop_pending()) return false;
      const int64_t now = mono_ns();
      if (now >= at) return true;
      wait(ws_rt_, at);
    }
  };
  auto wait_for_stop = [&] {
    while (!stop_pending()) {
      take_all();
      if (!stop_pending()) wait(ws_rt_, mono_ns() + 100000000);
    }
  };
  if (!sleep_until(0.0)) return;
  rt_t_sim_ = 0.0;
  double due = initial_wake(spec_.scheduler, *rt_rng_);
  rt_t_next_ = due;
  try {
    shell_->start();
  } catch (const std::exception& e) {
    log_->error("start: {}", e.what());
    actions_.clear();
    report(mrtb_dds_REP_ERROR, 0, nullptr, e.what());
    wait_for_stop();
    return;
  }
  report(mrtb_dds_REP_STARTED, 0);
  long long step_no = 0;
  for (;;) {
    if (!sleep_until(due)) return;
    const double now = std::max(rt_now(), due);
    rt_lateness_ms_.push_back((now - due) * rt_scale_ * 1e3);
    event_ = ++step_no;
    fault_if_hooked(step_no);
    rt_t_sim_ = now;
    StepResult r;
    try {
      rt_release(now);
      r = shell_->step(now);
    } catch (const AgentFatal&) {
      throw;
    } catch (const std::exception& e) {  // a simulation error: the world fails the trial with it
      log_->error("step {}: {}", step_no, e.what());
      actions_.clear();
      report(mrtb_dds_REP_ERROR, step_no, nullptr, e.what());
      wait_for_stop();
      return;
    }
    due = now + step_interval(spec_.shell, spec_.scheduler, r, *rt_rng_);
    rt_t_next_ = due;
    report(mrtb_dds_REP_STEP, step_no, &r);
  }
}

// A sample DDS delivered: decided now by the shim (local decisions), held until its due time if
// delivered; a drop goes to the event log with its reason.
void Agent::rt_on_data(Message&& m, int64_t sent_ns, int64_t arrival_ns) {
  const int s = m.sender;
  const uint32_t q = m.seq;
  const Category cat = m.category();
  const double sent_at = m.sent_at;
  const double arrival = double(arrival_ns - rt_t0_) / (rt_scale_ * 1e9);
  std::optional<double> latency_ms;
  if (sent_ns > 0) latency_ms = double(arrival_ns - sent_ns) / 1e6;
  const auto r = shim_.arrive_realtime(s, q, channel_category(cat), sent_at, arrival, latency_ms, std::move(m));
  on_arrival(r.what, s, q);
  if (r.what != netem::Arrival::Discarded) return;
  mrtb_dds_Action a{};
  a.kind = mrtb_dds_ACT_FATE;
  a.x = s;
  a.seq = q;
  a.category = uint8_t(cat);
  a.y = int32_t(r.why) << 2;  // why, for the event log (no draw)
  a.t = arrival;
  actions_.push_back(a);
}

// Hands every held sample due by `now` to the shell, in (due, sender, seq) order.
void Agent::rt_release(double now) {
  shim_.release_due(now, [&](Message&& msg, const netem::NetemShim<Message>::Released& h) {
    const Category cat = msg.category();
    shell_->deliver(std::move(msg));
    mrtb_dds_Action a{};
    a.kind = mrtb_dds_ACT_FATE;
    a.x = h.sender;
    a.seq = h.seq;
    a.category = uint8_t(cat);
    a.y = 1;
    a.t = h.due;
    actions_.push_back(a);
  });
}

}  // namespace mrtb::dds
