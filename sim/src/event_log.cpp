#include "mrtb/sim/event_log.hpp"

#include <time.h>
#include <unistd.h>

#include <fcntl.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "mrtb/core/errors.hpp"
#include "mrtb/core/format.hpp"

namespace mrtb {

namespace {
constexpr size_t kFlushBytes = 32768;  // below malloc's mmap threshold: the buffer is allocated once

int64_t mono_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return int64_t(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

void integer(std::string& s, long v) {
  char b[24];
  auto r = std::to_chars(b, b + sizeof b, v);
  s.append(b, r.ptr);
}
void cell(std::string& s, Cell c) {
  integer(s, c.x);
  s += ':';
  integer(s, c.y);
}
void cells(std::string& s, const std::vector<Cell>& v) {
  if (v.empty()) {
    s += '-';
    return;
  }
  for (size_t i = 0; i < v.size(); ++i) {
    if (i) s += ';';
    cell(s, v[i]);
  }
}
// A path of grid neighbours as its first cell's moves: N (y+1), E (x+1), S (y-1), W (x-1); any other
// path as a cell list.
char dir_letter(Cell d) {
  if (d == Cell{0, 1}) return 'N';
  if (d == Cell{1, 0}) return 'E';
  if (d == Cell{0, -1}) return 'S';
  if (d == Cell{-1, 0}) return 'W';
  return 0;
}
void path_field(std::string& s, const std::vector<Cell>& v, Cell pos) {
  if (v.empty()) {
    s += '-';
    return;
  }
  const size_t mark = s.size();
  bool ok = v.front() == pos;
  if (ok && v.size() == 1) s += '.';  // the robot's own cell only
  for (size_t i = 1; ok && i < v.size(); ++i) {
    const char c = dir_letter(Cell{v[i].x - v[i - 1].x, v[i].y - v[i - 1].y});
    if (!c) ok = false;
    s += c;
  }
  if (!ok) {
    s.resize(mark);
    cells(s, v);
  }
}
void num(std::string& s, double t) {
  char b[32];
  auto r = std::to_chars(b, b + sizeof b, t);  // shortest text that reads back to the same double
  s.append(b, r.ptr);
}
void sep_int(std::string& s, long v) {
  s += ',';
  integer(s, v);
}
std::string one_line(std::string t) {
  for (auto& c : t)
    if (c == '\n' || c == '\r') c = ' ';
  return t;
}
}  // namespace

EventLogHeader event_log_header(const TrialSpec& spec, const std::string& clock) {
  EventLogHeader h;
  h.trial_id = spec.scenario.trial_id;
  h.seed = spec.seed;
  h.grid_side = spec.grid_side;
  h.robots = spec.robots;
  h.clock = clock;
  h.allocator = spec.allocator.name;
  h.bundle_length = spec.allocator.bundle_length;
  h.channel = netem::model_name(spec.channel.loss);
  h.targets = spec.scenario.targets;
  h.starts = spec.starts;
  h.headings.assign(spec.starts.size(), spec.heading);
  return h;
}

template <class T>
void append_rec(std::string& s, const T& e) {
  {
    {
        if constexpr (std::is_same_v<T, StepEvent>) {
          s += "S,";
          num(s, e.t);
          sep_int(s, e.robot);
          sep_int(s, e.pos.x);
          sep_int(s, e.pos.y);
          sep_int(s, e.heading.x);
          sep_int(s, e.heading.y);
          s += ',';
          s += reason_name(e.reason);
          s += e.moved ? ",1," : ",0,";
          if (e.goal)
            cell(s, *e.goal);
          else
            s += '-';
          s += ',';
          cells(s, e.bundle);
          s += ',';
          path_field(s, e.path, e.pos);
        } else if constexpr (std::is_same_v<T, PublishEvent>) {
          s += "P,";
          num(s, e.t);
          sep_int(s, e.sender);
          sep_int(s, long(e.seq));
          sep_int(s, int(e.category));
          sep_int(s, long(e.bytes));
        } else if constexpr (std::is_same_v<T, FateEvent>) {
          s += "F,";
          num(s, e.t);
          sep_int(s, e.sender);
          sep_int(s, long(e.seq));
          sep_int(s, e.receiver);
          if (e.delivered) {
            s += ",d";
          } else {
            s += ",x,";
            s += drop_cause_name(e.cause);
          }
        } else if constexpr (std::is_same_v<T, WakeEvent>) {
          s += "W,";
          num(s, e.t);
          sep_int(s, e.robot);
        } else if constexpr (std::is_same_v<T, MoveEvent>) {
          s += "M,";
          num(s, e.t);
          sep_int(s, e.robot);
          sep_int(s, e.from.x);
          sep_int(s, e.from.y);
          sep_int(s, e.to.x);
          sep_int(s, e.to.y);
          sep_int(s, e.target < 0 ? 0 : e.target);
          s += e.first_visit ? ",1" : ",0";
        } else if constexpr (std::is_same_v<T, CollisionEvent>) {
          s += "C,";
          num(s, e.t);
          sep_int(s, e.a);
          sep_int(s, e.b);
          sep_int(s, e.cell.x);
          sep_int(s, e.cell.y);
          s += e.swap ? ",1" : ",0";
        } else {
          s += "E,";
          num(s, e.t);
          sep_int(s, e.events);
          s += ',';
          s += e.status;
          s += ',';
          s += one_line(e.reason);
        }
    }
  }
}

void append_line(std::string& s, const LogEvent& ev) {
  std::visit([&](const auto& e) { append_rec(s, e); }, ev);
}

std::string event_line(const LogEvent& ev) {
  std::string s;
  append_line(s, ev);
  return s;
}

// ---------------- writer ----------------

EventLogWriter::EventLogWriter(const std::string& path, const EventLogHeader& h, Options o)
    : path_(path), opt_(std::move(o)) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw std::runtime_error("event log " + path + ": cannot write (" + std::strerror(errno) + ")");
  buf_.reserve(kFlushBytes + 4096);
  std::string& s = buf_;
  s += "V,mrtb-events,";
  integer(s, kEventLogSchema);
  s += "\nT,";
  integer(s, h.trial_id);
  s += ',' + std::to_string(h.seed);
  sep_int(s, h.grid_side);
  sep_int(s, h.robots);
  s += ',' + h.clock + ',' + h.allocator;
  sep_int(s, h.bundle_length);
  s += ',' + h.channel + '\n';
  for (size_t i = 0; i < h.targets.size(); ++i) {
    s += 'G';
    sep_int(s, long(i + 1));
    sep_int(s, h.targets[i].x);
    sep_int(s, h.targets[i].y);
    s += '\n';
  }
  for (size_t r = 0; r < h.starts.size(); ++r) {
    const Cell hd = r < h.headings.size() ? h.headings[r] : Cell{1, 0};
    s += 'R';
    sep_int(s, long(r));
    sep_int(s, h.starts[r].x);
    sep_int(s, h.starts[r].y);
    sep_int(s, hd.x);
    sep_int(s, hd.y);
    s += '\n';
  }
  flush();
}

EventLogWriter::~EventLogWriter() {
  if (fd_ >= 0) {
    try {
      flush();
    } catch (...) {}
    ::close(fd_);
  }
}

template <class E>
void EventLogWriter::put(const E& e) {
  append_rec(buf_, e);  // no copy of the record
  buf_ += '\n';
  if (buf_.size() >= kFlushBytes) flush();
}

void EventLogWriter::flush() {
  if (fd_ < 0) return;
  size_t off = 0;
  while (off < buf_.size()) {
    const ssize_t n = ::write(fd_, buf_.data() + off, buf_.size() - off);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw std::runtime_error("event log " + path_ + ": write failed (" + std::strerror(errno) + ")");
    off += size_t(n);
  }
  bytes_ += long(buf_.size());
  buf_.clear();
  last_flush_ns_ = mono_ns();
}

// Live-view pacing and pause; never touches what the trial does.
void EventLogWriter::hold(double t) {
  if (opt_.pace > 0.0) {
    const int64_t now = mono_ns();
    if (pace_start_ns_ < 0) pace_start_ns_ = now - int64_t(t * opt_.pace * 1e9);
    const int64_t due = pace_start_ns_ + int64_t(t * opt_.pace * 1e9);
    if (due > now) {
      flush();
      const int64_t d = due - now;
      timespec ts{time_t(d / 1000000000LL), long(d % 1000000000LL)};
      nanosleep(&ts, nullptr);
    }
  }
  if (!opt_.control_file.empty()) {
    const int64_t t0 = mono_ns();
    if (t0 - last_ctl_ns_ < 20000000LL) return;  // look at most every 20 ms
    last_ctl_ns_ = t0;
    bool paused_once = false;
    for (;;) {
      std::ifstream c(opt_.control_file);
      std::string w;
      if (!(c >> w)) break;
      if (w == "nopace") opt_.pace = 0.0;  // the view has gone: run at full speed
      if (w != "pause") break;
      if (!paused_once) flush();
      paused_once = true;
      timespec ts{0, 50000000L};
      nanosleep(&ts, nullptr);
    }
    if (paused_once && pace_start_ns_ >= 0)  // resume the pace from here, not with a burst
      pace_start_ns_ = mono_ns() - int64_t(t * opt_.pace * 1e9);
  }
}

void EventLogWriter::step(const StepEvent& e) {
  put(e);
  if (opt_.pace > 0.0 || !opt_.control_file.empty()) hold(e.t);
  if (mono_ns() - last_flush_ns_ >= int64_t(opt_.flush_ms) * 1000000LL) flush();
}
void EventLogWriter::wake(const WakeEvent& e) { put(e); }
void EventLogWriter::publish(const PublishEvent& e) { put(e); }
void EventLogWriter::fate(const FateEvent& e) { put(e); }
void EventLogWriter::move(const MoveEvent& e) { put(e); }
void EventLogWriter::collision(const CollisionEvent& e) { put(e); }
void EventLogWriter::end(const EndEvent& e) {
  put(e);
  flush();
  ::close(fd_);
  fd_ = -1;
}

EventLogWriter::Options view_writer_options(const std::string& trial_dir) {
  EventLogWriter::Options o;
  if (const char* p = std::getenv("MRTB_VIEW_PACE")) {
    char* end = nullptr;
    const double v = std::strtod(p, &end);
    if (end != p && std::isfinite(v) && v > 0) o.pace = v;
  }
  (void)trial_dir;
  if (const char* c = std::getenv("MRTB_VIEW_CONTROL"); c && *c) o.control_file = c;
  if (o.pace > 0 || !o.control_file.empty()) o.flush_ms = 0;  // a live view: every step is visible at once
  return o;
}

// ---------------- reader ----------------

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
      Cell d = c == 'N' ? Cell{0, 1} : c == 'E' ? Cell{1, 0} : c == 'S' ? Cell{0, -1} : c == 'W' ? Cell{-1, 0} : Cell{9, 9};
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

void EventLogParser::finish() {
  if (!partial_.empty())
    throw InputError(log_.file + ":" + std::to_string(lineno_ + 1) + ": truncated line (no end of line)");
  if (stage_ < 2 || !header_done_) {
    if (lineno_ == 0) throw InputError(log_.file + ":1: empty event log");
    throw InputError(log_.file + ":" + std::to_string(lineno_) + ": truncated: the header is incomplete");
  }
  if (!log_.ended)
    throw InputError(log_.file + ":" + std::to_string(lineno_) + ": truncated: no end record after the last line");
}

void EventLogParser::line(const std::string& s) {
  ++lineno_;
  Fields F{{}, &log_.file, lineno_};
  if (log_.ended) F.fail("a record after the end record");
  if (s.empty()) F.fail("empty line");
  const char k = s[0];
  if (s.size() < 2 || s[1] != ',') F.fail("not a record (expected a type letter and a comma)");
  F.f = split(s, k == 'E' ? 5 : 64);
  auto& h = log_.header;
  if (stage_ == 0) {
    if (k != 'V' || F.f.size() != 3 || F.f[1] != "mrtb-events") F.fail("not an mrtb event log (no V,mrtb-events header)");
    h.schema = int(F.integer(2, 0, 1000000, "schema"));
    if (h.schema != kEventLogSchema)
      F.fail("schema " + std::to_string(h.schema) + " (this mrtb reads schema " + std::to_string(kEventLogSchema) + ")");
    stage_ = 1;
    return;
  }
  if (stage_ == 1) {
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
    stage_ = 2;
    return;
  }
  const int side = h.grid_side, n = h.robots;
  if (!header_done_) {
    if (k == 'G') {
      F.want(4, "G");
      if (F.integer(1, 1, 1000000, "target index") != long(h.targets.size()) + 1) F.fail("target index out of order");
      h.targets.push_back(F.parse_cell(F.f[2] + ":" + F.f[3], side, "target cell"));
      return;
    }
    if (k == 'R') {
      F.want(6, "R");
      if (F.integer(1, 0, n - 1, "robot") != long(h.starts.size())) F.fail("robot start out of order");
      h.starts.push_back(F.parse_cell(F.f[2] + ":" + F.f[3], side, "start cell"));
      h.headings.push_back(Cell{int(F.integer(4, -1, 1, "heading")), int(F.integer(5, -1, 1, "heading"))});
      return;
    }
    if (int(h.starts.size()) != n)
      F.fail("expected " + std::to_string(n) + " robot start records, got " + std::to_string(h.starts.size()));
    header_done_ = true;
  }
  auto robot = [&](size_t i, const char* what) { return int(F.integer(i, 0, n - 1, what)); };
  switch (k) {
    case 'S': {
      F.want(12, "S");
      StepEvent e;
      e.t = F.time(1);
      e.robot = robot(2, "robot");
      e.pos = F.parse_cell(F.f[3] + ":" + F.f[4], side, "position");
      e.heading = Cell{int(F.integer(5, -1, 1, "heading")), int(F.integer(6, -1, 1, "heading"))};
      if (!parse_reason(F.f[7], e.reason)) F.fail("unknown step reason '" + F.f[7] + "'");
      e.moved = F.flag(8, "moved");
      if (F.f[9] != "-") e.goal = F.parse_cell(F.f[9], side, "goal");
      e.bundle = F.cell_list(10, side, "bundle");
      e.path = F.path(11, e.pos, side);
      log_.events.push_back(e);
      break;
    }
    case 'W': {
      F.want(3, "W");
      WakeEvent e;
      e.t = F.time(1);
      e.robot = robot(2, "robot");
      log_.events.push_back(e);
      break;
    }
    case 'P': {
      F.want(6, "P");
      PublishEvent e;
      e.t = F.time(1);
      e.sender = robot(2, "sender");
      e.seq = uint32_t(F.integer(3, 1, 4294967295L, "seq"));
      e.category = Category(F.integer(4, 0, kCategoryCount - 1, "category"));
      e.bytes = uint32_t(F.integer(5, 0, 4294967295L, "bytes"));
      log_.events.push_back(e);
      break;
    }
    case 'F': {
      if (F.f.size() == 6 && F.f[5] == "d") {
      } else if (F.f.size() == 7 && F.f[5] == "x") {
      } else {
        F.fail("F record: expected ...,d or ...,x,cause");
      }
      FateEvent e;
      e.t = F.time(1);
      e.sender = robot(2, "sender");
      e.seq = uint32_t(F.integer(3, 1, 4294967295L, "seq"));
      e.receiver = robot(4, "receiver");
      if (e.receiver == e.sender) F.fail("receiver is the sender");
      e.delivered = F.f[5] == "d";
      if (!e.delivered && !parse_cause(F.f[6], e.cause)) F.fail("unknown drop cause '" + F.f[6] + "'");
      log_.events.push_back(e);
      break;
    }
    case 'M': {
      F.want(9, "M");
      MoveEvent e;
      e.t = F.time(1);
      e.robot = robot(2, "robot");
      e.from = F.parse_cell(F.f[3] + ":" + F.f[4], side, "from cell");
      e.to = F.parse_cell(F.f[5] + ":" + F.f[6], side, "to cell");
      const long tg = F.integer(7, 0, long(h.targets.size()), "target");
      e.target = tg == 0 ? -1 : int(tg);
      if (tg && h.targets[size_t(tg - 1)] != e.to) F.fail("target " + F.f[7] + " is not at the move's cell");
      e.first_visit = F.flag(8, "first");
      if (e.first_visit && !tg) F.fail("a first visit without a target");
      log_.events.push_back(e);
      break;
    }
    case 'C': {
      F.want(7, "C");
      CollisionEvent e;
      e.t = F.time(1);
      e.a = robot(2, "robot a");
      e.b = robot(3, "robot b");
      e.cell = F.parse_cell(F.f[4] + ":" + F.f[5], side, "cell");
      e.swap = F.flag(6, "swap");
      log_.events.push_back(e);
      break;
    }
    case 'E': {
      if (F.f.size() < 4) F.fail("E record needs at least 4 fields");
      EndEvent e;
      e.t = F.time(1);
      e.events = F.integer(2, 0, 4000000000000L, "events");
      e.status = F.f[3];
      if (e.status != "ok" && e.status != "event_cap" && e.status != "stagnation" && e.status != "error")
        F.fail("unknown status '" + e.status + "'");
      e.reason = F.f.size() > 4 ? F.f[4] : "";
      log_.events.push_back(e);
      log_.ended = true;
      break;
    }
    case 'G':
    case 'R': F.fail("a header record after the first event");
    default: F.fail(std::string("unknown record type '") + k + "'");
  }
  log_.lines.push_back(lineno_);
}

EventLog read_event_log(const std::string& path) {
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
  p.finish();
  return std::move(p.log());
}

}  // namespace mrtb
