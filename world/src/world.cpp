#include "mrtb/world/world.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <set>

#include <yaml-cpp/yaml.h>

namespace mrtb::dds {

World::World(int robots, uint64_t session_id, int domain, std::shared_ptr<spdlog::logger> log, double timeout_s,
             double progress_floor_s)
    : n_(robots),
      session_id_(session_id),
      run_id_(session_id),
      log_(std::move(log)),
      timeout_ns_(int64_t(timeout_s * 1e9)),
      progress_floor_ns_(int64_t(progress_floor_s * 1e9)),
      reps_by_robot_(size_t(robots)) {
  t_start_ = mono_ns();
  // MRTB_DDS_DISPATCH=waitset: the event loop on the main thread (for before / after measurements)
  if (const char* d = std::getenv("MRTB_DDS_DISPATCH")) dispatch_receive_ = std::string(d) != "waitset";
  pp_ = check(dds_create_participant(dds_domainid_t(domain), nullptr, nullptr), "create participant");
  t_participant_ = mono_ns();
  const std::string me = endpoint_tag(session_id_, "world");
  t_cmd_ = check(dds_create_topic(pp_, &mrtb_dds_Command_desc, kCmdTopic, nullptr, nullptr), "cmd topic");
  t_rep_ = check(dds_create_topic(pp_, &mrtb_dds_Report_desc, kReportTopic, nullptr, nullptr), "report topic");
  t_out_ = check(dds_create_topic(pp_, &mrtb_dds_Outcome_desc, kOutcomeTopic, nullptr, nullptr), "outcome topic");
  t_nudge_ = check(dds_create_topic(pp_, &mrtb_dds_Nudge_desc, kNudgeTopic, nullptr, nullptr), "nudge topic");
  dds_qos_t* cq = control_qos(me);
  dds_qos_t* nq = nudge_qos(me);
  t_cmd_retry_ = check(dds_create_topic(pp_, &mrtb_dds_Command_desc, kCmdRetryTopic, nullptr, nullptr), "topic");
  t_rep_retry_ = check(dds_create_topic(pp_, &mrtb_dds_Report_desc, kReportRetryTopic, nullptr, nullptr), "topic");
  dds_qos_t* xq = retry_qos(me);
  for (int r = 0; r < n_; ++r) {
    dds_qos_t* pq = dds_create_qos();
    dds_qset_partition1(pq, cmd_partition(r).c_str());
    dds_entity_t pub = check(dds_create_publisher(pp_, pq, nullptr), "cmd publisher");
    dds_delete_qos(pq);
    ControlWriters w;
    w.what = "write command";
    w.reliable = check(dds_create_writer(pub, t_cmd_, cq, nullptr), "cmd writer");
    w_nudge_.push_back(check(dds_create_writer(pub, t_nudge_, nq, nullptr), "nudge writer"));
    w.retry = check(dds_create_writer(pub, t_cmd_retry_, xq, nullptr), "cmd retry writer");
    cmd_writers_.push_back(w);
  }
  dds_delete_qos(nq);
  r_rep_retry_ = check(dds_create_reader(pp_, t_rep_retry_, xq, nullptr), "report retry reader");
  dds_delete_qos(xq);
  links_.resize(size_t(n_));
  r_rep_ = check(dds_create_reader(pp_, t_rep_, cq, nullptr), "report reader");
  w_out_ = check(dds_create_writer(pp_, t_out_, cq, nullptr), "outcome writer");
  dds_delete_qos(cq);
  for (auto& w : cmd_writers_) rexmit_.add_writer(w.reliable);
  rexmit_.add_writer(w_out_);
  ws_ = check(dds_create_waitset(pp_), "waitset");
  rc_rep_ = check(dds_create_readcondition(r_rep_, DDS_ANY_STATE), "readcondition");
  check(dds_waitset_attach(ws_, rc_rep_, 1), "attach");
  rc_rep_retry_ = check(dds_create_readcondition(r_rep_retry_, DDS_ANY_STATE), "readcondition");
  check(dds_waitset_attach(ws_, rc_rep_retry_, 2), "attach");
}
World::~World() {
  if (pp_ > 0) dds_delete(pp_);
}

// A fresh trial: fresh engine and per-trial state, nothing carried over from an earlier trial.
void World::begin_trial(const TrialSpec& spec, uint64_t run_id) {
  if (spec.robots != n_)
    throw WorldFailure("trial has " + std::to_string(spec.robots) + " robots, the session " + std::to_string(n_));
  spec_ = spec;
  run_id_ = run_id;
  engine_.emplace(spec_);
  engine_->set_record_drops(true);
  engine_->set_event_sink(rt_scale_ > 0 ? nullptr : sink_);  // real time reports its events itself
  for (auto& q : reps_by_robot_) q.clear();
  next_seq_.assign(size_t(n_), 1);
  log_truth_ = TruthLog{};
  log_truth_.grid_side = spec.grid_side;
  log_truth_.targets = spec.scenario.targets;
  log_truth_.starts = spec.starts;
  times_.begin_trial(n_);  // the session's loss-free event times stay (the retry rounds' pace)
  silent_ = -1;
  discarded_ = 0;
  foreign_ = 0;
  retries_ = retried_waits_ = retry_recover_ns_ = 0;
  copies_from_event_ = copies_.on() ? 0 : -1;  // copies stay on for the session once transport loss was seen
  rep_dups_at_begin_ = 0;
  for (auto& l : links_) rep_dups_at_begin_ += l.in.duplicates();
  agent_retries_served_ = agent_duplicates_ = 0;
  retry_refs_.clear();
  t_started_ = t_end_ = t_stopped_ = 0;
}

// Every agent builds its fresh shell for the trial (BEGIN -> BEGUN); the per-trial "ready".
void World::begin_agents(const std::string& work_dir) {
  t_begin_ = mono_ns();
  for (int r = 0; r < n_; ++r) command(r, cmd::Begin{work_dir});
  try {
    for (int r = 0; r < n_; ++r) expect(r, mrtb_dds_REP_BEGUN, 0, progress_timeout_ns());
  } catch (const WorldFailure& e) {  // e.g. a silent agent: the trial fails, run() does nothing
    fail_trial(e);
  }
  t_ready_ = mono_ns();
}

// The orderly end: QUIT to every agent, then each one's BYE, awaited with retry rounds (a lost QUIT
// or BYE costs one round instead of the orchestrator's grace period), then FIN, at which the agents
// exit. FIN is not answered: an agent that misses it exits kFinWaitNs after our last word (common.hpp).
// A silent agent is not waited for; one that does not answer within kByeWaitNs is left to the
// orchestrator's teardown.
void World::quit_agents() {
  for (int r = 0; r < n_; ++r)
    if (r != silent_) command(r, cmd::Quit{});
  const int64_t deadline = mono_ns() + kByeWaitNs;
  for (int r = 0; r < n_; ++r) {
    if (r == silent_) continue;
    try {
      Rep rep = wait_report(r, std::max<int64_t>(0, deadline - mono_ns()), -1, true);
      if (rep.kind != mrtb_dds_REP_BYE)
        log_->warn("agent {}: report kind {} instead of BYE after QUIT", robot_name(r), int(rep.kind));
    } catch (const WorldFailure&) {
      log_->warn("agent {}: no BYE within {} ms of QUIT; the orchestrator's teardown ends it", robot_name(r),
                 kByeWaitNs / 1000000);
    }
  }
  for (int r = 0; r < n_; ++r)
    if (r != silent_) command(r, cmd::Fin{});
  // Under transport loss (copies on) FIN goes out twice more, 1 ms apart: nothing answers it.
  for (int k = 0; copies_.on() && k < 2; ++k) {
    ::usleep(1000);
    for (int r = 0; r < n_; ++r)
      if (r != silent_) links_[size_t(r)].out.resend(cmd_writers_[size_t(r)]);
  }
}

// Ready barrier: our endpoints matched every agent's, and every agent reported READY (i.e. its own
// endpoints matched ours and every peer's).
void World::ready(double match_timeout_s) {
  std::set<std::string> all;
  for (int r = 0; r < n_; ++r) all.insert(endpoint_tag(session_id_, agent_name(r)));
  std::vector<MatchWant> wants{{r_rep_, false, all}, {r_rep_retry_, false, all}};
  for (int r = 0; r < n_; ++r) {
    wants.push_back({cmd_writers_[size_t(r)].reliable, true, {endpoint_tag(session_id_, agent_name(r))}});
    wants.push_back({w_nudge_[size_t(r)], true, {endpoint_tag(session_id_, agent_name(r))}});
    wants.push_back({cmd_writers_[size_t(r)].retry, true, {endpoint_tag(session_id_, agent_name(r))}});
  }
  if (!dds::wait_matched(pp_, wants, match_timeout_s))
    throw WorldFailure("ready barrier: agents not matched within " + std::to_string(match_timeout_s) + " s");
  t_matched_ = mono_ns();
  agent_t_participant_.assign(size_t(n_), 0);
  agent_t_matched_.assign(size_t(n_), 0);
  for (int r = 0; r < n_; ++r) {
    Rep rep = wait_report(r, int64_t(match_timeout_s * 1e9), -1);
    if (rep.kind != mrtb_dds_REP_READY) throw WorldFailure("agent " + robot_name(r) + ": expected READY");
    agent_t_participant_[size_t(r)] = rep.t_participant;
    agent_t_matched_[size_t(r)] = rep.t_matched;
  }
  map_report_writers();
  dds_liveliness_changed_status_t st;
  dds_get_liveliness_changed_status(r_rep_, &st);  // resets the change counts: only later changes count
  t_ready_ = t_begin_ = mono_ns();
  log_->info("all {} agents ready {:.1f} ms after start", n_, (t_ready_ - t_start_) / 1e6);
}

// A step report's details are the agent's word: every cell they name must be on the grid.
void World::check_detail(int rid, const StepEvent& d) const {
  const Grid grid{spec_.grid_side};
  bool on_grid = grid.in_bounds(d.pos) && (!d.goal || grid.in_bounds(*d.goal));
  for (auto& c : d.bundle) on_grid = on_grid && grid.in_bounds(c);
  for (auto& c : d.path) on_grid = on_grid && grid.in_bounds(c);
  if (!on_grid) throw WorldFailure("agent " + robot_name(rid) + ": malformed step details (cell off the grid)");
}

// The trial (model.md §4.1, 2.3): the shared trial loop, each step a WAKE command and the agent's reports.
void World::run() {
  if (engine_->done()) return;  // failed before its start (begin_agents)
  try {
    for (int r = 0; r < n_; ++r) command(r, cmd::Start{sink_ != nullptr, 0});
    std::vector<Rep> started;
    for (int r = 0; r < n_; ++r) started.push_back(expect(r, mrtb_dds_REP_STARTED, 0, progress_timeout_ns()));
    for (int r = 0; r < n_; ++r) apply(started[size_t(r)]);  // robot ID order
    engine_->schedule_initial_wakes();
    t_started_ = mono_ns();
    if (dispatch_receive_) {
      run_dispatched();
    } else {
      run_event_loop(*engine_, [&](int rid, double clock, std::vector<Envelope>& inbox) {
        begin_event(rid, clock, inbox);
        for (;;) {
          Rep rep = wait_report(rid, progress_timeout_ns(), ev_, true);
          if (auto res = event_report(rep)) return *res;
        }
      });
    }
  } catch (const WorldFailure& e) {
    fail_trial(e);
  }
  t_end_ = mono_ns();
  log_->info("mission ended: {} after {} events, clock {}, {:.1f} ms (event loop on the {} thread)",
             status_name(engine_->status()), engine_->events(), engine_->clock(), (t_end_ - t_started_) / 1e6,
             dispatch_receive_ ? "receive" : "main");
}

void World::fail_trial(const WorldFailure& e) {
  log_->error("trial failed: {}", e.what());
  engine_->fail(TrialStatus::Error, e.what());
}

// The event's WAKE: the samples rid delivers (retry_refs_ names them by sender, for a retry round) and
// those it discards.
void World::begin_event(int rid, double clock, const std::vector<Envelope>& inbox) {
  ev_rid_ = rid;
  ev_ = engine_->events() + 1;
  ev_clock_ = clock;
  ev_t0_ = mono_ns();
  retry_refs_.clear();
  for (auto& e : inbox) {
    if (e.sender == rid) continue;
    auto it = std::find_if(retry_refs_.begin(), retry_refs_.end(), [&](auto& p) { return p.first == e.sender; });
    if (it == retry_refs_.end()) it = retry_refs_.insert(retry_refs_.end(), {e.sender, {}});
    it->second.push_back(e.seq);
  }
  wake(rid, ev_, clock, inbox, engine_->dropped(rid));
}

std::optional<StepResult> World::event_report(Rep& rep) {
  const int rid = ev_rid_;
  check_event(rep, ev_);
  if (rep.kind == mrtb_dds_REP_DRAW) {
    retry_refs_.clear();  // the agent delivered its samples before it stepped
    apply(rep);
    double v = engine_->backoff_draw(rep.draw_hi);
    command(rid, cmd::DrawReply{ev_, v});
    return std::nullopt;
  }
  if (rep.kind == mrtb_dds_REP_ERROR) throw WorldFailure(rep.error);  // the shell's own exception text
  if (rep.kind != mrtb_dds_REP_STEP)
    throw WorldFailure("agent " + robot_name(rid) + ": unexpected report kind " + std::to_string(rep.kind));
  apply(rep);
  if (sink_) {
    if (!rep.detail) throw WorldFailure("agent " + robot_name(rid) + ": step report without the step details");
    check_detail(rid, *rep.detail);
    rep.detail->t = ev_clock_;
    sink_->step(*rep.detail);
  }
  times_.note(rid, mono_ns() - ev_t0_);
  retry_refs_.clear();
  return rep.result;
}

// Stop every agent, collect its counters, assemble the outcome. A silent agent (the trial failed
// waiting for it) is not waited for again: its counters stay zero.
TrialOutcome World::finish() {
  retry_refs_.clear();
  for (int r = 0; r < n_; ++r) command(r, cmd::Stop{});
  std::vector<ShellCounters> shell(static_cast<size_t>(n_));
  std::string algorithm;
  std::vector<double> lateness_ms, latency;
  std::vector<DeliverySample> deliveries;
  long long delivered = 0;
  for (int r = 0; r < n_; ++r) {
    if (r == silent_) continue;
    Rep rep;
    for (;;) {
      rep = wait_report(r, int64_t(10e9), -1, true);
      if (rep.kind == mrtb_dds_REP_COUNTERS) break;
      if (rep.kind == mrtb_dds_REP_ERROR)
        throw WorldFailure("agent " + robot_name(r) + " failed at stop: " + rep.error);
    }
    shell[size_t(r)] = rep.counters;
    if (algorithm.empty()) algorithm = rep.algorithm;
    lateness_ms.insert(lateness_ms.end(), rep.lateness_ms.begin(), rep.lateness_ms.end());
    latency.insert(latency.end(), rep.latency_ms.begin(), rep.latency_ms.end());
    deliveries.insert(deliveries.end(), rep.deliveries.begin(), rep.deliveries.end());
    delivered += rep.delivered_samples;
    agent_retries_served_ += rep.retries_served;
    agent_duplicates_ += rep.duplicates;
    if (rep.foreign || rep.malformed)
      log_->warn("agent {}: {} samples of another run, {} malformed samples ignored", robot_name(r), rep.foreign,
                 rep.malformed);
    discarded_ += rep.discarded;
  }
  t_stopped_ = mono_ns();
  TrialOutcome out = assemble_outcome(*engine_, std::move(shell), std::move(algorithm));
  if (rt_scale_ > 0) realtime_outcome(out, std::move(lateness_ms), std::move(latency), deliveries, delivered);
  log_->info("agents stopped; {} samples discarded as dropped by the channel (bus: {} dropped)", discarded_,
             out.bus.dropped_total);
  return out;
}

int64_t World::progress_timeout_ns() const {
  return std::min(timeout_ns_, std::max(progress_floor_ns_, 100 * times_.median()));
}

// Robot of each matched report writer whose USER_DATA names an agent of the session
// ("<session>:agent/NN"); a writer of any other participant (one that joined the domain with the
// session's discovery tag) is not listed.
bool World::map_report_writers() {
  writer_robot_.clear();
  std::vector<dds_instance_handle_t> hs(size_t(4 * n_ + 16));
  const dds_return_t k = dds_get_matched_publications(r_rep_, hs.data(), hs.size());
  if (k < 0) return false;
  for (dds_return_t i = 0; i < k && size_t(i) < hs.size(); ++i) {
    dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(r_rep_, hs[size_t(i)]);
    if (!ep) continue;
    void* ud = nullptr;
    size_t sz = 0;
    if (ep->qos && dds_qget_userdata(ep->qos, &ud, &sz) && ud) {
      const std::string tag(static_cast<const char*>(ud), sz);
      dds_free(ud);
      for (int r = 0; r < n_; ++r)
        if (tag == endpoint_tag(session_id_, agent_name(r))) writer_robot_.emplace_back(hs[size_t(i)], r);
    }
    dds_builtintopic_free_endpoint(ep);
  }
  return true;
}

// DDS liveliness of the agents' report writers: a stopped or vanished agent process loses it within
// its lease (Agent::kLivelinessLeaseNs, the participant lease of the Cyclone config), and the trial
// fails naming it. Only the agents' own writers count, by identity (map_report_writers): a writer
// that is the last one the status names, or an agent that has no matched report writer any more
// (changes between two looks add up, and the status names only the last writer). A loss seen within
// kStallWindowNs of a stall of this process is not counted: when every process of a run stood still
// (a paused or overloaded machine), Cyclone's leases expire on every side, and the participants find
// each other again at their next announcement; the progress timeout still names an agent that stays
// silent.
void World::check_liveliness() {
  dds_liveliness_changed_status_t st;
  if (dds_get_liveliness_changed_status(r_rep_, &st) != DDS_RETCODE_OK) return;
  if (st.alive_count_change >= 0 && st.not_alive_count_change <= 0) return;  // no writer lost liveliness
  if (!map_report_writers()) return;  // an agent's writer found again after a loss has a new handle
  std::vector<char> matched(size_t(n_), 0);
  int who = -1;
  for (auto& [h, robot] : writer_robot_) {
    matched[size_t(robot)] = 1;
    if (h == st.last_publication_handle) who = robot;
  }
  for (int a = 0; a < n_ && who < 0; ++a)
    if (!matched[size_t(a)]) who = a;
  if (who < 0) {
    if (foreign_writers_++ < 10)
      log_->warn(
          "a report writer that is not an agent's (another participant on the domain, with the session's "
          "discovery tag) lost liveliness or left: ignored");
    return;
  }
  const int64_t now = mono_ns(), stall = stalls_.last_stall_end(now);
  if (stall > 0 && now - stall < kStallWindowNs) {
    log_->warn(
        "agent {}'s report writer lost liveliness {:.0f} ms after this process was stalled: not counted "
        "(the progress timeout still applies)",
        robot_name(who), double(now - stall) / 1e6);
    return;
  }
  silent_ = who;
  throw WorldFailure("agent " + robot_name(who) + " (process " + agent_process_name(who) +
                     ") is silent: its DDS report writer lost liveliness (process stopped, hung or gone)");
}

void World::publish_outcome(const TrialOutcome& o, const std::string& text) {
  mrtb_dds_Outcome s{};
  s.run_id = run_id_;
  s.status = int32_t(o.status);
  s.text = const_cast<char*>(text.c_str());  // dds_write copies; the sample does not outlive the call
  dds_write(w_out_, &s);                     // best effort, as before; flushed (Internal/WriteBatch, see write_flushed)
  dds_write_flush(w_out_);
}

std::string World::timing_yaml(int64_t t_outcome) const {
  std::vector<int64_t> r = times_.trial();
  std::sort(r.begin(), r.end());
  auto q = [&](double p) {
    char b[64];
    std::snprintf(b, sizeof b, "%.2f", r.empty() ? 0.0 : double(r[size_t(p * double(r.size() - 1))]) / 1e3);
    return std::string(b);
  };
  YAML::Emitter o;
  o << YAML::BeginMap;
  auto kv = [&](const char* k, long long v) { o << YAML::Key << k << YAML::Value << v; };
  kv("t_start_ns", t_start_);
  kv("t_begin_ns", t_begin_);
  kv("t_participant_ns", t_participant_);
  kv("t_matched_ns", t_matched_);
  kv("t_ready_ns", t_ready_);
  kv("t_started_ns", t_started_);
  kv("t_end_ns", t_end_);
  kv("t_stopped_ns", t_stopped_);
  kv("t_outcome_ns", t_outcome);
  o << YAML::Key << "agent_t_participant_ns" << YAML::Value << YAML::Flow << agent_t_participant_;
  o << YAML::Key << "agent_t_matched_ns" << YAML::Value << YAML::Flow << agent_t_matched_;
  kv("events", (long long)times_.trial().size());
  kv("retries", retries_);
  kv("retried_waits", retried_waits_);
  kv("retry_after_us", (long long)(times_.retry_after(-1) / 1000));
  kv("copies_from_event", copies_from_event_);
  kv("retry_recover_us_mean", retried_waits_ ? (long long)(retry_recover_ns_ / retried_waits_ / 1000) : 0LL);
  kv("duplicate_reports", duplicate_reports());
  kv("agent_retries_served", agent_retries_served_);
  kv("agent_duplicates", agent_duplicates_);
  o << YAML::Key << "event_rtt_us_p50" << YAML::Value << q(0.5);
  o << YAML::Key << "event_rtt_us_p90" << YAML::Value << q(0.9);
  o << YAML::EndMap;
  return std::string(o.c_str()) + "\n";
}










World::Rep World::expect(int r, uint8_t kind, long long ev, int64_t timeout_ns) {
  Rep rep = wait_report(r, timeout_ns, ev, true);
  if (rep.kind == mrtb_dds_REP_ERROR) throw WorldFailure(rep.error);
  if (rep.kind != kind)
    throw WorldFailure("agent " + robot_name(r) + ": unexpected report kind " + std::to_string(rep.kind));
  check_event(rep, ev);
  return rep;
}

void World::check_event(const Rep& rep, long long ev) {
  if (rep.event != ev)
    throw WorldFailure("agent " + robot_name(rep.robot) + ": report for event " + std::to_string(rep.event) +
                       ", expected " + std::to_string(ev));
}

// The step's actions, in the order the shell made them.
void World::apply(const Rep& rep) {
  const int rid = rep.robot;
  for (auto& a : rep.actions) {
    if (a.kind == mrtb_dds_ACT_PUBLISH) {
      if (a.category >= kCategoryCount)
        throw WorldFailure("agent " + robot_name(rid) + ": malformed publish action (category)");
      if (a.seq != next_seq_[size_t(rid)])
        throw WorldFailure("agent " + robot_name(rid) + ": publish seq " + std::to_string(a.seq) + ", expected " +
                           std::to_string(next_seq_[size_t(rid)]));
      ++next_seq_[size_t(rid)];
      if (a.x <= 0) throw WorldFailure("agent " + robot_name(rid) + ": malformed publish action (size)");
      engine_->on_publish_meta(rid, a.seq, Category(a.category), uint32_t(a.x));
    } else if (a.kind == mrtb_dds_ACT_MOVE) {
      Cell c{a.x, a.y};
      if (!Grid{spec_.grid_side}.in_bounds(c)) throw WorldFailure("agent " + robot_name(rid) + ": move off the grid");
      engine_->on_move(rid, c, a.t);
      log_truth_.moves.push_back(MoveRecord{rid, c, a.t});
    } else {
      throw WorldFailure("agent " + robot_name(rid) + ": unknown action kind " + std::to_string(a.kind));
    }
  }
}

}  // namespace mrtb::dds
