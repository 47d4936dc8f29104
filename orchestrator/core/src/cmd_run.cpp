// `mrtb run CONFIG.yaml`: every selected trial of a config, with the configured transport.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include "mrtb/description/channel_yaml.hpp"
#include "mrtb/orchestrator/commands.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/orchestrator/find_scale.hpp"
#include "mrtb/orchestrator/run_folder.hpp"
#include "mrtb/orchestrator/runner.hpp"
#include "mrtb/orchestrator/signals.hpp"
#include "mrtb/orchestrator/view.hpp"
#include "mrtb/orchestrator/worker_process.hpp"
#include "mrtb/sim/event_log.hpp"

namespace mrtb::cli {

int& exit_status() {
  static int code = 0;
  return code;
}

namespace {

// --find-scale: the calibration, then its answer in the user's terms.
void find_scale(const RunConfig& cfg, double max_scale) {
  const FindScaleResult r = find_realtime_scale(cfg, std::cout, max_scale);
  if (!r.finished) {
    std::cerr << "mrtb run --find-scale: interrupted\n";
    exit_status() = 128 + stop_signal();
    return;
  }
  if (!r.fastest) {
    std::cout << "no scale up to " << r.tried.back().first << " held real time on this machine for " << cfg.source_file
              << "\n";
    exit_status() = 3;
    return;
  }
  std::cout << "fastest scale that held: " << *r.fastest << " (wall seconds per simulated second; "
            << (*r.fastest < 1.0 ? std::to_string(int(1.0 / *r.fastest + 0.5)) + "x faster than real time"
                                 : std::string("real time"))
            << "); set testbed.realtime_scale: " << *r.fastest << "\n";
}

// The options of `mrtb run`, as the command line gives them.
struct RunOptions {
  std::string config;
  std::string transport;
  std::string out;
  bool out_given = false;  // --out on the command line (an empty --out is an error, not output.dir)
  std::optional<int> first_trial, num_trials;
  bool quiet = false;
  bool force = false;
  bool view = false;
  double view_speed = 10.0;
  bool find_scale = false;
  double view_pace = 0;      // --view-pace: wall s per simulated s, for a view in another shell
  std::string view_control;  // --view-control: the control file that view writes
  double max_scale = 1.0;
};

void add_run_options(CLI::App* sub, RunOptions& o) {
  sub->add_option("config", o.config, "Config YAML file")->required();
  sub->add_option("--transport", o.transport, "dds (default from the config) or inproc");
  sub->add_option("--out", o.out, "Output folder (overrides output.dir)");
  sub->add_option("--first-trial", o.first_trial,
                  "Index of the first scenario row to run (overrides mission.first_trial)");
  sub->add_option("--num-trials", o.num_trials, "Number of scenario rows to run (overrides mission.num_trials)");
  sub->add_flag("--quiet", o.quiet, "Print only the summary line");
  sub->add_flag("--force", o.force,
                "Replace an earlier run folder even if it holds files mrtb did not write (never anything else)");
  sub->add_flag("--view", o.view,
                "Show the running trial live (terminal view; plain text when not a terminal); paces the run");
  sub->add_option("--view-speed", o.view_speed, "With --view: simulated seconds per wall second (default 10)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--view-pace", o.view_pace,
                  "Pace the world at S wall seconds per simulated second, for `mrtb view` in another shell")
      ->check(CLI::PositiveNumber);
  sub->add_option("--view-control", o.view_control,
                  "Follow this control file (pause / run / nopace), the one `mrtb view --control` writes");
  sub->add_flag("--find-scale", o.find_scale,
                "Real time: run the selected trials at faster and slower scales and print the fastest at which "
                "every trial held real time (writes no run folder)");
  sub->add_option("--max-scale", o.max_scale, "With --find-scale: the slowest scale to try (default 1)")
      ->check(CLI::PositiveNumber);
}

// The config with the command line's overrides applied; an InputError names a bad override.
RunConfig resolve_run_config(const RunOptions& o) {
  RunConfig cfg = load_run_config(o.config);
  if (!o.transport.empty()) {
    if (const std::string e = parse_transport(o.transport, cfg.testbed.transport); !e.empty())
      throw InputError("--transport: " + e);
    if (auto [key, why] = realtime_problem(cfg); !key.empty()) throw InputError("--transport: " + why);
  }
  if (o.out_given) cfg.output_dir = o.out;
  if (o.first_trial) {
    if (*o.first_trial < 0)
      throw InputError("--first-trial: must be >= 0 (got " + std::to_string(*o.first_trial) + ")");
    cfg.mission.first_trial = *o.first_trial;
  }
  if (o.num_trials) {
    if (*o.num_trials < 1 || *o.num_trials > kMaxScenarioRows)
      throw InputError("--num-trials: must be in [1, " + std::to_string(kMaxScenarioRows) + "] (got " +
                       std::to_string(*o.num_trials) + ")");
    cfg.mission.num_trials = *o.num_trials;
  }
  cfg.event_log = resolve_event_log(cfg.event_log, EventLogMode::On);  // `mrtb run` keeps a log by default
  return cfg;
}

// Checks the selection (every row of the file) and returns its trial count; the trials read the rows
// again one at a time, so that memory does not grow with the trial count. A replay trace
// (channel.model: replay, missing: error) must cover every selected trial: found here, before
// anything runs, not as a failed trial per uncovered one.
size_t check_selection(const RunConfig& cfg, const RunOptions& o) {
  std::vector<int> uncovered;
  const auto* replay = std::get_if<netem::ReplayLoss>(&cfg.channel.loss);
  const bool check_trace =
      replay && replay->trace && replay->missing == netem::ReplayMissing::Error && cfg.mission.robots >= 2;
  std::function<bool(const Scenario&)> each;
  if (check_trace)
    each = [&](const Scenario& sc) {
      const auto& recs = replay->trace->records;  // sorted by trial id first
      auto it = std::lower_bound(recs.begin(), recs.end(), sc.trial_id,
                                 [](const netem::TraceRecord& r, int id) { return r.trial_id < id; });
      if (it == recs.end() || it->trial_id != sc.trial_id) uncovered.push_back(sc.trial_id);
      return true;
    };
  const size_t total =
      scan_selected_scenarios(cfg, each, o.first_trial ? "--first-trial" : "", o.num_trials ? "--num-trials" : "");
  if (!uncovered.empty()) {
    std::string ids;
    for (size_t i = 0; i < uncovered.size() && i < 5; ++i) ids += (i ? ", " : "") + std::to_string(uncovered[i]);
    if (uncovered.size() > 5) ids += ", ...";
    throw InputError(cfg.source_file + ": key 'channel.trace_file': the trace " + replay->trace->file +
                     " has no record of " + std::to_string(uncovered.size()) + " of the " + std::to_string(total) +
                     " selected trials (trial " + ids +
                     "); select trials it covers, or set channel.missing: deliver or drop");
  }
  return total;
}

// --view (docs/observing.md): the run goes on a worker thread, this one tails the running trial's
// event log; the writers (this process in-process, mrtb-world over DDS) pace the world and hold it
// while the control file says "pause". --view-pace / --view-control do the pacing for a view in
// another shell.
struct ViewSetup {
  bool on = false;
  bool tty = false;     // a terminal view (the per-trial lines wait until it ends)
  std::string control;  // the control file of --view, in the staging folder
};

ViewSetup set_up_view(RunConfig& cfg, const RunOptions& o, const RunFolder& folder) {
  ViewSetup v;
  v.on = o.view;
  v.tty = v.on && ::isatty(0) && ::isatty(1);
  if (v.on) {
    if (cfg.event_log == EventLogMode::Off) cfg.event_log = EventLogMode::On;  // the view reads the log
    v.control = folder.staging() + "/view.ctl";
    cfg.view = ViewPacing{1.0 / o.view_speed, v.control};
  } else if (o.view_pace > 0 || !o.view_control.empty()) {
    if (cfg.event_log == EventLogMode::Off) cfg.event_log = EventLogMode::On;  // a view reads the log
    cfg.view = ViewPacing{o.view_pace, o.view_control};
  }
  return v;
}

// What the finished trials of a run add up to, for its summary.
struct RunTally {
  int ok = 0, failed = 0;
  size_t done = 0;
  double sum_jsum = 0, sum_jmax = 0, sum_sent = 0, sum_copies = 0, sum_drop = 0;  // over the ok trials
  std::optional<RealtimeFigures> worst_rt;            // real time: the trial whose timers kept up worst
  // Real time, delivery: the samples of every trial, those late past the tolerance, and the link whose
  // samples came latest (largest lateness p99) with its trial and that trial's tolerance.
  long rt_samples = 0, rt_late = 0;
  std::optional<LinkDelivery> worst_link;
  int worst_link_trial = 0;
  double worst_link_tolerance_ms = 0;
  std::vector<std::pair<int, std::string>> failures;  // (trial id, reason), printed under the table
  // Real time: the criterion furthest over its bound over every trial (the trial named), and how
  // many trials held / missed on each criterion.
  RealtimeSummary rt_summary;
};

// One vocabulary with `mrtb replay` and docs/observing.md: a robot publishes a message; the link to
// each receiver carries a copy of it; a copy is delivered or dropped.
void print_table_header(std::ostream& lines) {
  char line[256];
  std::snprintf(line, sizeof line, "%-6s %-10s %6s %6s %8s %9s %8s %8s\n", "trial", "status", "J_sum", "J_max",
                "events", "published", "copies", "dropped");
  lines << line << std::flush;
}

// The selected trials of one `mrtb run`, in order: each one's rows go to the run folder, its line to
// the table and its figures to the tally. In process, the trials run in a worker process
// (mrtb/orchestrator/worker_process.hpp): a plugin that crashes fails its trial, with the signal and
// the allocator call, not `mrtb run`. Its fork server starts with this object, before the view's thread.
class TrialLoop {
 public:
  TrialLoop(const RunOptions& o, const RunConfig& cfg, TrialRunner& runner, RunFolder& folder, const RunMeta& meta,
            std::ostream& lines, bool view)
      : o_(o), cfg_(cfg), runner_(runner), folder_(folder), meta_(meta), lines_(lines), view_(view) {
    if (runner_.transport() == "inproc") {
      proc_.emplace([this](const std::string& req) {  // the scenario to run (encode_scenario)
        const Scenario sc = decode_scenario(req);
        const TrialSpec spec = make_trial_spec(cfg_, sc);
        TrialTables t;
        append_trial(t, spec, runner_.run(cfg_, spec, folder_.trial_work_dir(sc.trial_id)), meta_);
        return encode_trial_tables(t);
      });
      proc_->start();
    }
  }

