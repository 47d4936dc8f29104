#pragma once
// The terminal view (docs/observing.md): the interactive replay (`mrtb replay TRIAL_DIR` in a
// terminal) and the live view of a running trial (`mrtb view`, `mrtb run --view`), which tails the
// trial's event log as it is written, so it works for both transports and both clocks.
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "mrtb/orchestrator/observe.hpp"

namespace mrtb {

// Keys: space play/pause, n/p (arrows) one wake forward/back, [ ] seek 10 s, g/G start/end, +/- speed,
// t paths, q quit. Returns the exit status (130 after Ctrl-C). Leaves the terminal as it found it.
int run_terminal_replay(const EventLog& log, FrameOptions fo);

// A growing event log, read incrementally (strict: a malformed line throws InputError).
class LiveTail {
 public:
  explicit LiveTail(std::string path);
  bool poll();  // reads what was appended; true when something changed
  const std::optional<ReplayState>& state() const { return state_; }
  const EventLog& log() const { return parser_.log(); }

 private:
  std::string path_;
  EventLogParser parser_;
  size_t offset_ = 0, applied_ = 0;
  std::optional<ReplayState> state_;
};

struct LiveOptions {
  bool terminal = true;            // false: plain text (each trial's final frame as it ends)
  bool can_pause = true;           // the writers honour the control file (mrtb run --view-control)
  std::string control_file;        // where pause / run / nopace are written
  bool exit_when_finished = true;  // leave the view when the run has finished and the last log ended
  std::string quit_note;           // shown next to "q quit"
};
// Follows `current_log()` (the log of the trial running now; "" = none yet) until `finished()` and the
// last log ended, or the user quits (q: the run goes on, unpaced). Keys: space/p pause (written to the
// control file: the writers hold the world there), t paths, q quit.
int run_live_view(const std::function<std::string()>& current_log, const std::function<bool()>& finished,
                  const LiveOptions& lo);

// The log `mrtb view PATH` follows: PATH (a file), PATH/events.csv, or the newest trial log of the run
// folder PATH being written (its staging folder).
std::string find_live_log(const std::string& path);

}  // namespace mrtb
