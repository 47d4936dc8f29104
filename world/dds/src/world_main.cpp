// mrtb-world: world truth, the virtual clock and the channel decisions of one trial (a TrialEngine, the
// same code the in-process runner drives). In virtual time it is the sequencer: it wakes one robot at
// a time in the scheduler's order, applies the step report's actions (publish metadata, moves, backoff
// draws) to the engine in the order the shell made them, and tells each receiver which samples to
// deliver / discard at its next wake. At the end it stops the agents, collects their counters, and
// writes the outcome (outcome.yaml, atomically) and timing.yaml; it also publishes the outcome.
//
//   mrtb-world --config C --trial T --run-id HEX --domain D --log FILE --outcome FILE [--timing FILE]
#include <filesystem>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <deque>
#include <optional>
#include <spdlog/sinks/stdout_sinks.h>
#include <sys/socket.h>
#include <fcntl.h>
#include <sstream>
#include <cerrno>
#include <fstream>
#include <thread>

#include "mrtb/dds/common.hpp"
#include "mrtb/dds/outcome_io.hpp"
#include "mrtb/dds/trial_files.hpp"
#include "mrtb/sim/tables.hpp"
#include "mrtb/sim/trial.hpp"

using namespace mrtb;
using namespace mrtb::dds;

namespace {

struct Rep {
  int robot = -1;
  uint8_t kind = 0;
  long long event = 0;
  std::vector<mrtb_dds_Action> actions;
  StepResult result;
  double draw_hi = 0;
  ShellCounters counters;
  long long foreign = 0, discarded = 0, malformed = 0, t_participant = 0, t_matched = 0;
  std::string algorithm, error;
};

struct Failure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class World {
 public:
  // `session_id` tags the endpoints (ready barrier) and is the run id until the first begin_trial.
  World(int robots, uint64_t session_id, int domain, std::shared_ptr<spdlog::logger> log, double timeout_s)
      : n_(robots), session_id_(session_id), run_id_(session_id), log_(std::move(log)),
        timeout_ns_(int64_t(timeout_s * 1e9)), reps_by_robot_(size_t(robots)) {
    t_start_ = mono_ns();
    pp_ = check(dds_create_participant(dds_domainid_t(domain), nullptr, nullptr), "create participant");
    t_participant_ = mono_ns();
    const std::string me = endpoint_tag(session_id_, "world");
    t_cmd_ = check(dds_create_topic(pp_, &mrtb_dds_Command_desc, kCmdTopic, nullptr, nullptr), "cmd topic");
    t_rep_ = check(dds_create_topic(pp_, &mrtb_dds_Report_desc, kReportTopic, nullptr, nullptr), "report topic");
    t_out_ = check(dds_create_topic(pp_, &mrtb_dds_Outcome_desc, kOutcomeTopic, nullptr, nullptr), "outcome topic");
    dds_qos_t* cq = control_qos(me);
    for (int r = 0; r < n_; ++r) {
      dds_qos_t* pq = dds_create_qos();
      dds_qset_partition1(pq, cmd_partition(r).c_str());
      dds_entity_t pub = check(dds_create_publisher(pp_, pq, nullptr), "cmd publisher");
      dds_delete_qos(pq);
      w_cmd_.push_back(check(dds_create_writer(pub, t_cmd_, cq, nullptr), "cmd writer"));
    }
    r_rep_ = check(dds_create_reader(pp_, t_rep_, cq, nullptr), "report reader");
    w_out_ = check(dds_create_writer(pp_, t_out_, cq, nullptr), "outcome writer");
    for (auto w : w_cmd_) rexmit_.add_writer(w);
    rexmit_.add_writer(w_out_);
    dds_delete_qos(cq);
    ws_ = check(dds_create_waitset(pp_), "waitset");
    rc_rep_ = check(dds_create_readcondition(r_rep_, DDS_ANY_STATE), "readcondition");
    check(dds_waitset_attach(ws_, rc_rep_, 1), "attach");
  }
  ~World() {
    if (pp_ > 0) dds_delete(pp_);
  }


