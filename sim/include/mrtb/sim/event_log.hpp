#pragma once
// The event log (docs/observing.md): one text file per trial, `events.csv` in the trial's folder,
// written as the trial runs (EventLogWriter, an EventSink) and read back strictly (read_event_log).
//
// Format (schema 2): one record per line, comma-separated, the record type first:
//   V,mrtb-events,2                                   the header: format name and schema version
//   T,trial_id,seed,grid_side,robots,clock,allocator,bundle_length,channel_model
//   N,delay_kind,delay_mean_s,delay_jitter_s,rate_bytes_per_s,queue_limit,scale,loss
//                                                     the channel and clock: delay model, rate limit
//                                                     (0 = none), real-time scale (- in virtual time),
//                                                     the loss model with its parameters (rest of line)
//   G,index,x,y                                       a target (1-based scenario index)
//   R,robot,x,y,hx,hy                                 a robot's start cell and heading
//   W,t,robot                                         a wake begins (due deliveries are handed over)
//   S,t,robot,x,y,hx,hy,reason,moved,goal,bundle,path the wake's step (path: moves N/E/S/W from x:y)
//   P,t,sender,seq,category,bytes                     a published message
//   F,t,sender,seq,receiver,d                         delivered at t (its due time)
//   F,t,sender,seq,receiver,x,cause                   dropped at t (model|partition|blackout|queue|late)
//   M,t,robot,fx,fy,tx,ty,target,first               a move (target: 1-based index or 0; first: 0/1)
//   C,t,a,b,x,y,swap                                  a collision (either clock), before its move
//   E,t,events,status,reason                          the trial's end (reason: the rest of the line)
// Cells are `x:y`, lists `x:y;x:y;...`, none / empty `-`. Times are simulated seconds written as the
// shortest text that reads back to the same double. Records appear in the order the world decided them.
// A schema-1 log (no N record) is read too; its header's `details` is false.
#include <cstdint>
#include <memory>
#include <string>
#include <variant>
#include <vector>

#include "mrtb/sim/events.hpp"
#include "mrtb/sim/trial.hpp"

namespace mrtb {

inline constexpr int kEventLogSchema = 2;
inline constexpr int kEventLogOldestSchema = 1;  // the oldest schema the reader reads
inline constexpr const char* kEventLogFile = "events.csv";

// What the header of a log says about its trial.
struct EventLogHeader {
  int schema = kEventLogSchema;
  int trial_id = 0;
  uint64_t seed = 0;
  int grid_side = 0;
  int robots = 0;
  std::string clock = "virtual";  // virtual | realtime
  std::string allocator;
  int bundle_length = 0;
  std::string channel;  // netem::model_name of the trial's loss model
  // The N record (schema 2; absent from a schema-1 log: `details` false, the rest unset).
  bool details = false;
  std::string loss;        // netem::model_text: the loss model with its parameters
  std::string delay_kind;  // fixed | uniform | normal
  double delay_mean_s = 0, delay_jitter_s = 0;
  double rate_bytes_per_s = 0;  // 0 = no rate limit
  int queue_limit = 0;
  double scale = 0;  // realtime: wall seconds per simulated second; 0 in virtual time
  std::vector<Cell> targets;
  std::vector<Cell> starts, headings;
};
// `scale`: the real-time scale (wall seconds per simulated second), recorded when `clock` is realtime.
EventLogHeader event_log_header(const TrialSpec& spec, const std::string& clock = "virtual", double scale = 0);

// Writes the log. Buffered; flushed at least every `flush_ms` of wall time (checked at each step) and
// at the end, so a live view can tail it. Optional pacing for a live view (docs/observing.md): with
// `pace` > 0 a step at simulated time t is held until pace x t wall seconds after the first step, and
// while the file `control_file` holds "pause" the step waits (both only delay the world; no outcome
// changes). Throws std::runtime_error when the file cannot be written.
class EventLogWriter final : public EventSink {
 public:
  struct Options {
    int flush_ms = 100;
    double pace = 0.0;         // wall seconds per simulated second, 0 = as fast as the run goes
    std::string control_file;  // "" = no pause control
  };
  EventLogWriter(const std::string& path, const EventLogHeader& h, Options o);
  EventLogWriter(const std::string& path, const EventLogHeader& h) : EventLogWriter(path, h, Options{}) {}
  ~EventLogWriter() override;
  EventLogWriter(const EventLogWriter&) = delete;
  EventLogWriter& operator=(const EventLogWriter&) = delete;

