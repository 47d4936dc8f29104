// Reading an event log (docs/observing.md): a strict parser that names the file, the line and what is
// wrong with it; the writer is event_log.cpp.
#include "mrtb/sim/event_log.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "mrtb/core/errors.hpp"

namespace mrtb {

namespace {
struct Fields {
  std::vector<std::string> f;
  const std::string* file;
  int line;
  [[noreturn]] void fail(const std::string& why) const {
    throw InputError(*file + ":" + std::to_string(line) + ": " + why);
  }
  void want(size_t n, const char* rec) const {
    if (f.size() != n)
      fail(std::string(rec) + " record needs " + std::to_string(n) + " fields, has " + std::to_string(f.size()));
  }
  long integer(size_t i, long lo, long hi, const char* what) const {
    const std::string& s = f[i];
    char* end = nullptr;
    errno = 0;
    long v = s.empty() ? 0 : std::strtol(s.c_str(), &end, 10);
    if (s.empty() || *end || errno) fail(std::string(what) + ": not an integer ('" + s + "')");
    if (v < lo || v > hi)
      fail(std::string(what) + ": " + s + " out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return v;
  }
  uint64_t u64(size_t i, const char* what) const {
    const std::string& s = f[i];
    char* end = nullptr;
    errno = 0;
    if (s.empty() || s[0] == '-') fail(std::string(what) + ": not an unsigned integer ('" + s + "')");
    unsigned long long v = std::strtoull(s.c_str(), &end, 10);
    if (*end || errno) fail(std::string(what) + ": not an unsigned integer ('" + s + "')");
    return v;
  }
  double time(size_t i) const {
    const std::string& s = f[i];
    char* end = nullptr;
    double v = s.empty() ? 0 : std::strtod(s.c_str(), &end);
    if (s.empty() || *end || !std::isfinite(v) || v < 0) fail("time: not a finite non-negative number ('" + s + "')");
    return v;
  }
  bool flag(size_t i, const char* what) const {
    if (f[i] == "0") return false;
    if (f[i] == "1") return true;
    fail(std::string(what) + ": must be 0 or 1 ('" + f[i] + "')");
  }
  Cell parse_cell(const std::string& s, int side, const char* what) const {
    auto c = s.find(':');
    if (c == std::string::npos) fail(std::string(what) + ": not a cell x:y ('" + s + "')");
    Fields sub{{s.substr(0, c), s.substr(c + 1)}, file, line};
    Cell r{int(sub.integer(0, 0, side - 1, what)), int(sub.integer(1, 0, side - 1, what))};
    return r;
  }
  // A path as moves from `from` (N/E/S/W letters; "." = the cell itself), or as a cell list.
  std::vector<Cell> path(size_t i, Cell from, int side) const {
    const std::string& s = f[i];
    if (s == "-" || s.find(':') != std::string::npos) return cell_list(i, side, "path");
    std::vector<Cell> out{from};
    if (s == ".") return out;
    for (char c : s) {
      Cell d = c == 'N'   ? Cell{0, 1}
               : c == 'E' ? Cell{1, 0}
               : c == 'S' ? Cell{0, -1}
               : c == 'W' ? Cell{-1, 0}
                          : Cell{9, 9};
      if (d.x == 9) fail(std::string("path: unknown move '") + c + "'");
      from = Cell{from.x + d.x, from.y + d.y};
      if (!Grid{side}.in_bounds(from)) fail("path: leaves the grid");
      out.push_back(from);
    }
    return out;
  }
  std::vector<Cell> cell_list(size_t i, int side, const char* what) const {
    std::vector<Cell> out;
    if (f[i] == "-") return out;
    size_t a = 0;
    const std::string& s = f[i];
    for (;;) {
      size_t b = s.find(';', a);
      out.push_back(parse_cell(s.substr(a, b == std::string::npos ? std::string::npos : b - a), side, what));
      if (b == std::string::npos) break;
      a = b + 1;
    }
    return out;
  }
};

std::vector<std::string> split(const std::string& s, size_t max_fields) {
  std::vector<std::string> f;
  size_t a = 0;
  for (;;) {
    if (f.size() + 1 == max_fields) {
      f.push_back(s.substr(a));
      break;
    }
    size_t b = s.find(',', a);
    if (b == std::string::npos) {
      f.push_back(s.substr(a));
      break;
    }
    f.push_back(s.substr(a, b - a));
    a = b + 1;
  }
  return f;
}

// The enumerator of E (0 .. last) whose name is `s`.
template <class E>
bool parse_named(const std::string& s, E last, const char* (*name)(E), E& out) {
  for (int i = 0; i <= int(last); ++i)
    if (s == name(E(i))) {
      out = E(i);
      return true;
    }
  return false;
}
bool parse_reason(const std::string& s, StepReason& r) {
  return parse_named(s, StepReason::BlockedGoalBackoff, reason_name, r);
}
bool parse_cause(const std::string& s, DropCause& c) { return parse_named(s, DropCause::Late, drop_cause_name, c); }

// The version record V, the trial record T and (schema 2) the channel and clock record N; returns the
// next stage (3: the targets, the starts and the events).
int preamble_record(const Fields& F, char k, int stage, EventLogHeader& h) {
  if (stage == 0) {
    if (k != 'V' || F.f.size() != 3 || F.f[1] != "mrtb-events")
      F.fail("not an mrtb event log (no V,mrtb-events header)");
    h.schema = int(F.integer(2, 0, 1000000, "schema"));
    if (h.schema < kEventLogOldestSchema || h.schema > kEventLogSchema)
      F.fail("schema " + std::to_string(h.schema) + " (this mrtb reads schemas " + std::to_string(kEventLogOldestSchema) +
             " to " + std::to_string(kEventLogSchema) + ")");
    return 1;
  }
  if (stage == 2) {
    if (k != 'N') F.fail("expected the channel record N after the trial record");
    F.want(8, "N");
    h.details = true;
    h.delay_kind = F.f[1];
    if (h.delay_kind != "fixed" && h.delay_kind != "uniform" && h.delay_kind != "normal")
      F.fail("delay_kind: must be fixed, uniform or normal");
    h.delay_mean_s = F.time(2);
    h.delay_jitter_s = F.time(3);
    h.rate_bytes_per_s = F.time(4);
    h.queue_limit = int(F.integer(5, 0, 1000000000L, "queue_limit"));
    if (h.clock == "realtime") {
      h.scale = F.time(6);
      if (!(h.scale > 0)) F.fail("scale: must be above 0 in real time");
    } else if (F.f[6] != "-") {
      F.fail("scale: must be - in virtual time");
    }
    h.loss = F.f[7];
    return 3;
  }
  if (k != 'T') F.fail("expected the trial record T after the header");
  F.want(9, "T");
  h.trial_id = int(F.integer(1, -1000000000L, 1000000000L, "trial_id"));
  h.seed = F.u64(2, "seed");
  h.grid_side = int(F.integer(3, 1, kMaxGridSide, "grid_side"));
  h.robots = int(F.integer(4, 1, 1000, "robots"));
  h.clock = F.f[5];
  if (h.clock != "virtual" && h.clock != "realtime") F.fail("clock: must be virtual or realtime");
  h.allocator = F.f[6];
  h.bundle_length = int(F.integer(7, 0, 1000000, "bundle_length"));
  h.channel = F.f[8];
  return h.schema >= 2 ? 2 : 3;
}

// A target record G or a robot start record R; false for any other record.
bool header_record(const Fields& F, char k, EventLogHeader& h) {
  const int side = h.grid_side, n = h.robots;
  if (k == 'G') {
    F.want(4, "G");
    if (F.integer(1, 1, 1000000, "target index") != long(h.targets.size()) + 1) F.fail("target index out of order");
    h.targets.push_back(F.parse_cell(F.f[2] + ":" + F.f[3], side, "target cell"));
    return true;
  }
  if (k == 'R') {
    F.want(6, "R");
    if (F.integer(1, 0, n - 1, "robot") != long(h.starts.size())) F.fail("robot start out of order");
    h.starts.push_back(F.parse_cell(F.f[2] + ":" + F.f[3], side, "start cell"));
    h.headings.push_back(Cell{int(F.integer(4, -1, 1, "heading")), int(F.integer(5, -1, 1, "heading"))});
    return true;
  }
  return false;
}

int robot(const Fields& F, const EventLogHeader& h, size_t i, const char* what) {
  return int(F.integer(i, 0, h.robots - 1, what));
}

StepEvent step_record(const Fields& F, const EventLogHeader& h) {
  const int side = h.grid_side;
  F.want(12, "S");
  StepEvent e;
  e.t = F.time(1);
  e.robot = robot(F, h, 2, "robot");
  e.pos = F.parse_cell(F.f[3] + ":" + F.f[4], side, "position");
  e.heading = Cell{int(F.integer(5, -1, 1, "heading")), int(F.integer(6, -1, 1, "heading"))};
  if (!parse_reason(F.f[7], e.reason)) F.fail("unknown step reason '" + F.f[7] + "'");
  e.moved = F.flag(8, "moved");
  if (F.f[9] != "-") e.goal = F.parse_cell(F.f[9], side, "goal");
  e.bundle = F.cell_list(10, side, "bundle");
  e.path = F.path(11, e.pos, side);
  return e;
}

WakeEvent wake_record(const Fields& F, const EventLogHeader& h) {
  F.want(3, "W");
  WakeEvent e;
  e.t = F.time(1);
  e.robot = robot(F, h, 2, "robot");
  return e;
}

PublishEvent publish_record(const Fields& F, const EventLogHeader& h) {
  F.want(6, "P");
  PublishEvent e;
  e.t = F.time(1);
  e.sender = robot(F, h, 2, "sender");
  e.seq = uint32_t(F.integer(3, 1, 4294967295L, "seq"));
  e.category = Category(F.integer(4, 0, kCategoryCount - 1, "category"));
  e.bytes = uint32_t(F.integer(5, 0, 4294967295L, "bytes"));
  return e;
}

FateEvent fate_record(const Fields& F, const EventLogHeader& h) {
  const bool delivered = F.f.size() == 6 && F.f[5] == "d", dropped = F.f.size() == 7 && F.f[5] == "x";
  if (!delivered && !dropped) F.fail("F record: expected ...,d or ...,x,cause");
  FateEvent e;
  e.t = F.time(1);
  e.sender = robot(F, h, 2, "sender");
  e.seq = uint32_t(F.integer(3, 1, 4294967295L, "seq"));
  e.receiver = robot(F, h, 4, "receiver");
  if (e.receiver == e.sender) F.fail("receiver is the sender");
  e.delivered = F.f[5] == "d";
  if (!e.delivered && !parse_cause(F.f[6], e.cause)) F.fail("unknown drop cause '" + F.f[6] + "'");
  return e;
}

MoveEvent move_record(const Fields& F, const EventLogHeader& h) {
  const int side = h.grid_side;
  F.want(9, "M");
  MoveEvent e;
  e.t = F.time(1);
  e.robot = robot(F, h, 2, "robot");
  e.from = F.parse_cell(F.f[3] + ":" + F.f[4], side, "from cell");
  e.to = F.parse_cell(F.f[5] + ":" + F.f[6], side, "to cell");
  const long tg = F.integer(7, 0, long(h.targets.size()), "target");
  e.target = tg == 0 ? -1 : int(tg);
  if (tg && h.targets[size_t(tg - 1)] != e.to) F.fail("target " + F.f[7] + " is not at the move's cell");
  e.first_visit = F.flag(8, "first");
  if (e.first_visit && !tg) F.fail("a first visit without a target");
  return e;
}

CollisionEvent collision_record(const Fields& F, const EventLogHeader& h) {
  F.want(7, "C");
  CollisionEvent e;
  e.t = F.time(1);
  e.a = robot(F, h, 2, "robot a");
  e.b = robot(F, h, 3, "robot b");
  e.cell = F.parse_cell(F.f[4] + ":" + F.f[5], h.grid_side, "cell");
  e.swap = F.flag(6, "swap");
  return e;
}

EndEvent end_record(const Fields& F) {
  if (F.f.size() < 4) F.fail("E record needs at least 4 fields");
  EndEvent e;
  e.t = F.time(1);
  e.events = F.integer(2, 0, 4000000000000L, "events");
  e.status = F.f[3];
  if (e.status != "ok" && e.status != "event_cap" && e.status != "stagnation" && e.status != "error")
    F.fail("unknown status '" + e.status + "'");
  e.reason = F.f.size() > 4 ? F.f[4] : "";
  return e;
}

// An event record (after the header).
LogEvent event_record(const Fields& F, char k, const EventLogHeader& h) {
  switch (k) {
    case 'S': return step_record(F, h);
    case 'W': return wake_record(F, h);
    case 'P': return publish_record(F, h);
    case 'F': return fate_record(F, h);
    case 'M': return move_record(F, h);
    case 'C': return collision_record(F, h);
    case 'E': return end_record(F);
    case 'G':
    case 'N':
    case 'R': F.fail("a header record after the first event");
    default: F.fail(std::string("unknown record type '") + k + "'");
  }
}

}  // namespace

void EventLogParser::feed(const std::string& chunk) {
  partial_ += chunk;
  size_t a = 0;
  for (;;) {
    size_t nl = partial_.find('\n', a);
    if (nl == std::string::npos) break;
    line(partial_.substr(a, nl - a));
    a = nl + 1;
  }
  partial_.erase(0, a);
}

void EventLogParser::finish(bool allow_truncated) {
  const bool cut = !partial_.empty();
  if (cut && !allow_truncated)
    throw InputError(log_.file + ":" + std::to_string(lineno_ + 1) + ": truncated line (no end of line)");
  // A header whose every robot start record is there is complete even if no event follows it (a trial
  // that failed before its first event).
  if (allow_truncated && stage_ == 3 && !header_done_ && int(log_.header.starts.size()) == log_.header.robots)
    header_done_ = true;
  if (stage_ < 3 || !header_done_) {
    if (lineno_ == 0 && !cut) throw InputError(log_.file + ":1: empty event log");
    throw InputError(log_.file + ":" + std::to_string(std::max(lineno_, 1)) + ": truncated: the header is incomplete");
  }
  if (log_.ended) return;
  if (!allow_truncated)
    throw InputError(log_.file + ":" + std::to_string(lineno_) + ": truncated: no end record after the last line");
  double t = 0;
  for (const LogEvent& e : log_.events)  // a delivered fate's time is its due time, not a time reached
    if (!std::holds_alternative<FateEvent>(e)) t = std::max(t, std::visit([](const auto& x) { return x.t; }, e));
  char at[64];
  std::snprintf(at, sizeof at, "%.3f", t);
  log_.truncated_at = t;
  log_.truncation = std::string("no end record after line ") + std::to_string(lineno_) + " (t = " + at + " s" +
                    (cut ? "; a partial last line dropped" : "") + ")";
  partial_.clear();
}

void EventLogParser::line(const std::string& s) {
  ++lineno_;
  Fields F{{}, &log_.file, lineno_};
  if (log_.ended) F.fail("a record after the end record");
  if (s.empty()) F.fail("empty line");
  const char k = s[0];
  if (s.size() < 2 || s[1] != ',') F.fail("not a record (expected a type letter and a comma)");
  F.f = split(s, k == 'E' ? 5 : k == 'N' ? 8 : 64);
  auto& h = log_.header;
  if (stage_ < 3) {
    stage_ = preamble_record(F, k, stage_, h);
    return;
  }
  if (!header_done_) {
    if (header_record(F, k, h)) return;
    if (int(h.starts.size()) != h.robots)
      F.fail("expected " + std::to_string(h.robots) + " robot start records, got " + std::to_string(h.starts.size()));
    header_done_ = true;
  }
  log_.events.push_back(event_record(F, k, h));
  if (k == 'E') log_.ended = true;
  log_.lines.push_back(lineno_);
}

EventLog read_event_log(const std::string& path, bool allow_truncated) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw InputError(path + ": is a folder, not an event log (an event log is a file, e.g. a trial folder's " +
                     kEventLogFile + ")");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot read the event log (" + std::strerror(errno) + ")");
  std::ostringstream ss;
  ss << in.rdbuf();
  EventLogParser p(path);
  p.feed(ss.str());
  p.finish(allow_truncated);
  return std::move(p.log());
}

}  // namespace mrtb