  // A fresh trial: fresh engine and per-trial state, nothing carried over from an earlier trial.
  void begin_trial(const TrialSpec& spec, uint64_t run_id) {
    if (spec.robots != n_) throw Failure("trial has " + std::to_string(spec.robots) + " robots, the session " + std::to_string(n_));
    spec_ = spec;
    run_id_ = run_id;
    engine_.emplace(spec_);
    engine_->set_record_drops(true);
    for (auto& q : reps_by_robot_) q.clear();
    next_seq_.assign(size_t(n_), 1);
    log_truth_ = TruthLog{};
    log_truth_.grid_side = spec.grid_side;
    log_truth_.targets = spec.scenario.targets;
    log_truth_.starts = spec.starts;
    rtt_ns_.clear();
    rtt_ns_.reserve(1024);
    discarded_ = 0;
    foreign_ = 0;
    t_started_ = t_end_ = t_stopped_ = 0;
  }

  // Session: every agent builds its fresh shell for the trial (BEGIN -> BEGUN); the per-trial "ready".
  void begin_agents(const std::string& work_dir, int crash_agent, long crash_at, int hang_agent, long hang_at) {
    t_begin_ = mono_ns();
    for (int r = 0; r < n_; ++r)
      command(r, mrtb_dds_CMD_BEGIN, r == crash_agent ? crash_at : -1, 0.0, r == hang_agent ? double(hang_at) : -1.0,
              nullptr, nullptr, work_dir.c_str());
    for (int r = 0; r < n_; ++r) expect(r, mrtb_dds_REP_BEGUN, 0);
    t_ready_ = mono_ns();
  }

  void quit_agents() {
    for (int r = 0; r < n_; ++r) command(r, mrtb_dds_CMD_QUIT, 0, 0.0, 0.0);
  }

  // Ready barrier: our endpoints matched every agent's, and every agent reported READY (i.e. its own
  // endpoints matched ours and every peer's).
  void ready(double match_timeout_s) {
    std::set<std::string> all;
    for (int r = 0; r < n_; ++r) all.insert(endpoint_tag(session_id_, agent_name(r)));
    std::vector<MatchWant> wants{{r_rep_, false, all}};
    for (int r = 0; r < n_; ++r) wants.push_back({w_cmd_[size_t(r)], true, {endpoint_tag(session_id_, agent_name(r))}});
    if (!dds::wait_matched(pp_, wants, match_timeout_s))
      throw Failure("ready barrier: agents not matched within " + std::to_string(match_timeout_s) + " s");
    t_matched_ = mono_ns();
    agent_t_participant_.assign(size_t(n_), 0);
    agent_t_matched_.assign(size_t(n_), 0);
    for (int r = 0; r < n_; ++r) {
      Rep rep = wait_report(r, int64_t(match_timeout_s * 1e9));
      if (rep.kind != mrtb_dds_REP_READY) throw Failure("agent " + robot_name(r) + ": expected READY");
      agent_t_participant_[size_t(r)] = rep.t_participant;
      agent_t_matched_[size_t(r)] = rep.t_matched;
    }
    t_ready_ = t_begin_ = mono_ns();
    log_->info("all {} agents ready {:.1f} ms after start", n_, (t_ready_ - t_start_) / 1e6);
  }

  // The trial (spec 2.1, 2.3), in the in-process runner's order.
  void run() {
    try {
      for (int r = 0; r < n_; ++r) command(r, mrtb_dds_CMD_START, 0, 0.0, 0.0);
      std::vector<Rep> started;
      for (int r = 0; r < n_; ++r) started.push_back(expect(r, mrtb_dds_REP_STARTED, 0));
      for (int r = 0; r < n_; ++r) apply(started[size_t(r)]);  // robot ID order
      engine_->schedule_initial_wakes();
      t_started_ = mono_ns();
      int rid;
      double clock;
      while (engine_->next_event(rid, clock)) {
        const long long ev = engine_->events() + 1;
        const int64_t t0 = mono_ns();
        command(rid, mrtb_dds_CMD_WAKE, ev, clock, 0.0, &engine_->inbox(rid), &engine_->dropped(rid));
        engine_->inbox(rid).clear();
        engine_->dropped(rid).clear();
        StepResult res;
        for (;;) {
          Rep rep = wait_report(rid, timeout_ns_);
          check_event(rep, ev);
          if (rep.kind == mrtb_dds_REP_DRAW) {
            apply(rep);
            double v = engine_->backoff_draw(rep.draw_hi);
            command(rid, mrtb_dds_CMD_DRAW_REPLY, ev, clock, v);
            continue;
          }
          if (rep.kind == mrtb_dds_REP_ERROR) throw Failure(rep.error);  // the shell's own exception text
          if (rep.kind != mrtb_dds_REP_STEP) throw Failure("agent " + robot_name(rid) + ": unexpected report kind " + std::to_string(rep.kind));
          apply(rep);
          res = rep.result;
          break;
        }
        rtt_ns_.push_back(mono_ns() - t0);
        if (!engine_->finish_step(rid, res)) break;
      }
      if (!engine_->done()) engine_->fail(TrialStatus::Error, "wake queue ran empty before the mission ended");
    } catch (const Failure& e) {
      log_->error("trial failed: {}", e.what());
      engine_->fail(TrialStatus::Error, e.what());
    }
    t_end_ = mono_ns();
    log_->info("mission ended: {} after {} events, clock {}, {:.1f} ms", status_name(engine_->status()), engine_->events(),
               engine_->clock(), (t_end_ - t_started_) / 1e6);
  }

