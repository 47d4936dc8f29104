#include "mrtb/sim/trial.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include "mrtb/core/hash.hpp"

namespace mrtb {

const char* status_name(TrialStatus s) {
  switch (s) {
    case TrialStatus::Completed: return "ok";
    case TrialStatus::EventCap: return "event_cap";
    case TrialStatus::Stagnation: return "stagnation";
    case TrialStatus::Error: return "error";
  }
  return "?";
}

BusCounters::BusCounters(int n)
    : robots(n),
      sent_by_robot(size_t(n)),
      core_sent_by_robot(size_t(n)),
      allocation_sent_by_robot(size_t(n)),
      delivered_to(size_t(n)),
      dropped_to(size_t(n)),
      sent_by_category(size_t(kCategoryCount)),
      link_sent(size_t(n * n)),
      link_delivered(size_t(n * n)),
      link_dropped(size_t(n * n)),
      link_bytes(size_t(n * n)),
      link_queue_dropped(size_t(n * n)),
      link_rate_delay_us(size_t(n * n)) {}

TrialEngine::TrialEngine(const TrialSpec& spec)
    : spec_(spec),
      rng_(spec.seed),
      channel_(spec.channel, spec.robots, spec.seed, spec.scenario.trial_id),
      truth_(Grid{spec.grid_side}, spec.scenario.targets, spec.starts),
      watch_(spec.starts, spec.scheduler.async_max_delay_s),
      bus_(spec.robots),
      inboxes_(size_t(spec.robots)),
      dropped_(size_t(spec.robots)),
      last_positions_(spec.starts) {
  if (int(spec.starts.size()) != spec.robots) throw std::invalid_argument("one start cell per robot needed");
  last_completed_ = truth_.completed_count();
}

void TrialEngine::on_publish(const Message& m) {
  Envelope e{m.sender, m.seq, m.category(), std::make_shared<const Message>(m), payload_bytes(m)};
  publish(std::move(e));
}

void TrialEngine::on_publish_meta(int sender, uint32_t seq, Category c, uint32_t bytes) {
  publish(Envelope{sender, seq, c, nullptr, bytes});
}

// model.md §7.2: count, then per receiver in ID order (sender skipped): drop decision unless protected,
// then the delay draw if delivered.
void TrialEngine::publish(Envelope env) {
  const int s = env.sender, n = spec_.robots;
  const int ccat = channel_category(env.category);  // the channel sees a plugin message as its chosen category
  const bool prot = channel_.is_protected(ccat);
  count_publish(bus_, s, env.category, prot, env.bytes);
  // Bandwidth (only when configured): the sender's queue admits the message once, for every receiver,
  // before any loss decision; a tail drop takes no draw.
  double rate_delay = 0.0;
  bool queue_dropped = false;
  if (channel_.rate_limited()) {
    const auto d = channel_.rate_admit(s, clock_, env.bytes, prot);
    if (d)
      rate_delay = *d;
    else
      queue_dropped = true;
  }
  if (sink_) sink_->publish(PublishEvent{s, env.seq, env.category, env.bytes, clock_});
  for (int r = 0; r < n; ++r) {
    if (r == s) continue;
    if (queue_dropped) {
      if (sink_) sink_->fate(FateEvent{s, env.seq, r, false, clock_, DropCause::Queue});
      count_dropped(bus_, s, r);
      bus_.link_queue_dropped[size_t(s * n + r)] += 1;
      if (record_drops_) dropped_[size_t(r)].push_back(env);
      continue;
    }
    if (rate_delay > 0.0) bus_.link_rate_delay_us[size_t(s * n + r)] += std::lround(rate_delay * 1e6);
    netem::LinkEvent ev{s, r, truth_.position(s), truth_.position(r), clock_, ccat, env.seq};
    const bool delivered = prot || channel_.deliver(ev, rng_);
    if (!delivered) {
      if (sink_) {
        sink_->fate(FateEvent{s, env.seq, r, false, clock_, drop_cause(channel_.drop_why(ev))});
      }
      count_dropped(bus_, s, r);
      if (record_drops_) dropped_[size_t(r)].push_back(env);
      continue;
    }
    double delay = rate_delay + channel_.delay(ev, rng_);
    if (sink_) sink_->fate(FateEvent{s, env.seq, r, true, clock_ + delay, DropCause::Model});
    deliveries_.push(Pending{clock_ + delay, ++delivery_seq_, r, env});
  }
}

void count_publish(BusCounters& bus, int s, Category c, bool prot, uint32_t bytes) {
  const int n = bus.robots;
  bus.sent_total += 1;
  bus.sent_by_robot[size_t(s)] += 1;
  bus.sent_by_category[size_t(int(c))] += 1;
  if (prot)
    bus.protected_sent += 1;
  else
    bus.unprotected_sent += 1;
  if (is_allocation(c)) {
    bus.allocation_sent += 1;
    bus.allocation_sent_by_robot[size_t(s)] += 1;
  } else {
    bus.core_sent += 1;
    bus.core_sent_by_robot[size_t(s)] += 1;
  }
  for (int r = 0; r < n; ++r) {
    if (r == s) continue;
    bus.link_bytes[size_t(s * n + r)] += long(bytes);
    bus.link_sent[size_t(s * n + r)] += 1;
  }
}

void count_delivered(BusCounters& bus, int s, int r, bool prot) {
  bus.delivered_total += 1;
  bus.delivered_to[size_t(r)] += 1;
  bus.link_delivered[size_t(s * bus.robots + r)] += 1;
  if (prot)
    bus.protected_delivered += 1;
  else
    bus.unprotected_delivered += 1;
}

void count_dropped(BusCounters& bus, int s, int r) {
  bus.dropped_total += 1;
  bus.dropped_to[size_t(r)] += 1;
  bus.link_dropped[size_t(s * bus.robots + r)] += 1;
}

void TrialEngine::apply_move(int rid, Cell pos, double now, EventSink* sink) {
  MoveEvent e{rid, now, truth_.position(rid), pos, -1, false};
  const size_t seen = collisions_.size();
  watch_.move(rid, e.from, pos, now, truth_.positions(), collisions_);
  const int before = truth_.completed_count();
  if (truth_.apply_move(rid, pos, now))
    for (auto& t : truth_.targets())
      if (t.cell == pos) e.target = t.index;
  e.first_visit = truth_.completed_count() > before;
  if (!sink) return;
  for (size_t i = seen; i < collisions_.size(); ++i) sink->collision(collisions_[i]);
  sink->move(e);
}

double TrialEngine::backoff_draw(double hi) { return rng_.uniform(0.0, hi); }

void TrialEngine::schedule_initial_wakes() {
  for (int i = 0; i < spec_.robots; ++i) wakes_.push(Wake{initial_wake(spec_.scheduler, rng_), long(i), i});
  wake_seq_ = spec_.robots;
}

bool TrialEngine::next_event(int& rid, double& clock) {
  if (ended_ || wakes_.empty()) return false;
  Wake w = wakes_.top();
  wakes_.pop();
  clock_ = w.time;
  if (sink_) sink_->wake(WakeEvent{w.rid, clock_});
  while (!deliveries_.empty() && deliveries_.top().time <= clock_ + 1e-12) {
    const Pending& p = deliveries_.top();
    const int r = p.receiver;
    count_delivered(bus_, p.env.sender, r, channel_.is_protected(channel_category(p.env.category)));
    inboxes_[size_t(r)].push_back(p.env);
    deliveries_.pop();
  }
  rid = w.rid;
  clock = clock_;
  return true;
}

double TrialEngine::interval_for(const StepResult& r) { return step_interval(spec_.shell, spec_.scheduler, r, rng_); }

double step_interval(const ShellConfig& sh, const SchedulerConfig& sc, const StepResult& r, PyRandom& rng) {
  switch (r.reason) {
    case StepReason::Turn: return std::max(sh.turn_quarter_s, 1e-3);
    case StepReason::IntentSync: return std::max(sh.collision_intent_settle_s, 1e-3);
    case StepReason::PathFailed: return std::max(sh.replan_delay_s, 1e-3);
    case StepReason::NoGoal:
    case StepReason::Idle: return std::max(sh.no_goal_delay_s, 1e-3);
    default: break;
  }
  if (r.moved) {
    double jitter = rng.uniform(-sc.async_step_jitter_s, sc.async_step_jitter_s);
    return std::max(1e-3,
                    std::min(sc.async_max_delay_s, std::max(sc.async_min_delay_s, sc.async_step_mean_s + jitter)));
  }
  return std::max(r.time_cost_s, 1e-3);
}

double initial_wake(const SchedulerConfig& sc, PyRandom& rng) {
  const double span = sc.async_step_mean_s * std::max(0.0, sc.async_initial_spread_s);
  return span != 0.0 ? rng.uniform(0.0, span) : 0.0;
}

uint64_t realtime_agent_seed(uint64_t trial_seed, int rid) {
  return splitmix64(splitmix64(trial_seed) ^ (0x7274616765ull + uint64_t(uint32_t(rid))));  // "rtage" + id
}

double smallest_emulated_delay(const netem::DelayConfig& c) {
  switch (c.kind) {
    case netem::DelayKind::Fixed: return std::max(0.0, c.mean_s);
    case netem::DelayKind::Uniform: return std::max(0.0, c.mean_s - c.jitter_s);
    case netem::DelayKind::Normal: return c.jitter_s > 0 ? 0.0 : std::max(0.0, c.mean_s);
  }
  return 0.0;
}

double realtime_quantile(std::vector<double>& v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[size_t(std::llround(p * double(v.size() - 1)))];
}

std::vector<LinkDelivery> link_deliveries(const std::vector<DeliverySample>& samples, int robots, double scale,
                                          double tolerance_ms) {
  const size_t n = size_t(std::max(0, robots));
  std::vector<std::vector<double>> lateness(n * n);
  std::vector<LinkDelivery> per(n * n);
  std::vector<double> emulated(n * n, 0.0), achieved(n * n, 0.0);
  for (const DeliverySample& x : samples) {
    if (x.sender < 0 || x.receiver < 0 || size_t(x.sender) >= n || size_t(x.receiver) >= n || x.sender == x.receiver)
      continue;
    const size_t li = size_t(x.sender) * n + size_t(x.receiver);
    LinkDelivery& l = per[li];
    const double ms = x.lateness_s * scale * 1e3;
    const double got = x.delay_s + std::max(0.0, x.lateness_s);  // held until due, or handed over at arrival
    ++l.samples;
    if (ms > tolerance_ms) ++l.late;
    lateness[li].push_back(ms);
    emulated[li] += x.delay_s;
    achieved[li] += got;
    l.achieved_delay_s_max = l.samples == 1 ? got : std::max(l.achieved_delay_s_max, got);
  }
  std::vector<LinkDelivery> out;
  for (size_t s = 0; s < n; ++s)
    for (size_t r = 0; r < n; ++r) {
      if (s == r) continue;
      const size_t li = s * n + r;
      LinkDelivery l = per[li];
      l.sender = int(s);
      l.receiver = int(r);
      if (l.samples > 0) {
        std::vector<double>& v = lateness[li];
        l.lateness_ms_p50 = realtime_quantile(v, 0.5);
        l.lateness_ms_p99 = realtime_quantile(v, 0.99);
        l.lateness_ms_max = v.back();  // sorted by the quantiles
        l.emulated_delay_s_mean = emulated[li] / double(l.samples);
        l.achieved_delay_s_mean = achieved[li] / double(l.samples);
      }
      out.push_back(l);
    }
  return out;
}

const LinkDelivery* RealtimeFigures::worst_link() const {
  const LinkDelivery* w = nullptr;
  for (const LinkDelivery& l : links)
    if (l.samples > 0 && (!w || l.lateness_ms_p99 > w->lateness_ms_p99)) w = &l;
  return w;
}

std::string RealtimeCheck::text() const {
  char buf[160];
  std::snprintf(buf, sizeof buf, "%s %.4g %s %s bound %.4g %s", name, value, unit, value <= bound ? "<=" : ">", bound,
                unit);
  return buf;
}

std::string RealtimeVerdict::reason() const {
  std::string r;
  for (auto& c : checks)
    if (!c.held()) r += (r.empty() ? "" : "; ") + c.text();
  return r;
}

const RealtimeCheck& RealtimeVerdict::worst() const {
  size_t w = 0;
  for (size_t i = 1; i < checks.size(); ++i)
    if (checks[i].ratio() > checks[w].ratio()) w = i;
  return checks[w];
}

RealtimeVerdict realtime_verdict(const RealtimeFigures& f) {
  RealtimeVerdict v;
  const bool delays = f.min_delay_s > 0;
  RealtimeCheck timer;
  timer.name = "timer lateness p99";
  timer.key = "timer";
  timer.unit = "ms";
  timer.value = f.lateness_ms_p99;
  timer.bound = RealtimeFigures::kKeepUpFraction * f.min_interval_s * f.scale * 1e3;
  RealtimeCheck late;
  late.name = "late samples";
  late.key = "late";
  late.unit = "%";
  // No sample delivered: none late (0 %); late samples without a delivered one are all late (100 %).
  late.value = f.delivered_samples > 0 ? 100.0 * double(f.late_samples) / double(f.delivered_samples)
                                       : (f.late_samples > 0 ? 100.0 : 0.0);
  late.bound = 100.0 * RealtimeVerdict::kLateFraction;
  RealtimeCheck lat;
  lat.name = "DDS latency p99";
  lat.key = "latency";
  lat.unit = "ms";
  lat.applies = delays;
  lat.value = f.latency_ms_p99;
  lat.bound = RealtimeVerdict::kLatencyFraction * f.min_delay_s * f.scale * 1e3;
  v.checks = {timer, late, lat};
  for (auto& c : v.checks) v.held = v.held && c.held();
  return v;
}

std::vector<MissedCriterion> parse_realtime_reason(const std::string& reason) {
  std::vector<MissedCriterion> out;
  size_t a = 0;
  while (a < reason.size()) {
    size_t b = reason.find("; ", a);
    if (b == std::string::npos) b = reason.size();
    const std::string seg = reason.substr(a, b - a);
    a = b + 2;
    // "<name> <value> <unit> > bound <bound> <unit>"
    const size_t gt = seg.find(" > bound ");
    if (gt == std::string::npos) continue;
    const std::string left = seg.substr(0, gt);
    const size_t u = left.rfind(' ');
    if (u == std::string::npos) continue;
    const size_t v = left.rfind(' ', u - 1);
    if (v == std::string::npos || u == 0) continue;
    char* end = nullptr;
    const std::string vs = left.substr(v + 1, u - v - 1), bs = seg.substr(gt + 9);
    MissedCriterion m;
    m.value = std::strtod(vs.c_str(), &end);
    if (end == vs.c_str()) continue;
    m.bound = std::strtod(bs.c_str(), &end);
    if (end == bs.c_str()) continue;
    m.name = left.substr(0, v);
    m.text = seg;
    out.push_back(std::move(m));
  }
  return out;
}

void RealtimeSummary::add(const std::string& trial, const std::string& verdict, const std::string& reason) {
  if (verdict.empty()) return;
  ++trials;
  if (verdict == "held") {
    ++held;
    return;
  }
  for (auto& m : parse_realtime_reason(reason)) {
    auto it = std::find_if(missed_on.begin(), missed_on.end(), [&](auto& p) { return p.first == m.name; });
    if (it == missed_on.end())
      missed_on.emplace_back(m.name, 1);
    else
      ++it->second;
    const double r = m.bound > 0 ? m.value / m.bound : 1e300;
    if (r > worst_ratio) {
      worst_ratio = r;
      worst = trial + ": " + m.text;
    }
  }
}

std::string RealtimeSummary::line(const char* policy) const {
  std::string s = "realtime: " + std::to_string(held) + " of " + std::to_string(trials) + " trials held (policy " +
                  policy + ")";
  if (!missed_on.empty()) {
    s += "; missed on:";
    for (size_t i = 0; i < missed_on.size(); ++i)
      s += (i ? ", " : " ") + missed_on[i].first + " " + std::to_string(missed_on[i].second);
  }
  if (!worst.empty()) s += "; worst: " + worst;
  return s;
}

const char* realtime_policy_name(RealtimePolicy p) {
  switch (p) {
    case RealtimePolicy::Record: return "record";
    case RealtimePolicy::Fail: return "fail";
    case RealtimePolicy::Retry: return "retry";
  }
  return "?";
}

std::string parse_realtime_policy(const std::string& s, RealtimePolicy& p) {
  for (RealtimePolicy q : {RealtimePolicy::Record, RealtimePolicy::Fail, RealtimePolicy::Retry})
    if (s == realtime_policy_name(q)) {
      p = q;
      return "";
    }
  return "must be record, fail or retry (got '" + s + "')";
}

bool fail_missed_realtime(TrialOutcome& out, const std::string& why) {
  if (!out.realtime || out.status != TrialStatus::Completed) return false;
  const RealtimeVerdict v = realtime_verdict(*out.realtime);
  if (v.held) return false;
  out.status = TrialStatus::Error;
  out.error = "realtime missed (" + why + "): " + v.reason();
  return true;
}

void TrialEngine::fail(TrialStatus s, const std::string& why) {
  ended_ = true;
  status_ = s;
  error_ = why;
}

bool TrialEngine::finish_step(int rid, const StepResult& r) {
  events_ += 1;
  if (truth_.all_completed()) {
    ended_ = true;
    status_ = TrialStatus::Completed;
    return false;
  }
  // Stagnation: (completed targets, every robot's position) unchanged after an event.
  const auto& pos = truth_.positions();
  if (truth_.completed_count() == last_completed_ && pos == last_positions_) {
    stagnant_ += 1;
  } else {
    stagnant_ = 0;
    last_completed_ = truth_.completed_count();
    last_positions_ = pos;
  }
  if (stagnant_ >= spec_.caps.max_stagnant_events) {
    fail(TrialStatus::Stagnation, "no progress for " + std::to_string(stagnant_) + " events");
    return false;
  }
  if (events_ >= spec_.caps.max_events) {
    fail(TrialStatus::EventCap, "event cap " + std::to_string(spec_.caps.max_events) + " reached");
    return false;
  }
  wakes_.push(Wake{clock_ + interval_for(r), ++wake_seq_, rid});
  return true;
}

namespace {
class InprocHost final : public ShellHost {
 public:
  explicit InprocHost(TrialEngine& e) : e_(e) {}
  void publish(const Message& m) override { e_.on_publish(m); }
  void moved(int rid, Cell pos, double now) override { e_.on_move(rid, pos, now); }
  double backoff_draw(double hi) override { return e_.backoff_draw(hi); }

