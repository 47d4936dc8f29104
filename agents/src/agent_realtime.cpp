// The agent's real-time clock (testbed.clock realtime; docs/testbed.md "Real time"): the same Agent,
// RobotShell and allocator as in virtual time, driven by the agent's own timer instead of the world's
// WAKE commands. The shim decides every arriving sample with the channel model (local, counter-based
// decisions: a fate does not depend on arrival order) and holds a delivered sample until its due time
// (publish time + drawn delay, simulated seconds); every other draw comes from the agent's own stream
// (realtime_agent_seed), so timing is the only source of run-to-run variation.
#include <unistd.h>

#include <algorithm>
#include <cstdlib>

#include "mrtb/agent/agent.hpp"

namespace mrtb::dds {

namespace {
uint64_t key_of(int s, uint32_t q) { return (uint64_t(uint32_t(s)) << 32) | q; }
// The channel's local source never draws from the stream it is handed (it only reads its counter).
PyRandom& unused_stream() {
  static thread_local PyRandom r(0);
  return r;
}
}  // namespace

double Agent::rt_now() const { return double(mono_ns() - rt_t0_) / (rt_scale_ * 1e9); }

void Agent::run_realtime(const Cmd& start, long crash_at, long hang_at) {
  netem::ChannelConfig cc = spec_.channel;
  cc.decisions = netem::DecisionSource::Local;
  cc.trace = false;
  rt_channel_ = std::make_unique<netem::Channel>(cc, robots_, spec_.seed, spec_.scenario.trial_id);
  rt_rng_ = std::make_unique<PyRandom>(realtime_agent_seed(spec_.seed, rid_));
  rt_t0_ = int64_t(start.value);
  rt_heap_.clear();
  rt_active_ = true;
  auto stop_pending = [&] {
    for (auto& c : cmds_)
      if (c.kind == mrtb_dds_CMD_STOP || c.kind == mrtb_dds_CMD_QUIT) return true;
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
      dds_waitset_wait(ws_rt_, nullptr, 0, at - now);
    }
  };
  auto wait_for_stop = [&] {
    while (!stop_pending()) {
      take_all();
      if (!stop_pending()) dds_waitset_wait(ws_rt_, nullptr, 0, 100000000);
    }
  };
  if (!sleep_until(0.0)) return;
  rt_t_sim_ = 0.0;
  double due = initial_wake(spec_.scheduler, *rt_rng_), slept = due;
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
    if (slept > 0) rt_lateness_.push_back((now - due) / slept);
    rt_lateness_ms_.push_back((now - due) * rt_scale_ * 1e3);
    event_ = ++step_no;
    if (step_no == crash_at) {
      log_->error("--crash-at-event {}: aborting", crash_at);
      log_->flush();
      std::abort();
    }
    if (step_no == hang_at) {
      log_->error("--hang-at-event {}: hanging", hang_at);
      log_->flush();
      for (;;) pause();
    }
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
    slept = step_interval(spec_.shell, spec_.scheduler, r, *rt_rng_);
    due = now + slept;
    rt_t_next_ = due;
    report(mrtb_dds_REP_STEP, step_no, &r);
  }
}

// A sample DDS delivered: decided now (local decisions), held until its due time if delivered.
void Agent::rt_on_data(Message&& m, int64_t sent_ns, int64_t arrival_ns) {
  const int s = m.sender;
  const uint32_t q = m.seq;
  if (sent_ns > 0) rt_latency_ms_.push_back(double(arrival_ns - sent_ns) / 1e6);
  const uint64_t k = key_of(s, q);
  if (held_.count(k)) {
    if (malformed_++ < 10) log_->warn("duplicate sample ({}, {}) dropped", s, q);
    return;
  }
  const Category cat = m.category();
  const int ccat = channel_category(cat);
  const bool prot = rt_channel_->is_protected(ccat);
  const double arrival = double(arrival_ns - rt_t0_) / (rt_scale_ * 1e9);
  netem::LinkEvent ev{s, rid_, Cell{}, Cell{}, m.sent_at, ccat, q};
  mrtb_dds_Action a{};
  a.kind = mrtb_dds_ACT_FATE;
  a.x = s;
  a.seq = q;
  a.category = uint8_t(cat);
  if (!prot && !rt_channel_->deliver(ev, unused_stream())) {
    ++discarded_;
    a.y = int32_t(rt_channel_->drop_why(ev)) << 2;  // why, for the event log (no draw)
    a.t = arrival;
    actions_.push_back(a);
    return;
  }
  const double due = m.sent_at + rt_channel_->delay(ev, unused_stream());
  const bool late = arrival > due;
  ++rt_delivered_;
  if (late) ++rt_late_;
  held_.emplace(k, std::move(m));
  rt_heap_.push_back(RtHeld{due, s, q, cat, late});
  std::push_heap(rt_heap_.begin(), rt_heap_.end(), std::greater<RtHeld>());
}

// Hands every held sample due by `now` to the shell, in (due, sender, seq) order.
void Agent::rt_release(double now) {
  while (!rt_heap_.empty() && rt_heap_.front().due <= now) {
    std::pop_heap(rt_heap_.begin(), rt_heap_.end(), std::greater<RtHeld>());
    const RtHeld h = rt_heap_.back();
    rt_heap_.pop_back();
    auto it = held_.find(key_of(h.sender, h.seq));
    if (it == held_.end()) continue;
    Message msg = std::move(it->second);
    held_.erase(it);
    shell_->deliver(msg);
    mrtb_dds_Action a{};
    a.kind = mrtb_dds_ACT_FATE;
    a.x = h.sender;
    a.seq = h.seq;
    a.category = uint8_t(h.cat);
    a.y = 1 | (h.late ? 2 : 0);
    a.t = h.due;
    actions_.push_back(a);
  }
}

}  // namespace mrtb::dds