  // Stop every agent, collect its counters, assemble the outcome.
  TrialOutcome finish(bool quit = true) {
    for (int r = 0; r < n_; ++r) command(r, mrtb_dds_CMD_STOP, engine_->events(), engine_->clock(), 0.0);
    TrialOutcome out;
    for (int r = 0; r < n_; ++r) {
      Rep rep;
      for (;;) {
        rep = wait_report(r, int64_t(10e9));
        if (rep.kind == mrtb_dds_REP_COUNTERS) break;
        if (rep.kind == mrtb_dds_REP_ERROR) throw Failure("agent " + robot_name(r) + " failed at stop: " + rep.error);
      }
      out.shell.push_back(rep.counters);
      if (r == 0) out.algorithm = rep.algorithm;
      if (rep.foreign || rep.malformed)
        log_->warn("agent {}: {} samples of another run, {} malformed samples ignored", robot_name(r), rep.foreign, rep.malformed);
      discarded_ += rep.discarded;
    }
    t_stopped_ = mono_ns();
    if (quit)
      for (int r = 0; r < n_; ++r) command(r, mrtb_dds_CMD_QUIT, engine_->events(), engine_->clock(), 0.0);
    out.status = engine_->status();
    out.error = engine_->error();
    out.events = engine_->events();
    out.clock = engine_->clock();
    out.truth = engine_->truth();
    out.bus = engine_->bus();
    out.rng_draws = engine_->rng_draws();
    out.channel_trace = engine_->channel().take_trace();
    log_->info("agents stopped; {} samples discarded as dropped by the channel (bus: {} dropped)", discarded_,
               out.bus.dropped_total);
    return out;
  }

  void publish_outcome(const TrialOutcome& o, const std::string& text) {
    mrtb_dds_Outcome s{};
    s.run_id = run_id_;
    s.status = int32_t(o.status);
    s.text = const_cast<char*>(text.c_str());  // dds_write copies; the sample does not outlive the call
    dds_write(w_out_, &s);
  }

  const TruthLog& truth_log() const { return log_truth_; }
  std::string take_rexmit_yaml() { return rexmit_.take_yaml(); }

  std::string timing_yaml(int64_t t_outcome) const {
    std::vector<int64_t> r = rtt_ns_;
    std::sort(r.begin(), r.end());
    auto q = [&](double p) { return r.empty() ? 0.0 : r[size_t(p * double(r.size() - 1))] / 1e3; };
    std::string s;
    auto kv = [&](const std::string& k, long long v) { s += k + ": " + std::to_string(v) + "\n"; };
    kv("t_start_ns", t_start_);
    kv("t_begin_ns", t_begin_);
    kv("t_participant_ns", t_participant_);
    kv("t_matched_ns", t_matched_);
    kv("t_ready_ns", t_ready_);
    kv("t_started_ns", t_started_);
    kv("t_end_ns", t_end_);
    kv("t_stopped_ns", t_stopped_);
    kv("t_outcome_ns", t_outcome);
    std::string a = "agent_t_participant_ns: [", b = "agent_t_matched_ns: [";
    for (int i = 0; i < n_; ++i) {
      a += (i ? ", " : "") + std::to_string(agent_t_participant_[size_t(i)]);
      b += (i ? ", " : "") + std::to_string(agent_t_matched_[size_t(i)]);
    }
    s += a + "]\n" + b + "]\n";
    kv("events", (long long)rtt_ns_.size());
    char buf[128];
    std::snprintf(buf, sizeof buf, "event_rtt_us_p50: %.2f\nevent_rtt_us_p90: %.2f\n", q(0.5), q(0.9));
    s += buf;
    return s;
  }