 private:
  TrialEngine& e_;
};
}  // namespace

bool EventCursor::next(int& rid, double& clock) {
  if (!e_.done() && e_.next_event(rid, clock)) return true;
  return ended();
}

bool EventCursor::finish(int rid, const StepResult& r) {
  e_.inbox(rid).clear();
  e_.dropped(rid).clear();
  return e_.finish_step(rid, r) || ended();
}

bool EventCursor::ended() {
  if (!e_.done()) e_.fail(TrialStatus::Error, "wake queue ran empty before the mission ended");
  return false;
}

void run_event_loop(TrialEngine& engine, const StepFn& step) {
  EventCursor cursor(engine);
  int rid;
  double clock;
  while (cursor.next(rid, clock))
    if (!cursor.finish(rid, step(rid, clock, engine.inbox(rid)))) break;
}

TrialOutcome assemble_outcome(TrialEngine& engine, std::vector<ShellCounters> shell, std::string algorithm) {
  TrialOutcome out;
  out.status = engine.status();
  out.error = engine.error();
  out.events = engine.events();
  out.clock = engine.clock();
  out.truth = engine.truth();
  out.bus = engine.bus();
  out.rng_draws = engine.rng_draws();
  out.collisions = long(engine.collisions().size());
  out.channel_trace = engine.channel().take_trace();
  out.shell = std::move(shell);
  out.algorithm = std::move(algorithm);
  if (EventSink* s = engine.event_sink()) s->end(EndEvent{out.clock, out.events, status_name(out.status), out.error});
  return out;
}

DropCause drop_cause(netem::DropWhy why) {
  switch (why) {
    case netem::DropWhy::Partition: return DropCause::Partition;
    case netem::DropWhy::Blackout: return DropCause::Blackout;
    case netem::DropWhy::Model: break;
  }
  return DropCause::Model;
}

AllocatorConfig trial_allocator(const TrialSpec& spec) {
  AllocatorConfig a = spec.allocator;
  a.trial_seed = spec.seed;
  return a;
}

StepEvent step_event(const RobotShell& shell, double t, const StepResult& r) {
  const RobotState& st = shell.state();
  StepEvent e;
  e.robot = st.rid;
  e.t = t;
  e.pos = st.pos;
  e.heading = st.heading;
  e.reason = r.reason;
  e.moved = r.moved;
  e.goal = st.current_goal;
  e.bundle = shell.allocator().bundle();
  e.path = shell.planned_path();
  return e;
}

TrialOutcome run_trial_inproc(const TrialSpec& spec, EventSink* sink) {
  TrialEngine engine(spec);
  engine.set_event_sink(sink);
  InprocHost host(engine);
  std::vector<std::unique_ptr<RobotShell>> robots;
  std::string algorithm;
  const AllocatorConfig alloc = trial_allocator(spec);
  try {
    for (int i = 0; i < spec.robots; ++i)
      robots.push_back(std::make_unique<RobotShell>(i, spec.robots, Grid{spec.grid_side}, spec.starts[size_t(i)],
                                                    spec.heading, spec.scenario.targets, spec.shell,
                                                    make_allocator(alloc), &host));
    algorithm = robots.empty() ? "" : robots[0]->allocator().name();
    for (auto& r : robots) r->start();
    engine.schedule_initial_wakes();
    run_event_loop(engine, [&](int rid, double clock, std::vector<Envelope>& inbox) {
      auto& robot = *robots[size_t(rid)];
      for (auto& env : inbox) robot.deliver(*env.msg);
      const StepResult res = robot.step(clock);
      if (sink) sink->step(step_event(robot, clock, res));
      return res;
    });
  } catch (const std::exception& ex) {
    engine.fail(TrialStatus::Error, ex.what());
  }
  std::vector<ShellCounters> shell;
  for (auto& r : robots) shell.push_back(r->counters());
  return assemble_outcome(engine, std::move(shell), std::move(algorithm));
}

}  // namespace mrtb
