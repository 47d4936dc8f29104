#include "mrtb/orchestrator/observe.hpp"

#include <algorithm>
#include <filesystem>
#include <sstream>
#include <string>

#include "mrtb/core/errors.hpp"
#include "mrtb/core/format.hpp"

#include "observe_text.hpp"

namespace mrtb {

namespace fs = std::filesystem;
using observe_text::fixed;
using observe_text::id2;

ReplayState::ReplayState(const EventLogHeader& header) : h(header) {
  const size_t n = size_t(h.robots);
  pos = h.starts;
  heading = h.headings;
  goal.assign(n, std::nullopt);
  bundle.assign(n, {});
  path.assign(n, {});
  steps.assign(n, 0);
  found.assign(n, 0);
  finder.assign(h.targets.size(), -1);
  found_at.assign(h.targets.size(), 0.0);
  visits.assign(h.targets.size(), 0);
  link_sent.assign(n * n, 0);
  link_dropped.assign(n * n, 0);
  link_delivered.assign(n * n, 0);
  trail.resize(n);
  for (size_t r = 0; r < n; ++r) trail[r].push_back(pos[r]);
}

// Deliveries due by the wake's clock are handed over (and counted) at the wake: the engine's rule
// (model.md §4.2: due <= clock + 1e-12).
void ReplayState::pump(double t) {
  auto keep = pending_.begin();
  for (auto& d : pending_) {
    if (d.t <= t + 1e-12)
      link_delivered[size_t(d.link)] += 1;
    else
      *keep++ = d;
  }
  pending_.erase(keep, pending_.end());
}

void ReplayState::apply(const LogEvent& ev) {
  const int n = h.robots;
  std::visit(
      [&](const auto& e) {
        using T = std::decay_t<decltype(e)>;
        if constexpr (std::is_same_v<T, WakeEvent>) {
          wakes_ = true;
          clock = e.t;
          pump(e.t);
        } else if constexpr (std::is_same_v<T, StepEvent>) {
          ++events;
          clock = std::max(clock, e.t);
          pos[size_t(e.robot)] = e.pos;
          heading[size_t(e.robot)] = e.heading;
          goal[size_t(e.robot)] = e.goal;
          bundle[size_t(e.robot)] = e.bundle;
          path[size_t(e.robot)] = e.path;
          if (!wakes_) pump(e.t);  // a log without wake records (real time): delivered when due
        } else if constexpr (std::is_same_v<T, PublishEvent>) {
          ++published;
        } else if constexpr (std::is_same_v<T, FateEvent>) {
          const int link = e.sender * n + e.receiver;
          link_sent[size_t(link)] += 1;
          if (!e.delivered)
            link_dropped[size_t(link)] += 1;
          else
            pending_.push_back(Due{e.t, link});
        } else if constexpr (std::is_same_v<T, MoveEvent>) {
          clock = std::max(clock, e.t);
          pos[size_t(e.robot)] = e.to;
          heading[size_t(e.robot)] = Cell{e.to.x - e.from.x, e.to.y - e.from.y};
          steps[size_t(e.robot)] += 1;
          trail[size_t(e.robot)].push_back(e.to);
          if (e.target > 0) {
            visits[size_t(e.target - 1)] += 1;
            if (e.first_visit) {
              finder[size_t(e.target - 1)] = e.robot;
              found_at[size_t(e.target - 1)] = e.t;
              found[size_t(e.robot)] += 1;
            }
          }
        } else if constexpr (std::is_same_v<T, CollisionEvent>) {
          ++collisions;
        } else {
          ended = true;
          clock = e.t;
          status = e.status;
          reason = e.reason;
          if (!wakes_) pump(e.t);
        }
      },
      ev);
}

size_t records_until(const EventLog& log, double t) {
  for (size_t i = 0; i < log.events.size(); ++i) {
    const LogEvent& e = log.events[i];
    double key;
    if (auto* f = std::get_if<FateEvent>(&e)) {
      if (f->delivered) continue;  // its time is the due time, ahead of the wake that published it
      key = f->t;
    } else {
      key = std::visit([](const auto& x) { return x.t; }, e);
    }
    if (key > t + 1e-12) return i;
  }
  return log.events.size();
}

ReplayState state_after(const EventLog& log, size_t records) {
  ReplayState s(log.header);
  for (size_t i = 0; i < records && i < log.events.size(); ++i) s.apply(log.events[i]);
  if (records >= log.events.size()) s.truncation = log.truncation;
  return s;
}

std::string state_word(const ReplayState& s) {
  if (s.ended) return s.status;
  return s.truncation.empty() ? "running" : "truncated";
}

namespace {
char robot_char(int r) { return r < 10 ? char('0' + r) : r < 36 ? char('A' + r - 10) : '?'; }
char heading_char(Cell d) {
  if (d == Cell{0, 1}) return '^';
  if (d == Cell{1, 0}) return '>';
  if (d == Cell{0, -1}) return 'v';
  if (d == Cell{-1, 0}) return '<';
  return '?';
}
std::string cell_text(Cell c) { return "(" + std::to_string(c.x) + "," + std::to_string(c.y) + ")"; }
}  // namespace

std::vector<std::string> grid_rows(const ReplayState& s, bool paths) {
  const int g = s.h.grid_side;
  // Three characters a cell (two of content, a space), so neighbouring cells never run together.
  std::vector<std::string> cells(size_t(g * g), ".  ");
  auto at = [&](Cell c) -> std::string& { return cells[size_t((g - 1 - c.y) * g + c.x)]; };
  if (paths)
    for (int r = 0; r < s.h.robots; ++r)
      for (size_t i = 1; i < s.path[size_t(r)].size(); ++i)
        at(s.path[size_t(r)][i]) = std::string(1, r < 26 ? char('a' + r) : '*') + "  ";
  for (size_t t = 0; t < s.h.targets.size(); ++t)
    at(s.h.targets[t]) = s.finder[t] < 0 ? std::string("[] ") : std::string("#") + robot_char(s.finder[t]) + " ";
  for (int r = 0; r < s.h.robots; ++r)
    at(s.pos[size_t(r)]) = std::string(1, robot_char(r)) + heading_char(s.heading[size_t(r)]) + " ";
  std::vector<std::string> rows;
  for (int y = 0; y < g; ++y) {
    std::string row;
    for (int x = 0; x < g; ++x) row += cells[size_t(y * g + x)];
    rows.push_back(row);
  }
  return rows;
}

std::string render_frame(const ReplayState& s, const FrameOptions& o) {
  std::ostringstream out;
  const int n = s.h.robots, g = s.h.grid_side;
  int done = 0;
  for (int f : s.finder) done += f >= 0;
  long sent = 0, dropped = 0, delivered = 0;
  for (size_t i = 0; i < s.link_sent.size(); ++i) {
    sent += s.link_sent[i];
    dropped += s.link_dropped[i];
    delivered += s.link_delivered[i];
  }
  out << "trial " << s.h.trial_id << "  seed " << s.h.seed << "  " << s.h.allocator << " B=" << s.h.bundle_length << "  "
      << s.h.channel << "  t=" << fixed(s.clock, 3) << " s  event " << s.events << "  targets " << done << "/"
      << s.h.targets.size();
  if (s.collisions > 0) out << "  " << s.collisions << (s.collisions == 1 ? " collision" : " collisions");
  out << "  " << state_word(s) << "\n";
  out << "   +" << std::string(size_t(3 * g), '-') << "+\n";
  auto rows = grid_rows(s, o.paths);
  for (int y = 0; y < g; ++y) {
    char lab[16];
    std::snprintf(lab, sizeof lab, "%2d |", g - 1 - y);
    out << lab << rows[size_t(y)] << "|\n";
  }
  out << "   +" << std::string(size_t(3 * g), '-') << "+\n";
  out << "   x 0.." << g - 1 << " left to right, y up; robot = id + heading (^ > v <), [] open target, #r visited by r"
      << (o.paths ? ", a b c.. planned path of robot 0 1 2.." : "") << "\n";
  out << "robot cell     hd goal     steps found bundle\n";
  for (int r = 0; r < n; ++r) {
    char b[96];
    std::snprintf(b, sizeof b, "%-5s %-8s %-2c %-8s %5d %5d ", id2(r).c_str(), cell_text(s.pos[size_t(r)]).c_str(),
                  heading_char(s.heading[size_t(r)]), s.goal[size_t(r)] ? cell_text(*s.goal[size_t(r)]).c_str() : "-",
                  s.steps[size_t(r)], s.found[size_t(r)]);
    std::string bl;
    for (auto& c : s.bundle[size_t(r)]) bl += cell_text(c);
    out << b << (bl.empty() ? "-" : bl) << "\n";
  }
  out << "messages: " << s.published << " published, " << sent << " copies on links, " << delivered << " delivered, "
      << dropped << " dropped\n";
  out << "copies/dropped    ";  // per link: copies carried / dropped
  for (int r = 0; r < n; ++r) out << "  to " << id2(r) << "    ";
  out << "\n";
  for (int a = 0; a < n; ++a) {
    out << "  from " << id2(a) << "          ";
    for (int b = 0; b < n; ++b) {
      char cellb[32];
      if (a == b)
        std::snprintf(cellb, sizeof cellb, "%-12s", "-");
      else
        std::snprintf(cellb, sizeof cellb, "%-12s",
                      (std::to_string(s.link_sent[size_t(a * n + b)]) + "/" + std::to_string(s.link_dropped[size_t(a * n + b)])).c_str());
      out << cellb;
    }
    out << "\n";
  }
  out << "targets:";
  for (size_t t = 0; t < s.h.targets.size(); ++t) {
    if (t % 4 == 0) out << "\n ";
    std::string d = std::to_string(t + 1) + " " + cell_text(s.h.targets[t]) + " " +
                    (s.finder[t] < 0 ? std::string("open") : "by " + id2(s.finder[t]) + " at " + fixed(s.found_at[t], 2));
    char b[64];
    std::snprintf(b, sizeof b, " %-26s", d.c_str());
    out << b;
  }
  out << "\n";
  if (s.ended && !s.reason.empty()) out << "end: " << s.reason << "\n";
  if (!s.truncation.empty())
    out << "log truncated: " << s.truncation << "; the trial's processes stopped before its end, shown up to "
        << "the last complete record\n";
  // Lines cut to the width asked for, without the padding's trailing spaces.
  std::istringstream in(out.str());
  std::string line, text;
  while (std::getline(in, line)) {
    if (o.width > 0 && line.size() > size_t(o.width)) line.resize(size_t(o.width));
    line.erase(line.find_last_not_of(' ') + 1);
    text += line + "\n";
  }
  return text;
}

std::string event_log_path(const std::string& p) {
  std::error_code ec;
  if (fs::is_directory(p, ec)) return (fs::path(p) / kEventLogFile).string();
  return p;
}

}  // namespace mrtb