 private:

  void command(int r, uint8_t kind, long long event, double clock, double value,
               const std::vector<Envelope>* deliver = nullptr, const std::vector<Envelope>* drop = nullptr,
               const char* text = "") {
    mrtb_dds_Command c{};
    c.run_id = run_id_;
    c.robot = r;
    c.kind = kind;
    c.event = event;
    c.clock = clock;
    c.value = value;
    refs_a_.clear();
    refs_b_.clear();
    if (deliver)
      for (auto& e : *deliver) refs_a_.push_back(mrtb_dds_Ref{e.sender, e.seq});
    if (drop)
      for (auto& e : *drop) refs_b_.push_back(mrtb_dds_Ref{e.sender, e.seq});
    c.deliver._buffer = refs_a_.data();
    c.deliver._length = c.deliver._maximum = uint32_t(refs_a_.size());
    c.drop._buffer = refs_b_.data();
    c.drop._length = c.drop._maximum = uint32_t(refs_b_.size());
    c.text = const_cast<char*>(text);
    check(dds_write(w_cmd_[size_t(r)], &c), "write command");
  }

  void take_all() {
    void* buf[16];
    dds_sample_info_t info[16];
    for (;;) {
      buf[0] = nullptr;
      dds_return_t n = dds_take(r_rep_, buf, info, 16, 16);
      if (n <= 0) break;
      for (dds_return_t i = 0; i < n; ++i) {
        if (!info[i].valid_data) continue;
        const auto& s = *static_cast<const mrtb_dds_Report*>(buf[i]);
        if (s.run_id != run_id_) {
          if (foreign_++ < 10) log_->warn("report of another run ({}) ignored", run_id_hex(s.run_id));
          continue;
        }
        if (s.robot < 0 || s.robot >= n_) {
          log_->warn("report with robot id {} out of range ignored", s.robot);
          continue;
        }
        Rep r;
        r.robot = s.robot;
        r.actions.reserve(s.actions._length);
        r.kind = s.kind;
        r.event = s.event;
        r.actions.assign(s.actions._buffer, s.actions._buffer + s.actions._length);
        r.result.reason = StepReason(s.reason);
        r.result.moved = s.moved;
        r.result.time_cost_s = s.time_cost_s;
        r.draw_hi = s.draw_hi;
        r.counters = from_idl(s.counters);
        r.foreign = s.foreign_samples;
        r.discarded = s.discarded_samples;
        r.malformed = s.malformed_samples;
        r.t_participant = s.t_participant_ns;
        r.t_matched = s.t_matched_ns;
        r.algorithm = s.algorithm ? s.algorithm : "";
        r.error = s.error ? s.error : "";
        if (r.kind == mrtb_dds_REP_ERROR) log_->error("agent {} reports: {}", robot_name(r.robot), r.error);
        reps_by_robot_[size_t(s.robot)].push_back(std::move(r));
      }
      dds_return_loan(r_rep_, buf, n);
      if (n < 16) break;
    }
  }

  Rep wait_report(int r, int64_t timeout_ns) {
    const int64_t deadline = mono_ns() + timeout_ns;
    auto& q = reps_by_robot_[size_t(r)];
    for (;;) {
      if (!q.empty()) {
        Rep x = std::move(q.front());
        q.pop_front();
        return x;
      }
      take_all();
      if (!q.empty()) continue;
      const int64_t now = mono_ns();
      if (now >= deadline) throw Failure("no report from agent " + robot_name(r) + " within " + std::to_string(timeout_ns / 1000000000) + " s");
      dds_waitset_wait(ws_, nullptr, 0, deadline - now);
    }
  }

  Rep expect(int r, uint8_t kind, long long ev) {
    Rep rep = wait_report(r, timeout_ns_);
    if (rep.kind == mrtb_dds_REP_ERROR) throw Failure(rep.error);
    if (rep.kind != kind) throw Failure("agent " + robot_name(r) + ": unexpected report kind " + std::to_string(rep.kind));
    check_event(rep, ev);
    return rep;
  }

  void check_event(const Rep& rep, long long ev) {
    if (rep.event != ev)
      throw Failure("agent " + robot_name(rep.robot) + ": report for event " + std::to_string(rep.event) + ", expected " +
                    std::to_string(ev));
  }