  // Every trial until the end of the selection or a stop request; an exception is kept for error().
  void run_all() {
    try {
      scan_selected_scenarios(cfg_, [this](const Scenario& sc) { return run_one(sc); });
    } catch (...) {
      error_ = std::current_exception();
    }
    proc_.reset();  // the worker and its fork server end
    all_done_ = true;
  }

  std::string view_log() {
    std::lock_guard<std::mutex> lk(view_mu_);
    return view_log_;
  }
  bool all_done() const { return all_done_.load(); }
  const RunTally& tally() const { return tally_; }
  std::exception_ptr error() const { return error_; }

 private:
  // One trial: false ends the run (a stop request).
  bool run_one(const Scenario& sc) {
    if (stop_requested()) return false;
    TrialSpec spec = make_trial_spec(cfg_, sc);
    std::string work = folder_.trial_work_dir(sc.trial_id);
    if (view_) {
      std::lock_guard<std::mutex> lk(view_mu_);
      view_log_ = work + "/" + kEventLogFile;
    }
    int attempts = 1;
    const TrialTables part = proc_ ? run_in_worker(sc, spec, work) : run_here(sc, spec, work, attempts);
    const Table& sp = part.system_performance;
    const std::string status = sp.get(0, "status");
    const bool trial_ok = status == status_name(TrialStatus::Completed);
    if (stop_requested() && !trial_ok) return false;  // interrupted, not a result
    finish_trial_observation(cfg_, work, trial_ok);
    ++tally_.done;
    const std::string rt_verdict = sp.get(0, "realtime");
    tally_.rt_summary.add("trial " + std::to_string(sc.trial_id), rt_verdict, sp.get(0, "realtime_reason"));
    folder_.add_trial(
        part, {sc.trial_id, spec.seed, status, sp.get(0, "error"), rt_verdict, sp.get(0, "realtime_reason"), attempts});
    count(sc.trial_id, sp, status, rt_verdict, trial_ok);
    return true;
  }