  void step(const StepEvent& e) override;
  void publish(const PublishEvent& e) override;
  void fate(const FateEvent& e) override;
  void move(const MoveEvent& e) override;
  void collision(const CollisionEvent& e) override;
  void end(const EndEvent& e) override;  // writes the end record, flushes and closes the file
  void wake(const WakeEvent& e) override;

  const std::string& path() const { return path_; }
  long bytes() const { return bytes_; }

 private:
  template <class E>
  void put(const E& e);
  void flush();
  void hold(double t);
  std::string path_;
  Options opt_;
  int fd_ = -1;
  std::string buf_;
  long bytes_ = 0;
  int64_t last_flush_ns_ = 0, pace_start_ns_ = -1, last_ctl_ns_ = 0;
};

// What a live view asks of the event log's writer (`mrtb run --view`, or --view-pace / --view-control;
// docs/observing.md): pace the world at `pace` wall seconds per simulated second (0: unpaced), and
// follow `control_file` (holding "pause" holds the world at its next step; "nopace" ends the pacing;
// anything else runs; empty: none). Given to the runners as an argument: the in-process runner's
// config, the world's trial description.
struct ViewPacing {
  double pace = 0;
  std::string control_file;
  bool any() const { return pace > 0 || !control_file.empty(); }
};
EventLogWriter::Options view_writer_options(const ViewPacing& v);

// One record of a read log.
using LogEvent = std::variant<StepEvent, PublishEvent, FateEvent, MoveEvent, CollisionEvent, EndEvent, WakeEvent>;

struct EventLog {
  std::string file;
  EventLogHeader header;
  std::vector<LogEvent> events;
  std::vector<int> lines;  // line number of each event
  bool ended = false;      // the end record was read
  // Read with `allow_truncated`: the log stops before its end record (a process was killed); what it
  // says, e.g. "no end record after line 812 (t = 31.4 s)". Empty for a complete log.
  std::string truncation;
  double truncated_at = 0;  // with `truncation`: the latest time its records reach
  bool truncated() const { return !truncation.empty(); }
};

// Incremental strict parser (a live view feeds it what a growing file holds; replay the whole file).
// Every malformed line throws InputError "FILE:LINE: reason".
class EventLogParser {
 public:
  explicit EventLogParser(std::string file) { log_.file = std::move(file); }
  // Parses every complete line of `chunk` (bytes appended to the file); keeps a partial last line.
  void feed(const std::string& chunk);
  // End of input: a partial last line or a missing end record is an error (a truncated log), unless
  // `allow_truncated`: then a partial last line is dropped and the log keeps every complete record, with
  // `truncation` saying so. An incomplete header is an error either way.
  void finish(bool allow_truncated = false);
  const EventLog& log() const { return log_; }
  EventLog& log() { return log_; }
  bool header_done() const { return header_done_; }

 private:
  void line(const std::string& s);
  EventLog log_;
  std::string partial_;
  int lineno_ = 0;
  int stage_ = 0;  // 0: expect V, 1: expect T, 2: expect N (schema 2), 3: G/R/events
  bool header_done_ = false;
};

// Reads a whole log strictly (InputError "FILE:LINE: reason" for any corruption or truncation); with
// `allow_truncated`, a log that stops early (its trial's process killed) is read up to its last complete
// record and marked (EventLog::truncation); corruption inside it is still an error.
EventLog read_event_log(const std::string& path, bool allow_truncated = false);

// Formats a record as its log line (without the newline); the reader's inverse.
std::string event_line(const LogEvent& e);

}  // namespace mrtb