  // The step's actions, in the order the shell made them.
  void apply(const Rep& rep) {
    const int rid = rep.robot;
    for (auto& a : rep.actions) {
      if (a.kind == mrtb_dds_ACT_PUBLISH) {
        if (a.category >= kCategoryCount) throw Failure("agent " + robot_name(rid) + ": malformed publish action (category)");
        if (a.seq != next_seq_[size_t(rid)])
          throw Failure("agent " + robot_name(rid) + ": publish seq " + std::to_string(a.seq) + ", expected " +
                        std::to_string(next_seq_[size_t(rid)]));
        ++next_seq_[size_t(rid)];
        engine_->on_publish_meta(rid, a.seq, Category(a.category));
      } else if (a.kind == mrtb_dds_ACT_MOVE) {
        Cell c{a.x, a.y};
        if (!Grid{spec_.grid_side}.in_bounds(c)) throw Failure("agent " + robot_name(rid) + ": move off the grid");
        engine_->on_move(rid, c, a.t);
        log_truth_.moves.push_back(MoveRecord{rid, c, a.t});
      } else {
        throw Failure("agent " + robot_name(rid) + ": unknown action kind " + std::to_string(a.kind));
      }
    }
  }

  TrialSpec spec_;
  int n_;
  uint64_t session_id_, run_id_;
  std::shared_ptr<spdlog::logger> log_;
  int64_t timeout_ns_;
  std::optional<TrialEngine> engine_;
  std::vector<std::deque<Rep>> reps_by_robot_;
  std::vector<uint32_t> next_seq_;
  TruthLog log_truth_;
  dds_entity_t pp_ = 0, t_cmd_ = 0, t_rep_ = 0, t_out_ = 0, r_rep_ = 0, w_out_ = 0, ws_ = 0, rc_rep_ = 0;
  std::vector<dds_entity_t> w_cmd_;
  RexmitStats rexmit_;
  std::vector<mrtb_dds_Ref> refs_a_, refs_b_;
  std::vector<int64_t> rtt_ns_;
  std::vector<int64_t> agent_t_participant_, agent_t_matched_;
  int64_t t_start_ = 0, t_begin_ = 0, t_participant_ = 0, t_matched_ = 0, t_ready_ = 0, t_started_ = 0, t_end_ = 0, t_stopped_ = 0;
  long long foreign_ = 0, discarded_ = 0;
};

}  // namespace

namespace {

// The session's control socket (orchestrator <-> world): one line per request / reply.
struct CtlLine {
  int fd;
  std::string buf;
  // false on EOF / error
  bool read_line(std::string& line) {
    for (;;) {
      auto nl = buf.find('\n');
      if (nl != std::string::npos) {
        line = buf.substr(0, nl);
        buf.erase(0, nl + 1);
        return true;
      }
      char b[4096];
      ssize_t n = ::recv(fd, b, sizeof b, 0);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return false;
      buf.append(b, size_t(n));
    }
  }
  void write_line(const std::string& s) {
    std::string t = s + "\n";
    size_t off = 0;
    while (off < t.size()) {
      ssize_t n = ::send(fd, t.data() + off, t.size() - off, MSG_NOSIGNAL);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) throw std::runtime_error("control socket closed");
      off += size_t(n);
    }
  }
};