  // The trial's rows from the worker process, or a failed trial's when the worker died.
  TrialTables run_in_worker(const Scenario& sc, const TrialSpec& spec, const std::string& work) {
    TrialTables part;
    const WorkerProcess::Reply rep = proc_->call(encode_scenario(sc));
    if (rep.ok) {
      part = decode_trial_tables(rep.data);
    } else {
      const std::string rel = "trials/trial_" + std::to_string(sc.trial_id);
      append_trial(part, spec, failed_outcome(spec, worker_failure(rep, work, rel)), meta_);
    }
    return part;
  }

  // The trial run by the runner in this process (over DDS: its processes), with the real-time policy.
  TrialTables run_here(const Scenario& sc, const TrialSpec& spec, const std::string& work, int& attempts) {
    const RealtimePolicy policy = cfg_.testbed.realtime_policy;
    TrialOutcome out = runner_.run(cfg_, spec, work);
    // testbed.realtime_policy retry: a trial that missed runs again (same seed, same work folder,
    // the last attempt kept), at most kRealtimeRunReruns times.
    while (policy == RealtimePolicy::Retry && out.realtime && out.status == TrialStatus::Completed &&
           attempts <= kRealtimeRunReruns && !stop_requested()) {
      const RealtimeVerdict v = realtime_verdict(*out.realtime);
      if (v.held) break;
      if (!o_.quiet)
        lines_ << "trial " << sc.trial_id << " missed real time (" << v.reason() << "); running it again (attempt "
               << attempts + 1 << " of " << kRealtimeRunReruns + 1 << ")\n"
               << std::flush;
      out = runner_.run(cfg_, spec, work);
      ++attempts;
    }
    if (policy == RealtimePolicy::Fail) fail_missed_realtime(out);
    if (out.realtime && (!tally_.worst_rt || out.realtime->lateness_ms_p99 > tally_.worst_rt->lateness_ms_p99))
      tally_.worst_rt = out.realtime;
    if (out.realtime) {
      tally_.rt_samples += out.realtime->delivered_samples;
      tally_.rt_late += out.realtime->late_samples;
      const LinkDelivery* w = out.realtime->worst_link();
      if (w && (!tally_.worst_link || w->lateness_ms_p99 > tally_.worst_link->lateness_ms_p99)) {
        tally_.worst_link = *w;
        tally_.worst_link_trial = sc.trial_id;
        tally_.worst_link_tolerance_ms = out.realtime->late_tolerance_ms();
      }
    }
    TrialTables part;
    append_trial(part, spec, out, meta_);
    return part;
  }

