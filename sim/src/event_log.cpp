// Writing an event log (docs/observing.md): the record formats, the buffered writer with its live-view
// pacing; the reader is event_log_read.cpp.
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

EventLogHeader event_log_header(const TrialSpec& spec, const std::string& clock, double scale) {
  EventLogHeader h;
  h.trial_id = spec.scenario.trial_id;
  h.seed = spec.seed;
  h.grid_side = spec.grid_side;
  h.robots = spec.robots;
  h.clock = clock;
  h.allocator = spec.allocator.name;
  h.bundle_length = spec.allocator.bundle_length;
  h.channel = netem::model_name(spec.channel.loss);
  h.details = true;
  h.loss = one_line(netem::model_text(spec.channel.loss));
  for (auto& [k, name] : names_of(netem::DelayKind{}))
    if (k == spec.channel.delay.kind) h.delay_kind = name;
  h.delay_mean_s = spec.channel.delay.mean_s;
  h.delay_jitter_s = spec.channel.delay.jitter_s;
  h.rate_bytes_per_s = spec.channel.rate.bytes_per_s;
  h.queue_limit = spec.channel.rate.queue_limit;
  h.scale = clock == "realtime" ? scale : 0;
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
  integer(s, h.details ? kEventLogSchema : kEventLogOldestSchema);  // a header without details is schema 1
  s += "\nT,";
  integer(s, h.trial_id);
  s += ',' + std::to_string(h.seed);
  sep_int(s, h.grid_side);
  sep_int(s, h.robots);
  s += ',' + h.clock + ',' + h.allocator;
  sep_int(s, h.bundle_length);
  s += ',' + h.channel + '\n';
  if (h.details) {
    s += "N," + h.delay_kind + ',';
    num(s, h.delay_mean_s);
    s += ',';
    num(s, h.delay_jitter_s);
    s += ',';
    num(s, h.rate_bytes_per_s);
    sep_int(s, h.queue_limit);
    s += ',';
    if (h.clock == "realtime")
      num(s, h.scale);
    else
      s += '-';
    s += ',' + one_line(h.loss) + '\n';
  }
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

EventLogWriter::Options view_writer_options(const ViewPacing& v) {
  EventLogWriter::Options o;
  if (std::isfinite(v.pace) && v.pace > 0) o.pace = v.pace;
  o.control_file = v.control_file;
  if (o.pace > 0 || !o.control_file.empty()) o.flush_ms = 0;  // a live view: every step is visible at once
  return o;
}

}  // namespace mrtb
