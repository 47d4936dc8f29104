// `mrtb replay TRIAL_DIR`: a recorded trial from its event log (docs/observing.md): plain-text frames
// (--frames N, --at T), the trajectory picture (--plot), or, in a terminal, the interactive view.
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <chrono>
#include <iostream>
#include <sstream>
#include <thread>

#include "mrtb/core/errors.hpp"
#include "mrtb/orchestrator/commands.hpp"
#include "mrtb/orchestrator/observe.hpp"
#include "mrtb/orchestrator/view.hpp"

namespace mrtb::cli {

namespace {
// The simulated time a log reaches: its end record's, or (a truncated log) its last record's.
double log_end_time(const EventLog& log) {
  return log.ended ? std::get<EndEvent>(log.events.back()).t : log.truncated_at;
}

// Frame i of n: the state at simulated time end * i / (n - 1) (n = 1: the end).
double frame_time(double end, int i, int n) { return n <= 1 ? end : end * double(i) / double(n - 1); }
}  // namespace

void add_replay_command(CLI::App& app) {
  struct Opts {
    std::string dir, plot, gnuplot = "/usr/bin/gnuplot";
    int frames = 0;
    double at = -1;
    bool no_paths = false, force = false;
    int width = 0;
  };
  auto o = std::make_shared<Opts>();
  auto* sub = app.add_subcommand("replay", "Replay a trial from its event log (frames, picture, or the terminal view)");
  sub->add_option("trial", o->dir, "Trial folder (holding events.csv) or an event log file")->required();
  sub->add_option("--frames", o->frames,
                  "Print N plain-text frames evenly spaced in simulated time from 0 to the end (1 = the end)")
      ->check(CLI::Range(1, 100000));
  sub->add_option("--at", o->at, "Print the frame at simulated time T (every wake with clock <= T)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--plot", o->plot, "Draw the trajectory picture into OUT.png or OUT.svg (data: OUT.dat, script: OUT.gp)");
  sub->add_flag("--force", o->force,
                "With --plot: replace an earlier picture and its .dat/.gp/.gnuplot.log (regular files only)");
  sub->add_option("--gnuplot", o->gnuplot, "gnuplot program");
  sub->add_flag("--no-paths", o->no_paths, "Do not draw the planned paths");
  sub->add_option("--width", o->width, "Cut frame lines to this many columns (0 = no limit)");
  sub->callback([o, sub] {
    const std::string log_file = event_log_path(o->dir);
    std::error_code ec;
    if (std::filesystem::is_directory(o->dir, ec) && !std::filesystem::exists(log_file, ec))
      throw InputError(o->dir + ": holds no event log (" + kEventLogFile +
                       "): its run did not keep one; output.event_log: true keeps them (mrtb run's default; a "
                       "campaign's default is false and it keeps them under event_logs/)");
    const OutputTarget picture = file_target("--plot", "picture", o->plot, o->force, {log_file});
    const bool plot = sub->count("--plot") > 0;
    if (plot) check_writable(picture);  // before the log is read (an empty --plot too)
    // A trial whose process was killed leaves a log without its end record: replayed up to its last
    // complete record and said so (corruption inside a log is still an error).
    const EventLog log = read_event_log(log_file, true);
    if (log.truncated())
      std::cerr << "mrtb replay: " << log_file << ": truncated: " << log.truncation
                << "; replaying up to its last complete record\n";
    FrameOptions fo;
    fo.paths = !o->no_paths;
    fo.width = o->width;
    bool did = false;
    if (plot) {
      plot_trial(log, picture, o->gnuplot);
      std::cout << "picture: " << o->plot << "\n";
      did = true;
    }
    if (o->at >= 0) {
      std::cout << render_frame(state_after(log, records_until(log, o->at)), fo);
      did = true;
    }
    if (o->frames > 0) {
      const double end = log_end_time(log);
      for (int i = 0; i < o->frames; ++i) {
        const double t = frame_time(end, i, o->frames);
        std::cout << "=== frame " << i << "/" << o->frames << " at t=" << t << " s ===\n"
                  << render_frame(state_after(log, records_until(log, t)), fo);
      }
      did = true;
    }
    if (!did) {
      if (::isatty(0) && ::isatty(1)) {
        exit_status() = run_terminal_replay(log, fo);
        return;
      }
      std::cout << render_frame(state_after(log, log.events.size()), fo);  // not a terminal: the final frame
    }
  });
}

}  // namespace mrtb::cli

namespace mrtb::cli {

void add_view_command(CLI::App& app) {
  auto path = std::make_shared<std::string>();
  auto wait_s = std::make_shared<double>(10.0);
  auto control = std::make_shared<std::string>();
  auto* sub = app.add_subcommand("view", "Live view of a running trial (tails its event log as it is written)");
  sub->add_option("path", *path,
                  "An event log, a trial folder, or the run folder a running `mrtb run` is writing (its newest trial)")
      ->required();
  sub->add_option("--wait", *wait_s, "Seconds to wait for PATH to appear (a run that is starting) before giving up")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 3600.0));
  sub->add_option("--control", *control,
                  "The control file the run follows (mrtb run --view-control FILE): space then pauses it");
  sub->callback([path, wait_s, control] {
    const std::string p = *path;
    // A path that is not there yet may be a run that is starting: wait a stated while, then say so.
    auto present = [&p] {
      std::error_code ec;
      return std::filesystem::exists(p, ec) || !find_live_log(p).empty();
    };
    if (!present()) {
      std::cerr << "mrtb view: waiting up to " << *wait_s << " s for " << p << " to appear\n";
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(*wait_s);
      while (!present() && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      if (!present()) {
        std::ostringstream m;
        m << p << ": no such event log, trial folder or run folder (waited " << *wait_s
          << " s for a run to start writing it)";
        throw InputError(m.str());
      }
    }
    LiveOptions lo;
    lo.terminal = ::isatty(0) && ::isatty(1);
    lo.can_pause = !control->empty();  // the run must follow the same file (mrtb run --view-control)
    lo.control_file = *control;
    lo.quit_note = "the run goes on";
    auto current = [p] { return find_live_log(p); };
    // A log or trial folder: finished when its end record is there; a run folder: until q.
    std::error_code ec;
    const bool single = std::filesystem::is_regular_file(p, ec) || std::filesystem::exists(p + "/events.csv", ec);
    lo.exit_when_finished = single;
    if (single && lo.terminal) {  // a finished trial opens as a replay instead of closing at once
      try {
        const EventLog log = read_event_log(find_live_log(p));
        exit_status() = run_terminal_replay(log, FrameOptions{});
        return;
      } catch (const InputError&) {  // still being written: the live view
      }
    }
    auto seen = std::make_shared<bool>(false);
    auto finished = [p, single, seen] {
      if (!single) {  // a run folder: finished once its staging folder (with the trials) is gone
        const bool now = !find_live_log(p).empty();
        if (now) *seen = true;
        return *seen && !now;
      }
      try {
        read_event_log(find_live_log(p));
        return true;
      } catch (const InputError&) {
        return false;
      }
    };
    exit_status() = run_live_view(current, finished, lo);
  });
}

}  // namespace mrtb::cli