  // The trial's line in the table and its figures in the tally.
  void count(int trial_id, const Table& sp, const std::string& status, const std::string& rt_verdict, bool trial_ok) {
    auto num = [&](const char* col) { return std::atol(sp.get(0, col).c_str()); };
    const long jsum = num("total_team_steps"), jmax = num("max_robot_steps"), sent = num("messages_sent_total"),
               dropped = num("messages_dropped_total"), copies = num("messages_delivered_total") + dropped;
    char line[256];
    std::snprintf(line, sizeof line, "%-6d %-10s %6ld %6ld %8ld %9ld %8ld %8ld\n", trial_id, status.c_str(), jsum, jmax,
                  num("events_processed"), sent, copies, dropped);
    if (!o_.quiet) {
      std::string l = line;
      if (!rt_verdict.empty()) l.insert(l.size() - 1, " realtime " + rt_verdict);
      lines_ << l << std::flush;
    }
    RunTally& t = tally_;
    if (!trial_ok) {
      ++t.failed;
      t.failures.emplace_back(trial_id, status + ": " + sp.get(0, "error"));
    } else {
      ++t.ok;
      t.sum_jsum += double(jsum);
      t.sum_jmax += double(jmax);
      t.sum_sent += double(sent);
      t.sum_copies += double(copies);
      t.sum_drop += double(dropped);
    }
  }

