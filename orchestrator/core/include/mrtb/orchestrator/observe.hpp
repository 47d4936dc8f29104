#pragma once
// Replaying an event log (docs/observing.md): the state of a trial after any prefix of its log, text
// frames of it, and the trajectory picture (gnuplot). The terminal view (mrtb replay / mrtb view in a
// terminal) draws the same frames.
#include <optional>
#include <string>
#include <vector>

#include "mrtb/core/output_target.hpp"
#include "mrtb/sim/event_log.hpp"

namespace mrtb {

// What the log says about the trial after the records applied so far.
struct ReplayState {
  EventLogHeader h;
  double clock = 0.0;
  long events = 0;  // S records
  std::vector<Cell> pos, heading;
  std::vector<std::optional<Cell>> goal;
  std::vector<std::vector<Cell>> bundle, path;
  std::vector<int> steps, found;                          // per robot
  std::vector<int> finder;                                // per target: first visitor or -1
  std::vector<double> found_at;                           // per target: first completion time
  std::vector<int> visits;                                // per target
  std::vector<long> link_sent, link_dropped, link_delivered;  // [s * N + r]
  long published = 0;
  long collisions = 0;
  bool ended = false;
  std::string status, reason;
  std::string truncation;  // the whole of a truncated log applied: where it stops (EventLog::truncation)
  std::vector<std::vector<Cell>> trail;  // per robot: every cell entered, start first

  explicit ReplayState(const EventLogHeader& header);
  void apply(const LogEvent& e);

 private:
  struct Due {
    double t;
    int link;
  };
  std::vector<Due> pending_;  // delivered fates not yet handed over (counted at a wake, W)
  bool wakes_ = false;
  void pump(double t);
};

// Index of the first record after time `t` (the state "at t" is the records before it): the records of
// every wake at clock <= t.
size_t records_until(const EventLog& log, double t);
ReplayState state_after(const EventLog& log, size_t records);

struct FrameOptions {
  bool paths = true;
  int width = 0;  // 0 = no limit
};
// "ok", "stagnation", ...: the trial's end; "truncated" for the last state of a log that stops early;
// "running" before either.
std::string state_word(const ReplayState& s);
// A plain-text frame: status line, grid (robots with heading, targets open / visited by whom, planned
// paths), robots, links (sent / dropped), targets.
std::string render_frame(const ReplayState& s, const FrameOptions& o = {});
// The grid part alone, one string per row (top row = largest y), two characters per cell.
std::vector<std::string> grid_rows(const ReplayState& s, bool paths);

// `mrtb replay --plot OUT.png|OUT.svg`: writes OUT's data file (OUT without extension + ".dat": every
// robot's path, the targets, the copies and drops per link or receiver, every fate for the timeline,
// the cut bands, the collisions) and gnuplot script (".gp"; its title from the log's header), and runs
// gnuplot (docs/observing.md "The picture"). The
// picture and its siblings (.dat, .gp, .gnuplot.log) follow the file rule of `picture`
// (mrtb/core/output_target.hpp): all are checked before anything is written, made in a staging folder
// and moved into place. Throws InputError for a bad extension or a refused target, std::runtime_error
// when gnuplot fails (the data, the script and gnuplot's log are in place then).
void plot_trial(const EventLog& log, const OutputTarget& picture, const std::string& gnuplot = "/usr/bin/gnuplot");

// The trial folder's event log path (DIR/events.csv, or DIR itself when it is a file).
std::string event_log_path(const std::string& trial_dir_or_file);

}  // namespace mrtb
