#include "mrtb/orchestrator/observe.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <utility>

#include "mrtb/core/errors.hpp"

namespace mrtb {

namespace fs = std::filesystem;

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
std::string id2(int r) {
  char b[16];
  std::snprintf(b, sizeof b, "%02d", r);
  return b;
}
char robot_char(int r) { return r < 10 ? char('0' + r) : r < 36 ? char('A' + r - 10) : '?'; }
char heading_char(Cell d) {
  if (d == Cell{0, 1}) return '^';
  if (d == Cell{1, 0}) return '>';
  if (d == Cell{0, -1}) return 'v';
  if (d == Cell{-1, 0}) return '<';
  return '?';
}
std::string cell_text(Cell c) { return "(" + std::to_string(c.x) + "," + std::to_string(c.y) + ")"; }
std::string fixed(double v, int prec) {
  char b[48];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}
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
      << s.h.targets.size() << "  " << state_word(s) << "\n";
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

// ---------------- the picture ----------------

namespace {

// A staging folder removed when it goes out of scope.
struct Staging {
  fs::path dir;
  ~Staging() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

// The picture's data: a path per robot, the targets, the message copies per link (gnuplot indices).
void write_plot_data(const fs::path& dat, const EventLog& log, const ReplayState& s) {
  const int n = s.h.robots;
  std::ofstream d(dat);
  d << "# mrtb trajectory data of trial " << s.h.trial_id << " (" << log.file << ")\n";
  for (int r = 0; r < n; ++r) {
    d << "# index " << r << ": robot " << id2(r) << " path (x y step)\n";
    const auto& tr = s.trail[size_t(r)];
    for (size_t i = 0; i < tr.size(); ++i) d << tr[i].x << " " << tr[i].y << " " << i << "\n";
    d << "\n\n";
  }
  d << "# index " << n << ": targets (x y index finder time_s label)\n";
  for (size_t t = 0; t < s.h.targets.size(); ++t) {
    const std::string label = "T" + std::to_string(t + 1) +
                              (s.finder[t] < 0 ? std::string(" open") : " r" + id2(s.finder[t]) + " " + fixed(s.found_at[t], 1) + "s");
    d << s.h.targets[t].x << " " << s.h.targets[t].y << " " << t + 1 << " " << s.finder[t] << " "
      << (s.finder[t] < 0 ? std::string("NaN") : fixed(s.found_at[t], 3)) << " \"" << label << "\"\n";
  }
  d << "\n\n# index " << n + 1 << ": links (position sender receiver copies dropped label)\n";
  int k = 0;
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b)
      if (a != b)
        d << k++ << " " << a << " " << b << " " << s.link_sent[size_t(a * n + b)] << " "
          << s.link_dropped[size_t(a * n + b)] << " \"" << a << ">" << b << "\"\n";
}

// The picture's gnuplot script: trajectories and targets beside the copies per link.
void write_plot_script(const fs::path& gp, const fs::path& dat, const fs::path& o, const ReplayState& s) {
  const int n = s.h.robots, g = s.h.grid_side;
  const std::string ext = o.extension().string();
  std::ofstream p(gp);
  p << "# gnuplot script of the trajectory picture (mrtb replay --plot); re-run: gnuplot " << gp.filename().string()
    << "\n";
  if (ext == ".png")
    p << "if (strstrt(GPVAL_TERMINALS, 'pngcairo') > 0) { set terminal pngcairo size 1400,700 font ',10' } else "
         "{ set terminal png size 1400,700 }\n";
  else
    p << "set terminal svg size 1400,700 font 'sans,10'\n";
  p << "set output '" << o.filename().string() << "'\n"
    << "set multiplot layout 1,2 title 'trial " << s.h.trial_id << "  " << s.h.allocator << " B=" << s.h.bundle_length
    << "  " << s.h.channel << "  t = " << fixed(s.clock, 1) << " s  "
    << (s.truncation.empty() ? s.status : "log truncated at t = " + fixed(s.clock, 1) + " s") << "' noenhanced\n"
    << "set size ratio -1\nset xrange [-0.5:" << g - 0.5 << "]\nset yrange [-0.5:" << g - 0.5 << "]\n"
    << "set xtics 0,2," << g - 1 << "\nset ytics 0,2," << g - 1 << "\nset grid front lc rgb '#dddddd'\n"
    << "set key outside bottom center horizontal noenhanced\nset title 'trajectories and targets' noenhanced\n"
    << "plot ";
  for (int r = 0; r < n; ++r)
    p << "'" << dat.filename().string() << "' index " << r << " using ($1+" << fixed(0.08 * (r - (n - 1) / 2.0), 2)
      << "):($2+" << fixed(0.08 * (r - (n - 1) / 2.0), 2) << ") with linespoints lw 2 pt 7 ps 0.4 lc " << r + 1
      << " title 'robot " << id2(r) << "', \\\n     '" << dat.filename().string() << "' index " << r
      << " every ::0::0 using 1:2 with points pt 6 ps 2.2 lw 2 lc " << r + 1 << " notitle, \\\n     ";
  p << "'" << dat.filename().string() << "' index " << n
    << " using 1:2 with points pt 5 ps 1.6 lc rgb 'black' title 'target', \\\n     '" << dat.filename().string()
    << "' index " << n << " using 1:2:6 with labels offset 0,1.1 font ',8' noenhanced notitle\n";
  p << "set size noratio\nunset xrange\nunset yrange\nset autoscale\nset xtics rotate by -45 autojustify\n"
    << "set title 'message copies per link (sender>receiver)'\nset style data histograms\nset style histogram clustered\n"
    << "set style fill solid 0.8\nset ytics auto\nset grid ytics\nset yrange [0:*]\n"
    << "plot '" << dat.filename().string() << "' index " << n + 1
    << " using 4:xtic(6) title 'copies' lc rgb '#4c72b0', '' index " << n + 1
    << " using 5 title 'dropped' lc rgb '#dd5555'\nunset multiplot\n";
}

// Runs gnuplot on the script in `dir`, its output in `logf`; returns its wait status.
int run_gnuplot(const std::string& gnuplot, const fs::path& dir, const fs::path& gp, const std::string& logf) {
  pid_t pid = ::fork();
  if (pid == 0) {
    if (::chdir(dir.c_str()) != 0) ::_exit(126);
    int fd = ::open(logf.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      ::dup2(fd, 1);
      ::dup2(fd, 2);
    }
    ::execl(gnuplot.c_str(), gnuplot.c_str(), gp.filename().c_str(), (char*)nullptr);
    ::_exit(127);
  }
  int st = 0;
  if (pid < 0 || ::waitpid(pid, &st, 0) < 0) throw std::runtime_error("cannot run " + gnuplot);
  return st;
}

}  // namespace

void plot_trial(const EventLog& log, const OutputTarget& picture, const std::string& gnuplot) {
  OutputTarget pic = picture;
  pic.folder = false;
  const fs::path o = target_path(pic.path);
  const std::string ext = o.extension().string();
  if (ext != ".png" && ext != ".svg")
    throw InputError((pic.option.empty() ? "" : pic.option + ": ") + pic.what + " " + o.string() +
                     ": the picture must be a .png or .svg file");
  // The picture and its siblings, each by the file rule, all checked before anything is written; they
  // are made in a staging folder beside them and moved into place at the end.
  const std::string stem = o.stem().string();
  auto sibling = [&](const std::string& suffix, const std::string& what) {
    OutputTarget t = pic;
    t.path = (o.parent_path() / (stem + suffix)).string();
    t.what = what;
    return t;
  };
  const OutputTarget dat_t = sibling(".dat", "picture data"), gp_t = sibling(".gp", "picture script"),
                     log_t = sibling(".gnuplot.log", "gnuplot log");
  for (const OutputTarget* t : {&std::as_const(pic), &dat_t, &gp_t, &log_t}) check_writable(*t);
  ReplayState s = state_after(log, log.events.size());
  fs::create_directories(o.parent_path());
  const Staging staging{make_staging_folder(o, 0700)};
  const fs::path dir = staging.dir;
  const fs::path dat = dir / (stem + ".dat"), gp = dir / (stem + ".gp");
  write_plot_data(dat, log, s);
  write_plot_script(gp, dat, o, s);
  const std::string logf = (dir / (stem + ".gnuplot.log")).string();
  const int st = run_gnuplot(gnuplot, dir, gp, logf);
  std::string msg;
  {
    std::ifstream l(logf);
    std::getline(l, msg);
  }
  const bool drawn = WIFEXITED(st) && WEXITSTATUS(st) == 0 && fs::exists(dir / o.filename());
  // The data and the script go in place either way (to draw it again by hand), then the log when
  // gnuplot said something (an empty one goes, and so does an earlier one that --force replaces).
  place_output_file(dat_t, dat);
  place_output_file(gp_t, gp);
  std::error_code ec;
  if (fs::file_size(logf, ec) > 0)
    place_output_file(log_t, logf);
  else if (log_t.force && fs::is_regular_file(fs::symlink_status(target_path(log_t.path), ec)))
    fs::remove(target_path(log_t.path), ec);
  if (!drawn)
    throw std::runtime_error(gnuplot + " failed" + (WIFEXITED(st) && WEXITSTATUS(st) == 127 ? " (not found)" : "") +
                             (msg.empty() ? "" : ": " + msg) + " (see " + target_path(log_t.path).string() + ")");
  place_output_file(pic, dir / o.filename());
}

}  // namespace mrtb