  const RunOptions& o_;
  const RunConfig& cfg_;
  TrialRunner& runner_;
  RunFolder& folder_;
  const RunMeta& meta_;
  std::ostream& lines_;
  const bool view_;
  RunTally tally_;
  std::mutex view_mu_;
  std::string view_log_;  // the running trial's event log
  std::atomic<bool> all_done_{false};
  std::exception_ptr error_;
  std::optional<WorkerProcess> proc_;
};

// The trials, with --view on a worker thread while this one shows the running trial; the per-trial
// lines a terminal view held back are printed after it.
void run_trials(TrialLoop& loop, const ViewSetup& view, const std::ostringstream& held) {
  if (!view.on) {
    loop.run_all();
    return;
  }
  std::thread worker([&] { loop.run_all(); });
  LiveOptions lo;
  lo.terminal = view.tty;
  lo.control_file = view.control;
  lo.quit_note = "the run goes on unpaced";
  run_live_view([&] { return loop.view_log(); }, [&] { return loop.all_done(); }, lo);
  worker.join();
  std::error_code ec;
  std::filesystem::remove(view.control, ec);
  std::cout << held.str() << std::flush;
}

// Real time: the verdict of the run, never one trial's alone (how many held, and the worst criterion),
// and a warning when trials missed.
void report_realtime(const RunTally& t, RealtimePolicy policy) {
  const long rt_trials = t.rt_summary.trials, rt_held = t.rt_summary.held;
  if (rt_trials <= 0) return;
  std::cout << t.rt_summary.line(realtime_policy_name(policy)) << "\n";
  if (rt_held < rt_trials && t.worst_rt && !t.worst_rt->keeps_up()) {
    const RealtimeFigures& w = *t.worst_rt;
    char line[256];
    std::snprintf(line, sizeof line,
                  "warning: realtime: not keeping up at scale %g: timer lateness p99 %.3g ms is over %.0f%% of the "
                  "%.3g ms step interval; about scale %.2g or slower would hold (--find-scale measures it)\n",
                  w.scale, w.lateness_ms_p99, 100.0 * RealtimeFigures::kKeepUpFraction,
                  w.min_interval_s * w.scale * 1e3, w.sustainable_scale());
    std::cerr << line;
  } else if (rt_held < rt_trials) {
    std::cerr << "warning: realtime: " << rt_trials - rt_held << " of " << rt_trials
              << " trials missed real time (see the realtime_reason column)\n";
  }
}

// The lines under the table: the mean over the ok trials, the summary, real time's figures and
// verdict, and the failed trials' reasons (exit status 3 when any failed).
void report_run(const RunOptions& o, const RunConfig& cfg, const RunTally& t, size_t total,
                const std::string& transport, const std::string& folder) {
  char line[512];
  if (t.ok > 0) {
    std::snprintf(line, sizeof line, "%-6s %-10s %6.2f %6.2f %8s %9.1f %8.1f %8.1f\n", "mean", "", t.sum_jsum / t.ok,
                  t.sum_jmax / t.ok, "", t.sum_sent / t.ok, t.sum_copies / t.ok, t.sum_drop / t.ok);
    if (!o.quiet) std::cout << line;
  }
  std::cout << total << " trials (" << t.ok << " ok, " << t.failed << " failed) with " << cfg.allocator.name
            << " B=" << cfg.allocator.bundle_length << " over " << channel_label(cfg.channel) << " [" << transport
            << "] -> " << folder << "\n";
  if (t.worst_rt) {
    const RealtimeFigures& w = *t.worst_rt;
    // In the user's terms: the scale, the shortest step interval it makes in wall time, and the worst
    // trial's timer lateness against that interval (the verdict's timer criterion).
    const double interval_ms = w.min_interval_s * w.scale * 1e3;
    std::snprintf(line, sizeof line,
                  "realtime: scale %g (the shortest step interval, %g s simulated, is %.3g ms wall); timer lateness "
                  "p99 %.3g ms = %.0f%% of it (bound %.0f%%); DDS latency p50 %.3g ms, p99 %.3g ms\n",
                  w.scale, w.min_interval_s, interval_ms, w.lateness_ms_p99,
                  interval_ms > 0 ? 100.0 * w.lateness_ms_p99 / interval_ms : 0.0,
                  100.0 * RealtimeFigures::kKeepUpFraction, w.latency_ms_p50, w.latency_ms_p99);
    if (!o.quiet) std::cout << line;
  }
  if (t.worst_link) {
    // Delivery against the due time (publish + emulated delay): how many samples came late past the
    // tolerance, and the link whose samples came latest (link_performance.csv has every link).
    const LinkDelivery& l = *t.worst_link;
    std::snprintf(line, sizeof line,
                  "realtime: delivery: %ld of %ld samples late (past due + tolerance); worst link %s -> %s (trial "
                  "%d): arrival - due p99 %.3g ms, max %.3g ms (tolerance %.3g ms), %ld of %ld late; achieved delay "
                  "mean %.4g s (emulated %.4g s)\n",
                  t.rt_late, t.rt_samples, robot_name(l.sender).c_str(), robot_name(l.receiver).c_str(),
                  t.worst_link_trial, l.lateness_ms_p99, l.lateness_ms_max, t.worst_link_tolerance_ms, l.late,
                  l.samples, l.achieved_delay_s_mean, l.emulated_delay_s_mean);
    if (!o.quiet) std::cout << line;
  }
  report_realtime(t, cfg.testbed.realtime_policy);
  if (t.failed) {
    // The reasons are in run.yaml too; the first few here, so a failed run says why where it is read.
    constexpr std::size_t kShown = 10;
    std::cerr << "failed trials:\n";
    for (std::size_t i = 0; i < t.failures.size() && i < kShown; ++i)
      std::cerr << "  trial " << t.failures[i].first << ": " << t.failures[i].second << "\n";
    if (t.failures.size() > kShown)
      std::cerr << "  ... and " << t.failures.size() - kShown << " more (run.yaml lists every reason)\n";
    exit_status() = 3;
  }
}

// The run action: the config and its selection checked, the trials run into a staging folder, then
// the run folder committed and the summary printed.
void run_command(const RunOptions& o) {
  RunConfig cfg = resolve_run_config(o);
  const size_t total = check_selection(cfg, o);
  if (o.find_scale) {
    find_scale(cfg, o.max_scale);
    return;
  }
  const OutputTarget target = run_folder_target(
      o.out_given ? std::string("--out") : cfg.source_file + ": key 'output.dir'", cfg.output_dir, o.force, cfg);
  check_writable(target);
  auto runner = make_runner(transport_name(cfg.testbed.transport));
  runner->preflight(cfg);
  RunFolder folder(target);
  const ViewSetup view = set_up_view(cfg, o, folder);
  std::ostringstream held;  // the per-trial lines, printed after the view
  std::ostream& lines = view.tty ? static_cast<std::ostream&>(held) : std::cout;
  RunMeta meta = run_meta(cfg);
  RunRecord rec;
  rec.started = now_iso8601();
  rec.load_start = machine_load();
  StopSignals stop_guard("mrtb run");
  if (!o.quiet) print_table_header(lines);
  TrialLoop loop(o, cfg, *runner, folder, meta, lines, view.on);
  run_trials(loop, view, held);
  if (loop.error()) std::rethrow_exception(loop.error());
  const RunTally& t = loop.tally();
  if (stop_requested()) {
    // Ctrl-C: the runner has torn its processes down; no run folder is written (the staging folder
    // goes with `folder`), exit 128 + signal.
    runner.reset();
    std::cerr << "mrtb run: interrupted after " << t.done << " of " << total << " trials; no run folder written\n";
    exit_status() = 128 + stop_signal();
    return;
  }
  rec.finished = now_iso8601();
  rec.load_end = machine_load();
  rec.realtime_worst = t.rt_summary.worst;
  rec.transport = runner->transport();
  folder.commit(cfg, rec);
  report_run(o, cfg, t, total, runner->transport(), folder.path());
}

}  // namespace

void add_run_command(CLI::App& app) {
  auto o = std::make_shared<RunOptions>();
  CLI::App* sub = app.add_subcommand("run", "Run every selected trial of a config and write its run folder");
  add_run_options(sub, *o);
  sub->callback([o, sub] {
    o->out_given = sub->count("--out") > 0;
    run_command(*o);
  });
}

}  // namespace mrtb::cli