int run_session(const std::string& config, uint64_t session_id, int domain, int ctl_fd, double timeout,
                double match_timeout, std::shared_ptr<spdlog::logger> log) {
  CtlLine ctl{ctl_fd, {}};
  RunConfig cfg = load_run_config(config);
  log->info("pid {} session {} domain {}: {} robots, allocator {}", ::getpid(), run_id_hex(session_id), domain,
            cfg.mission.robots, cfg.allocator.name);
  World w(cfg.mission.robots, session_id, domain, log, timeout);
  w.ready(match_timeout);
  ctl.write_line("ready");
  std::string line;
  long trials = 0;
  while (ctl.read_line(line)) {
    if (line == "quit") break;
    // trial RUNID CRASH_AGENT CRASH_AT HANG_AGENT HANG_AT WORK_DIR
    std::istringstream in(line);
    std::string kw, rid;
    int crash_agent = -1, hang_agent = -1;
    long crash_at = -1, hang_at = -1;
    in >> kw >> rid >> crash_agent >> crash_at >> hang_agent >> hang_at;
    std::string wd;
    std::getline(in >> std::ws, wd);
    if (kw != "trial" || wd.empty()) throw std::runtime_error("bad control line '" + line + "'");
    redirect_output(wd + "/world.log");
    const uint64_t run_id = parse_run_id(rid);
    TrialSpec spec = trial_spec_from(cfg, wd + "/trial.yaml");
    log->info("session {} trial #{}: run {} trial {} seed {}", run_id_hex(session_id), ++trials, rid,
              spec.scenario.trial_id, spec.seed);
    w.begin_trial(spec, run_id);
    w.begin_agents(wd, crash_agent, crash_at, hang_agent, hang_at);
    w.run();
    TrialOutcome out = w.finish(false);
    std::string text = outcome_to_yaml(out, w.truth_log());
    write_file_atomic(wd + "/outcome.yaml", text);
    const int64_t t_outcome = mono_ns();
    write_file_atomic(wd + "/timing.yaml", w.timing_yaml(t_outcome));
    write_file_atomic(wd + "/world.transport.yaml", w.take_rexmit_yaml());
    log->info("outcome written: {}", status_name(out.status));
    log->flush();
    ctl.write_line("done " + rid);
  }
  w.quit_agents();
  log->info("session ends after {} trials", trials);
  log->flush();
  std::fflush(nullptr);
  ::_exit(0);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"mrtb-world: world truth, clock and channel of a DDS testbed run (started by mrtb run)"};
  app.set_version_flag("--version", mrtb::dds::testbed_version_line());
  std::string config, trial, log_path, run_id_s, outcome_path, timing_path;
  int domain = 0;
  double timeout = 300, match_timeout = 20;
  int ctl_fd = -1;
  app.add_option("--config", config)->required();
  app.add_option("--trial", trial);
  app.add_option("--session-ctl-fd", ctl_fd, "session mode: trials come as lines on this socket");
  app.add_option("--run-id", run_id_s)->required();
  app.add_option("--domain", domain)->required();
  app.add_option("--log", log_path)->required();
  app.add_option("--outcome", outcome_path);
  app.add_option("--timing", timing_path);
  app.add_option("--report-timeout", timeout);
  app.add_option("--match-timeout", match_timeout);
  CLI11_PARSE(app, argc, argv);

  auto log = ctl_fd >= 0 ? spdlog::stderr_logger_mt("world") : spdlog::basic_logger_mt("world", log_path, false);
  log->set_pattern("%H:%M:%S.%f %l world: %v");
  log->flush_on(spdlog::level::warn);
  if (const char* lv = std::getenv("MRTB_DDS_LOG_LEVEL")) log->set_level(spdlog::level::from_str(lv));
  int rc = 0;
  try {
    uint64_t run_id = parse_run_id(run_id_s);
    if (ctl_fd >= 0) return run_session(config, run_id, domain, ctl_fd, timeout, match_timeout, log);
    if (trial.empty()) throw std::invalid_argument("--trial is required without --session-ctl-fd");
    TrialSpec spec = read_trial_spec(config, trial, nullptr);
    log->info("pid {} run {} domain {}: trial {} seed {}, {} robots, allocator {}", ::getpid(), run_id_s, domain,
              spec.scenario.trial_id, spec.seed, spec.robots, spec.allocator.name);
    World w(spec.robots, run_id, domain, log, timeout);
    w.begin_trial(spec, run_id);
    w.ready(match_timeout);
    w.run();
    TrialOutcome out = w.finish();
    std::string text = outcome_to_yaml(out, w.truth_log());
    write_file_atomic(outcome_path, text);
    const int64_t t_outcome = mono_ns();
    w.publish_outcome(out, text);
    if (!timing_path.empty()) write_file_atomic(timing_path, w.timing_yaml(t_outcome));
    write_file_atomic(std::filesystem::path(outcome_path).parent_path().string() + "/world.transport.yaml",
                      w.take_rexmit_yaml());
    log->info("outcome written: {}", status_name(out.status));
    log->flush();
    // Everything is on disk and the agents have been told to quit: skip the participant's orderly
    // deletion (it lingers for acks), the orchestrator only needs our exit status now.
    ::_exit(0);
  } catch (const std::exception& e) {
    log->error("fatal: {}", e.what());
    rc = 3;
  }
  log->flush();
  return rc;
}
