#include "mrtb/agent/agent.hpp"

#include <unistd.h>

#include <cstdlib>

#include "mrtb/robot/allocator.hpp"
#include "mrtb/sim/tables.hpp"

namespace mrtb::dds {

// `session_id` tags the endpoints (ready barrier) and is the run id until the first begin_trial.
Agent::Agent(int robots, int rid, uint64_t session_id, int domain, std::shared_ptr<spdlog::logger> log,
             double sample_timeout_s, double idle_timeout_s, TrialLoader load, std::string log_name)
    : robots_(robots),
      rid_(rid),
      session_id_(session_id),
      run_id_(session_id),
      log_(std::move(log)),
      sample_timeout_ns_(int64_t(sample_timeout_s * 1e9)),
      idle_timeout_s_(idle_timeout_s),
      idle_timeout_ns_(kForever),
      session_load_(std::move(load)),
      log_name_(std::move(log_name)) {
  t_start_ = mono_ns();
  pp_ = check(dds_create_participant(dds_domainid_t(domain), nullptr, nullptr), "create participant");
  t_participant_ = mono_ns();
  const std::string me = endpoint_tag(session_id_, agent_name(rid_));
  t_data_ = check(dds_create_topic(pp_, &mrtb_dds_DataMsg_desc, kDataTopic, nullptr, nullptr), "data topic");
  t_cmd_ = check(dds_create_topic(pp_, &mrtb_dds_Command_desc, kCmdTopic, nullptr, nullptr), "cmd topic");
  t_rep_ = check(dds_create_topic(pp_, &mrtb_dds_Report_desc, kReportTopic, nullptr, nullptr), "report topic");
  // The reliable writers fail a write at once while their history is full (max_blocking_time 0;
  // reliable_write tries again, from the main thread when the loop runs on the receive thread).
  dds_qos_t* dq = data_qos(me);
  dds_qos_t* dwq = dds_create_qos();
  dds_copy_qos(dwq, dq);
  dds_qset_reliability(dwq, DDS_RELIABILITY_RELIABLE, 0);
  w_data_ = check(dds_create_writer(pp_, t_data_, dwq, nullptr), "data writer");
  dds_delete_qos(dwq);
  r_data_ = check(dds_create_reader(pp_, t_data_, dq, nullptr), "data reader");
  dds_delete_qos(dq);
  dds_qos_t* cq = control_qos(me);
  dds_qos_t* sq = dds_create_qos();
  dds_qset_partition1(sq, cmd_partition(rid_).c_str());
  dds_entity_t sub = check(dds_create_subscriber(pp_, sq, nullptr), "cmd subscriber");
  dds_delete_qos(sq);
  r_cmd_ = check(dds_create_reader(sub, t_cmd_, cq, nullptr), "cmd reader");
  t_nudge_ = check(dds_create_topic(pp_, &mrtb_dds_Nudge_desc, kNudgeTopic, nullptr, nullptr), "nudge topic");
  dds_qos_t* nq = nudge_qos(me);
  r_nudge_ = check(dds_create_reader(sub, t_nudge_, nq, nullptr), "nudge reader");
  dds_delete_qos(nq);
  // The retry paths: copies of the world's commands and of the peers' samples for us (our partition),
  // our reports' copies to the world, and our samples' copies to each peer (the peer's partition).
  t_cmd_retry_ = check(dds_create_topic(pp_, &mrtb_dds_Command_desc, kCmdRetryTopic, nullptr, nullptr), "topic");
  t_rep_retry_ = check(dds_create_topic(pp_, &mrtb_dds_Report_desc, kReportRetryTopic, nullptr, nullptr), "topic");
  t_data_retry_ = check(dds_create_topic(pp_, &mrtb_dds_DataMsg_desc, kDataRetryTopic, nullptr, nullptr), "topic");
  dds_qos_t* xq = retry_qos(me);
  r_cmd_retry_ = check(dds_create_reader(sub, t_cmd_retry_, xq, nullptr), "cmd retry reader");
  r_data_retry_ = check(dds_create_reader(sub, t_data_retry_, xq, nullptr), "data retry reader");
  rep_writers_.what = "write report";
  rep_writers_.retry = check(dds_create_writer(pp_, t_rep_retry_, xq, nullptr), "report retry writer");
  w_data_retry_.assign(size_t(robots_), 0);
  for (int j = 0; j < robots_; ++j) {
    if (j == rid_) continue;
    dds_qos_t* pq = dds_create_qos();
    dds_qset_partition1(pq, cmd_partition(j).c_str());
    dds_entity_t pub = check(dds_create_publisher(pp_, pq, nullptr), "data retry publisher");
    dds_delete_qos(pq);
    w_data_retry_[size_t(j)] = check(dds_create_writer(pub, t_data_retry_, xq, nullptr), "data retry writer");
  }
  dds_delete_qos(xq);
  dds_qos_t* rq = dds_create_qos();  // the report writer announces our liveliness to the world
  dds_copy_qos(rq, cq);
  dds_qset_liveliness(rq, DDS_LIVELINESS_AUTOMATIC, kLivelinessLeaseNs);
  dds_qset_reliability(rq, DDS_RELIABILITY_RELIABLE, 0);
  rep_writers_.reliable = check(dds_create_writer(pp_, t_rep_, rq, nullptr), "report writer");
  dds_delete_qos(rq);
  dds_delete_qos(cq);
  rexmit_.add_writer(w_data_);
  rexmit_.add_writer(rep_writers_.reliable);
  // Idle, the agent waits on commands only (data samples pile up in the keep-all reader and are taken
  // at the next wake); waiting for an announced sample, it waits on the data reader.
  ws_cmd_ = check(dds_create_waitset(pp_), "waitset");
  ws_data_ = check(dds_create_waitset(pp_), "waitset");
  rc_data_ = check(dds_create_readcondition(r_data_, DDS_ANY_STATE), "data readcondition");
  rc_cmd_ = check(dds_create_readcondition(r_cmd_, DDS_ANY_STATE), "cmd readcondition");
  attach(ws_data_, rc_data_, 1);
  attach(ws_cmd_, rc_cmd_, 2);
  // A nudge (World::nudge) is served whatever the agent waits for.
  rc_nudge_cmd_ = check(dds_create_readcondition(r_nudge_, DDS_ANY_STATE), "nudge readcondition");
  rc_nudge_data_ = check(dds_create_readcondition(r_nudge_, DDS_ANY_STATE), "nudge readcondition");
  attach(ws_cmd_, rc_nudge_cmd_, 3);
  attach(ws_data_, rc_nudge_data_, 3);
  rc_cmd_retry_ = check(dds_create_readcondition(r_cmd_retry_, DDS_ANY_STATE), "cmd retry readcondition");
  rc_data_retry_ = check(dds_create_readcondition(r_data_retry_, DDS_ANY_STATE), "data retry readcondition");
  attach(ws_cmd_, rc_cmd_retry_, 4);
  attach(ws_data_, rc_data_retry_, 4);
  ws_rt_ = check(dds_create_waitset(pp_), "waitset");  // real time: data and commands
  attach(ws_rt_, rc_data_, 1);
  attach(ws_rt_, rc_cmd_, 2);
}

// Attaches a read condition to a waitset and notes which reader the waitset then waits for (what the
// loop in its fiber is resumed for: Agent::dispatch).
void Agent::attach(dds_entity_t ws, dds_entity_t rc, dds_attach_t tag) {
  check(dds_waitset_attach(ws, rc, tag), "attach");
  waits_.push_back({ws, check(dds_get_parent(rc), "read condition's reader")});
}

// A fresh trial: fresh shell and allocator, empty shim, zero counters (nothing carried over).
void Agent::begin_trial(const TrialSetup& t, uint64_t run_id) {
  const TrialSpec& spec = t.spec;
  if (spec.robots != robots_)
    throw AgentFatal("trial has " + std::to_string(spec.robots) + " robots, the session " + std::to_string(robots_));
  if (run_id_ != session_id_) past_runs_.insert(run_id_);
  spec_ = spec;
  run_id_ = run_id;
  crash_at_ = t.crash_at;
  hang_at_ = t.hang_at;
  shell_.reset();
  shell_ =
      std::make_unique<RobotShell>(rid_, spec.robots, Grid{spec.grid_side}, spec.starts[size_t(rid_)], spec.heading,
                                   spec.scenario.targets, spec.shell, make_allocator(trial_allocator(spec)), this);
  shim_.reset();
  actions_.clear();
  event_ = 0;
  foreign_ = malformed_ = stale_ = nudged_ = 0;
  resent_reports_ = resent_samples_ = 0;
  cmd_dups_at_begin_ = link_.in.duplicates();
  sent_.clear();
  rt_active_ = false;
  rt_lateness_ms_.clear();
  rt_t_sim_ = rt_t_next_ = 0;
  idle_timeout_ns_ = int64_t(idle_timeout_s_ * 1e9);
}

Agent::~Agent() {
  if (pp_ > 0) dds_delete(pp_);
}

// Ready barrier: every endpoint matched with exactly the expected peers (checked by USER_DATA tag).
void Agent::wait_matched(double timeout_s) {
  std::set<std::string> peers, world{endpoint_tag(session_id_, "world")};
  for (int j = 0; j < robots_; ++j)
    if (j != rid_) peers.insert(endpoint_tag(session_id_, agent_name(j)));
  std::vector<MatchWant> wants{{w_data_, true, peers},       {r_data_, false, peers},      {r_cmd_, false, world},
                               {rep_writers_.reliable, true, world}, {r_nudge_, false, world},
                               {r_cmd_retry_, false, world}, {rep_writers_.retry, true, world},
                               {r_data_retry_, false, peers}};
  for (int j = 0; j < robots_; ++j)
    if (j != rid_) wants.push_back({w_data_retry_[size_t(j)], true, {endpoint_tag(session_id_, agent_name(j))}});
  if (!dds::wait_matched(pp_, wants, timeout_s))
    throw AgentFatal("ready barrier: peers not matched within " + std::to_string(timeout_s) + " s");
  t_matched_ = mono_ns();
  log_->info("matched every peer in {:.1f} ms after start", (t_matched_ - t_start_) / 1e6);
  report(mrtb_dds_REP_READY, 0);
}

// A test hook fires (the description's test_hooks): the teardown tests' crashed or hung agent.
void Agent::fault_if_hooked(long long event) {
  if (event == crash_at_) {
    log_->error("test hook: crash at event {}: aborting", crash_at_);
    log_->flush();
    std::abort();
  }
  if (event == hang_at_) {
    log_->error("test hook: hang at event {}: hanging", hang_at_);
    log_->flush();
    for (;;) pause();
  }
}

void Agent::serve() {
  for (;;) {
    Command c = next_cmd();
    if (auto* start = std::get_if<cmd::Start>(&c.body)) {
      details_ = start->details;
      if (rt_scale_ > 0) {  // real time: our own clock until the world's STOP (left in the queue)
        run_realtime(*start);
        continue;
      }
      shell_->start();
      report(mrtb_dds_REP_STARTED, 0);
    } else if (auto* w = std::get_if<cmd::Wake>(&c.body)) {
      fault_if_hooked(w->event);
      event_ = w->event;
      try {
        int64_t deadline = 0;  // for the sample awaited (await_sample)
        shim_.wake(
            w->deliver, w->drop, [&](int s, uint32_t q) { await_sample(s, q, deadline); },
            [&](Message&& m) {
              deadline = 0;
              shell_->deliver(std::move(m));
            });
        StepResult r = shell_->step(w->clock);
        report(mrtb_dds_REP_STEP, w->event, &r);
      } catch (const AgentFatal&) {
        throw;
      } catch (const std::exception& e) {  // a simulation error: the world fails the trial with it
        log_->error("event {}: {}", w->event, e.what());
        actions_.clear();
        report(mrtb_dds_REP_ERROR, w->event, nullptr, e.what());
      }
    } else if (auto* b = std::get_if<cmd::Begin>(&c.body)) {
      stats_dir_ = b->trial_dir;
      begin_trial(session_load_(b->trial_dir), c.run_id);
      log_->info("trial of run {}: trial {} seed {}", run_id_hex(run_id_), spec_.scenario.trial_id, spec_.seed);
      report(mrtb_dds_REP_BEGUN, 0);
    } else if (std::holds_alternative<cmd::Stop>(c.body)) {
      // The statistics file first: once the counters are reported the trial may end and its folder
      // go (a finished campaign run's work folder), and a folder that is gone stays gone.
      if (!stats_dir_.empty()) {
        try {
          write_file_atomic(stats_dir_ + "/" + log_name_ + ".transport.yaml", rexmit_.take_yaml(), kScratch);
        } catch (const std::exception& e) {
          log_->warn("no transport statistics: {}", e.what());
        }
      }
      report(mrtb_dds_REP_COUNTERS, event_);
      log_->info(
          "stop: {} samples held at the end, {} discarded, {} foreign, {} malformed, {} of earlier trials, {} nudges "
          "({} reports and {} samples re-sent), {} duplicates ({} commands, {} samples); command loop {}",
          shim_.held(), shim_.discarded(), foreign_, malformed_, stale_, nudged_, resent_reports_, resent_samples_,
          link_.in.duplicates() - cmd_dups_at_begin_ + shim_.duplicates(), link_.in.duplicates() - cmd_dups_at_begin_,
          shim_.duplicates(), fiber_ ? "in a fiber on the receive thread" : "on the main thread");
      log_->flush();
      idle_timeout_ns_ = kForever;  // the next BEGIN or QUIT comes when the orchestrator says
    } else if (std::holds_alternative<cmd::Quit>(c.body)) {
      report(mrtb_dds_REP_BYE, event_);
      await_fin();
      return;
    } else {
      log_->warn("unexpected command {} ignored", command_name(c.body));
    }
  }
}

// ---- ShellHost ----
void Agent::publish(const Message& m) {
  to_idl(m, run_id_, out_, scratch_);
  out_.sent_ns = rt_active_ ? mono_ns() : 0;
  reliable_write(w_data_, &out_, "write data");
  if (!rt_active_) sent_.push_back(m);  // for re-sends on the retry path (serve_nudge)
  if (copies_.on() && !rt_active_)  // advisory copies to every peer (flushed with the report)
    for (int j = 0; j < robots_; ++j)
      if (j != rid_) dds_write(w_data_retry_[size_t(j)], &out_);
  mrtb_dds_Action a{};
  a.kind = mrtb_dds_ACT_PUBLISH;
  a.seq = m.seq;
  a.category = uint8_t(m.category());
  a.x = int32_t(payload_bytes(m));  // the message's size for the channel's rate model
  actions_.push_back(a);
}
void Agent::moved(int, Cell pos, double now) {
  mrtb_dds_Action a{};
  a.kind = mrtb_dds_ACT_MOVE;
  a.x = pos.x;
  a.y = pos.y;
  a.t = now;
  actions_.push_back(a);
}
double Agent::backoff_draw(double hi) {
  if (rt_active_) return rt_rng_->uniform(0.0, hi);  // real time: the agent's own stream
  report(mrtb_dds_REP_DRAW, event_, nullptr, "", hi);
  Command c = next_cmd();
  const auto* d = std::get_if<cmd::DrawReply>(&c.body);
  if (!d || d->event != event_)
    throw AgentFatal("expected a draw reply for event " + std::to_string(event_) + ", got " + command_name(c.body) +
                     (d ? " for event " + std::to_string(d->event) : std::string()));
  return d->value;
}

void Agent::report_fatal(const std::string& why) {
  actions_.clear();
  try {
    report(mrtb_dds_REP_ERROR, event_, nullptr, why);
  } catch (...) {}
}

namespace {
template <class Seq, class T>
void point_at(Seq& seq, std::vector<T>& v) {  // an IDL sequence over `v`'s elements (not owned)
  seq._buffer = v.data();
  seq._length = seq._maximum = uint32_t(v.size());
  seq._release = false;
}
}  // namespace

// A report of `kind` (its body: the kind's own fields only; idl/mrtb_types.idl ReportU). `r`: the
// step's result (STEP), `error` (ERROR), `draw_hi` (DRAW). The actions recorded since the last report
// go with STARTED, DRAW and STEP.
void Agent::report(uint8_t kind, long long event, const StepResult* r, const std::string& error, double draw_hi) {
  // Built in the link's kept report (the sample and the storage it points into), so that a retry
  // request re-sends exactly this report, with the same rseq (serve_nudge).
  const uint64_t rseq = link_.out.next_seq();
  SentReport& l = link_.out.last();
  l.rep = mrtb_dds_Report{};
  mrtb_dds_Report& rep = l.rep;
  rep.run_id = run_id_;
  rep.robot = rid_;
  rep.rseq = rseq;
  rep.event = event;
  auto& u = rep.body;
  u._d = kind;
  l.actions.swap(actions_);
  switch (kind) {
    case mrtb_dds_REP_READY:
      u._u.ready.t_participant_ns = t_participant_;
      u._u.ready.t_matched_ns = t_matched_;
      break;
    case mrtb_dds_REP_STARTED:
      point_at(u._u.started.actions, l.actions);
      u._u.started.t_next = rt_active_ ? rt_t_next_ : 0.0;
      break;
    case mrtb_dds_REP_DRAW:
      point_at(u._u.draw.actions, l.actions);
      u._u.draw.draw_hi = draw_hi;
      break;
    case mrtb_dds_REP_STEP: {
      auto& x = u._u.step;
      point_at(x.actions, l.actions);
      if (r) {
        x.reason = uint8_t(r->reason);
        x.moved = r->moved;
        x.time_cost_s = r->time_cost_s;
      }
      if (rt_active_) {
        x.t_sim = rt_t_sim_;
        x.t_next = rt_t_next_;
      }
      l.bundle.clear();
      l.path.clear();
      if (details_ && r && shell_) {
        fill_detail(l.detail, l.bundle, l.path);
        x.detail._buffer = &l.detail;
        x.detail._length = x.detail._maximum = 1;
        x.detail._release = false;
      }
      break;
    }
    case mrtb_dds_REP_COUNTERS: {
      auto& x = u._u.counters;
      if (shell_) to_idl(shell_->counters(), x.counters);
      l.alg = shell_ ? shell_->allocator().name() : std::string();
      x.algorithm = l.alg.data();
      x.foreign_samples = foreign_;
      x.discarded_samples = shim_.discarded();
      x.malformed_samples = malformed_;
      x.retries_served = nudged_;
      x.duplicates = link_.in.duplicates() - cmd_dups_at_begin_ + shim_.duplicates();
      l.lateness_ms.clear();
      l.latency_ms.clear();
      l.delivery_sender.clear();
      l.delivery_delay_s.clear();
      l.delivery_lateness_s.clear();
      if (rt_active_) {
        l.lateness_ms = rt_lateness_ms_;
        l.latency_ms = shim_.latency_ms();
        x.delivered_samples = shim_.delivered();
        for (const auto& d : shim_.deliveries()) {
          l.delivery_sender.push_back(d.sender);
          l.delivery_delay_s.push_back(d.delay);
          l.delivery_lateness_s.push_back(d.lateness);
        }
      }
      point_at(x.lateness_ms, l.lateness_ms);
      point_at(x.latency_ms, l.latency_ms);
      point_at(x.delivery_sender, l.delivery_sender);
      point_at(x.delivery_delay_s, l.delivery_delay_s);
      point_at(x.delivery_lateness_s, l.delivery_lateness_s);
      break;
    }
    case mrtb_dds_REP_ERROR:
      l.error = error;
      u._u.error.error = l.error.data();
      break;
    default: break;  // BEGUN, BYE: no body
  }
  // Writes are batched (Internal/WriteBatch, see write_flushed): the data samples published since the
  // last report leave now (one packet per peer), then the report.
  const bool copies = copies_.on() && !rt_active_;
  dds_write_flush(w_data_);
  if (copies)
    for (int j = 0; j < robots_; ++j)
      if (j != rid_) dds_write_flush(w_data_retry_[size_t(j)]);
  link_.out.write(rep_writers_, copies);
  actions_.clear();
}

// The step's details for the world's event log (only when START asked for them).
void Agent::fill_detail(mrtb_dds_StepDetailT& d, std::vector<mrtb_dds_CellT>& bundle,
                        std::vector<mrtb_dds_CellT>& path) const {
  const RobotState& st = shell_->state();
  d.pos = mrtb_dds_CellT{st.pos.x, st.pos.y};
  d.heading = mrtb_dds_CellT{st.heading.x, st.heading.y};
  d.has_goal = st.current_goal.has_value();
  if (st.current_goal) d.goal = mrtb_dds_CellT{st.current_goal->x, st.current_goal->y};
  for (Cell c : shell_->allocator().bundle()) bundle.push_back(mrtb_dds_CellT{c.x, c.y});
  for (Cell c : shell_->planned_path()) path.push_back(mrtb_dds_CellT{c.x, c.y});
  point_at(d.bundle, bundle);
  point_at(d.path, path);
}

// Takes everything the readers hold: data (both paths) into the shim, commands (both paths) through
// the merge into the queue; serves nudges.
void Agent::take_all() {
  // The world waits overdue for a report: re-send and heartbeat (World::retry).
  take_each<mrtb_dds_Nudge>(r_nudge_, [&](const mrtb_dds_Nudge& s) {
    if (s.run_id == run_id_ && s.robot == rid_) serve_nudge(s);
  });
  for (dds_entity_t rd : {r_data_, r_data_retry_})
    take_each<mrtb_dds_DataMsg>(rd, [&](const mrtb_dds_DataMsg& s) { on_data(s); });
  take_stream<mrtb_dds_Command>(r_cmd_, r_cmd_retry_,
                                [&](const mrtb_dds_Command& s, bool via_copy) { on_command(s, via_copy); });
}

// A retry request (World::retry): re-send our last report if the world still lacks it, or the named
// samples to the awaiting peer, as best-effort copies; and heartbeat the reliable writer, so that it
// retransmits what it lost as well (the next sample on it would wait behind the gap).
void Agent::serve_nudge(const mrtb_dds_Nudge& n) {
  ++nudged_;
  if (n.writers & mrtb_dds_NUDGE_REPORT) {
    if (link_.out.resend_if_lacking(n.rseq, rep_writers_)) ++resent_reports_;
    rep_writers_.heartbeat();
  }
  if ((n.writers & mrtb_dds_NUDGE_DATA) && n.target >= 0 && n.target < robots_ && n.target != rid_) {
    const dds_entity_t w = w_data_retry_[size_t(n.target)];
    mrtb_dds_DataMsg out{};
    std::vector<mrtb_dds_CellT> scratch;
    for (uint32_t k = 0; k < n.seqs._length; ++k) {
      const uint32_t q = n.seqs._buffer[k];
      if (q == 0 || q > sent_.size() || sent_[q - 1].seq != q) continue;
      to_idl(sent_[q - 1], run_id_, out, scratch);
      check(dds_write(w, &out), "write data copy");
      ++resent_samples_;
    }
    dds_write_flush(w);
    dds_assert_liveliness(w_data_);
    dds_write_flush(w_data_);
  }
}

// A command from either path: each cseq once, in the world's order (the link's receiver).
void Agent::on_command(const mrtb_dds_Command& s, bool via_copy) {
  if (s.robot != rid_ && s.robot != -1) return;
  copies_.follow(s.copies && s.run_id == run_id_);  // sticky for the session, like the world's
  std::string why;
  std::optional<Command> c = from_idl(s, why);
  if (!c) log_->warn("command {}: {}", s.cseq, why);  // its place in the stream is kept, it is ignored
  link_.in.push(s.cseq, std::move(c), via_copy, [&](std::optional<Command>&& x) {
    if (x) on_cmd(std::move(*x));
  });
}

void Agent::on_cmd(Command&& c) {
  if (std::holds_alternative<cmd::Begin>(c.body))
    pending_run_ = c.run_id;
  else if (c.run_id != run_id_ && c.run_id != pending_run_) {
    if (past_runs_.count(c.run_id)) return;
    if (foreign_++ < 10) log_->warn("command of another run ({}) ignored", run_id_hex(c.run_id));
    return;
  }
  cmds_.push_back(std::move(c));
}

void Agent::on_data(const mrtb_dds_DataMsg& s) {
  if (s.run_id != run_id_) {
    if (past_runs_.count(s.run_id)) {  // an earlier trial of this session: expected, not an anomaly
      ++stale_;
      return;
    }
    if (foreign_++ < 10) log_->warn("data sample of another run ({}) ignored", run_id_hex(s.run_id));
    return;
  }
  if (!shell_) return;
  std::string why;
  auto m = from_idl(s, spec_.robots, spec_.grid_side, why);
  if (!m) {
    if (malformed_++ < 10) log_->warn("malformed data sample dropped: {}", why);
    return;
  }
  if (m->sender == rid_) return;
  if (rt_active_) {
    rt_on_data(std::move(*m), s.sent_ns, mono_ns());
    return;
  }
  const int sender = m->sender;
  const uint32_t seq = m->seq;
  on_arrival(shim_.arrive(sender, seq, std::move(*m)), sender, seq);
}

// Second copies and samples the world dropped are the shim's counts; a sample held twice is malformed.
void Agent::on_arrival(netem::Arrival a, int sender, uint32_t seq) {
  if (a == netem::Arrival::Clash && malformed_++ < 10) log_->warn("duplicate sample ({}, {}) dropped", sender, seq);
}

// Waits until what `ws` waits for may have arrived, or `deadline`. In the fiber (agent_dispatch.cpp)
// the loop suspends instead, to be resumed by the thread that has its input.
void Agent::wait(dds_entity_t ws, int64_t deadline) {
  const int64_t now = mono_ns();
  if (deadline <= now) return;
  if (fiber_ && fiber_->running_inside()) {
    suspend_until(ws, deadline);
    return;
  }
  dds_waitset_wait(ws, nullptr, 0, deadline - now);
}

Command Agent::next_cmd() {
  const int64_t deadline = mono_ns() + idle_timeout_ns_;
  for (;;) {
    take_all();
    if (!cmds_.empty()) {
      Command c = std::move(cmds_.front());
      cmds_.pop_front();
      return c;
    }
    if (idle_timeout_ns_ < kForever && mono_ns() >= deadline)
      throw AgentFatal("no command from the world for " + std::to_string(idle_timeout_ns_ / 1000000000) + " s");
    wait(ws_cmd_, deadline);
  }
}

// After our BYE (World::quit_agents): serve the world's retry requests (a nudge re-sends the BYE it
// lacks) until its FIN, or until kFinWaitNs pass without a word from it (a lost FIN: the world has our
// BYE, or has given up on us).
void Agent::await_fin() {
  int64_t deadline = mono_ns() + kFinWaitNs;
  for (;;) {
    const long long heard = nudged_ + link_.in.duplicates();
    take_all();
    for (const Command& c : cmds_)
      if (std::holds_alternative<cmd::Fin>(c.body)) return;
    cmds_.clear();
    const int64_t now = mono_ns();
    if (nudged_ + link_.in.duplicates() != heard) deadline = now + kFinWaitNs;
    if (now >= deadline) {
      log_->info("no FIN from the world within {} ms of its last word", kFinWaitNs / 1000000);
      return;
    }
    wait(ws_cmd_, deadline);
  }
}

// The sample (s, q) the world says is delivered now has not reached the shim: takes what the readers
// hold, and waits for DDS to hand it over (`deadline`: 0 until the first wait for this sample).
void Agent::await_sample(int s, uint32_t q, int64_t& deadline) {
  take_all();
  if (shim_.holds(s, q)) return;
  if (!deadline)
    deadline = mono_ns() + sample_timeout_ns_;
  else if (mono_ns() >= deadline)
    throw AgentFatal("sample (" + std::to_string(s) + ", " + std::to_string(q) +
                     ") announced by the world did not arrive within " +
                     std::to_string(sample_timeout_ns_ / 1000000000) + " s");
  wait(ws_data_, deadline);
}

}  // namespace mrtb::dds
