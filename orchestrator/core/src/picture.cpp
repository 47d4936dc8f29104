// The trajectory picture of a trial (plot_trial, mrtb/orchestrator/observe.hpp): the map, the copies
// per link and the timeline of every message copy, drawn by gnuplot from the event log.
#include "mrtb/orchestrator/observe.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <utility>

#include "mrtb/core/errors.hpp"
#include "mrtb/core/format.hpp"

#include "observe_text.hpp"

namespace mrtb {

namespace fs = std::filesystem;
using observe_text::fixed;
using observe_text::id2;

namespace {

// A staging folder removed when it goes out of scope.
struct Staging {
  fs::path dir;
  ~Staging() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

// The timeline's rows: one per directed link while there are at most this many links (6 robots), else
// one per receiver (the bar chart groups the same way).
constexpr int kMaxLinkRows = 30;

// What the picture shows, worked out once from the log: the rows of the timeline and the bar chart,
// the fates and collisions placed on them, the time axis.
struct PlotLayout {
  bool per_link = true;
  int rows = 0;
  std::vector<std::string> row_label;
  int row_of(int sender, int receiver, int n) const {
    return per_link ? sender * (n - 1) + (receiver < sender ? receiver : receiver - 1) : receiver;
  }
  // Fates by kind: 0 delivered, 1 + DropCause (model, partition, blackout, queue, late).
  static constexpr int kKinds = 6;
  std::vector<const FateEvent*> fates;
  long kind_count[kKinds] = {};
  std::vector<const CollisionEvent*> collisions;
  // Runs of a cut on a row: two or more partition (or blackout) drops of that row in time order, with
  // no other drop and no delivery of a droppable message between them (a message of a category the log
  // never shows dropped is taken as protected: it passes a cut); drawn as a band from the first to the
  // last.
  struct Band {
    double t0, t1;
    int row, kind;
  };
  std::vector<Band> bands;
  double t_end = 0;
};

int fate_kind(const FateEvent& f) { return f.delivered ? 0 : 1 + int(f.cause); }
const char* kind_word(int k) { return k == 0 ? "delivered" : drop_cause_name(DropCause(k - 1)); }

PlotLayout plot_layout(const EventLog& log, const ReplayState& s) {
  const int n = s.h.robots;
  PlotLayout L;
  L.per_link = n * (n - 1) <= kMaxLinkRows;
  if (L.per_link) {
    for (int a = 0; a < n; ++a)
      for (int b = 0; b < n; ++b)
        if (a != b) L.row_label.push_back(std::to_string(a) + ">" + std::to_string(b));
  } else {
    for (int r = 0; r < n; ++r) L.row_label.push_back("to " + id2(r));
  }
  L.rows = int(L.row_label.size());
  L.t_end = s.clock;
  std::map<std::pair<int, uint32_t>, int> category;  // (sender, seq) -> category
  std::set<int> droppable;                            // categories dropped somewhere in the log
  for (const LogEvent& e : log.events) {
    if (auto* m = std::get_if<PublishEvent>(&e)) {
      category[{m->sender, m->seq}] = int(m->category);
    } else if (auto* f = std::get_if<FateEvent>(&e)) {
      if (!f->delivered) {
        auto c = category.find({f->sender, f->seq});
        if (c != category.end()) droppable.insert(c->second);
      }
      L.fates.push_back(f);
      ++L.kind_count[fate_kind(*f)];
      L.t_end = std::max(L.t_end, f->t);
    } else if (auto* c = std::get_if<CollisionEvent>(&e)) {
      L.collisions.push_back(c);
    }
  }
  std::vector<std::vector<const FateEvent*>> by_row(size_t(L.rows));
  for (const FateEvent* f : L.fates) {
    auto c = category.find({f->sender, f->seq});
    if (!f->delivered || c == category.end() || droppable.count(c->second))
      by_row[size_t(L.row_of(f->sender, f->receiver, n))].push_back(f);
  }
  const int cut_kinds[] = {1 + int(DropCause::Partition), 1 + int(DropCause::Blackout)};
  for (int row = 0; row < L.rows; ++row) {
    auto& v = by_row[size_t(row)];
    std::stable_sort(v.begin(), v.end(), [](const FateEvent* a, const FateEvent* b) { return a->t < b->t; });
    for (size_t i = 0; i < v.size();) {
      const int k = fate_kind(*v[i]);
      size_t j = i + 1;
      while (j < v.size() && fate_kind(*v[j]) == k) ++j;
      if (j - i >= 2 && std::find(std::begin(cut_kinds), std::end(cut_kinds), k) != std::end(cut_kinds))
        L.bands.push_back({v[i]->t, v[j - 1]->t, row, k});
      i = j;
    }
  }
  return L;
}

// The picture's data, in gnuplot indices: a path per robot, the targets, the message copies per link
// (or per receiver), every fate on the timeline, the collisions.
void write_plot_data(const fs::path& dat, const EventLog& log, const ReplayState& s, const PlotLayout& L) {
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
  std::vector<long> copies(size_t(L.rows)), dropped(size_t(L.rows));
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b)
      if (a != b) {
        copies[size_t(L.row_of(a, b, n))] += s.link_sent[size_t(a * n + b)];
        dropped[size_t(L.row_of(a, b, n))] += s.link_dropped[size_t(a * n + b)];
      }
  d << "\n\n# index " << n + 1 << ": " << (L.per_link ? "links" : "receivers")
    << " (position copies dropped label)\n";
  for (int k = 0; k < L.rows; ++k)
    d << k << " " << copies[size_t(k)] << " " << dropped[size_t(k)] << " \"" << L.row_label[size_t(k)] << "\"\n";
  d << "\n\n# index " << n + 2 << ": fates, one per message copy (t_s row sender receiver kind word; row: "
    << (L.per_link ? "the directed link" : "the receiver")
    << "; kind 0 delivered at its due time, 1 model, 2 partition, 3 blackout, 4 queue, 5 late: dropped at t)\n";
  for (const FateEvent* f : L.fates)
    d << py_repr(f->t) << " " << L.row_of(f->sender, f->receiver, n) << " " << f->sender << " " << f->receiver << " "
      << fate_kind(*f) << " " << kind_word(fate_kind(*f)) << "\n";
  d << "\n\n# index " << n + 3 << ": cut bands (t0_s t1_s row kind word: a run of partition or blackout drops on a row)\n";
  for (const auto& b : L.bands)
    d << py_repr(b.t0) << " " << py_repr(b.t1) << " " << b.row << " " << b.kind << " " << kind_word(b.kind) << "\n";
  d << "\n\n# index " << n + 4 << ": collisions (x y t_s a b swap label)\n";
  for (const CollisionEvent* c : L.collisions)
    d << c->cell.x << " " << c->cell.y << " " << py_repr(c->t) << " " << c->a << " " << c->b << " " << int(c->swap)
      << " \"collision " << id2(c->a) << (c->swap ? "<>" : "/") << id2(c->b) << " " << fixed(c->t, 1) << "s\"\n";
}

// The shortest text that reads back to the same double ("10", "0.25").
std::string short_num(double v) {
  char b[32];
  auto r = std::to_chars(b, b + sizeof b, v);
  return std::string(b, r.ptr);
}

// A gnuplot double-quoted string ("\n" a line break).
std::string gq(const std::string& t) {
  std::string o = "\"";
  for (char c : t) {
    if (c == '\n') {
      o += "\\n";
      continue;
    }
    if (c == '"' || c == '\\') o += '\\';
    o += c;
  }
  return o + "\"";
}

// The picture's title: the trial and its end, the allocator, the loss model with its parameters, the
// delay, the rate limit and the clock, as the log's header records them.
std::string plot_title(const ReplayState& s) {
  const EventLogHeader& h = s.h;
  std::string l1 = "trial " + std::to_string(h.trial_id) + "  seed " + std::to_string(h.seed) + "  " +
                   std::to_string(h.robots) + " robots  allocator " + h.allocator + " B=" +
                   std::to_string(h.bundle_length) + "  " +
                   (!s.truncation.empty() ? "log truncated at t = " + fixed(s.clock, 1) + " s"
                    : s.ended             ? "ended " + s.status + " at t = " + fixed(s.clock, 1) + " s"
                                          : "t = " + fixed(s.clock, 1) + " s") +
                   (s.collisions ? "  " + std::to_string(s.collisions) + " collision" + (s.collisions == 1 ? "" : "s") : "");
  std::string l2, l3;
  const std::string clock =
      h.clock == "realtime"
          ? "clock realtime" + (h.details ? " at scale " + short_num(h.scale) + " (wall s per simulated s)" : std::string())
          : "clock virtual";
  if (h.details) {
    l2 = "loss " + h.loss;
    l3 = "delay " + h.delay_kind + " " +
         (h.delay_kind == "fixed" ? short_num(h.delay_mean_s) + " s"
                                  : "mean " + short_num(h.delay_mean_s) + " s " +
                                        (h.delay_kind == "normal" ? "sd " : "jitter +-") + short_num(h.delay_jitter_s) +
                                        " s") +
         "   rate " +
         (h.rate_bytes_per_s > 0 ? short_num(h.rate_bytes_per_s) + " B/s queue " + std::to_string(h.queue_limit)
                                 : std::string("unlimited")) +
         "   " + clock;
  } else {
    l2 = "loss " + h.channel + " (a schema-1 log: parameters, delay and rate not recorded)";
    l3 = clock;
  }
  return l1 + "\n" + l2 + "\n" + l3;
}

// The picture's gnuplot script: the trajectories, targets and collisions beside the copies per link,
// above the timeline of every message copy's fate.
void write_plot_script(const fs::path& gp, const fs::path& dat, const fs::path& o, const ReplayState& s,
                       const PlotLayout& L) {
  const int n = s.h.robots, g = s.h.grid_side;
  const std::string ext = o.extension().string(), df = "'" + dat.filename().string() + "'";
  // Taller timeline rows for few links, never below a legible minimum per row.
  const int tl_px = std::clamp(L.rows * 26 + 130, 380, 700), top_px = 640, title_px = 70;
  const int h_px = title_px + top_px + tl_px;
  const double tl = double(tl_px) / h_px, top = double(top_px) / h_px;
  std::ofstream p(gp);
  p << "# gnuplot script of the trajectory picture (mrtb replay --plot); re-run: gnuplot " << gp.filename().string()
    << "\n";
  if (ext == ".png")
    p << "if (strstrt(GPVAL_TERMINALS, 'pngcairo') > 0) { set terminal pngcairo size 1400," << h_px
      << " font ',10' } else { set terminal png size 1400," << h_px << " }\n";
  else
    p << "set terminal svg size 1400," << h_px << " font 'sans,10'\n";
  p << "set output '" << o.filename().string() << "'\n"
    << "set multiplot title " << gq(plot_title(s)) << " noenhanced font ',11'\n";
  // The map.
  const double spread = std::min(0.08, 0.5 / std::max(n, 1));
  p << "set origin 0," << fixed(tl, 4) << "\nset size ratio -1 0.5," << fixed(top, 4) << "\n"
    << "set xrange [-0.5:" << g - 0.5 << "]\nset yrange [-0.5:" << g - 0.5 << "]\n"
    << "set xtics 0,2," << g - 1 << "\nset ytics 0,2," << g - 1 << "\nset grid front lc rgb '#dddddd'\n"
    << "unset xlabel\nset ylabel 'y (cell)'\n"
    << "set key outside bottom center horizontal noenhanced\n"
    << "set title 'trajectories on the grid, x right, y up (start circled); targets (first visitor, time)' noenhanced\n"
    << "plot ";
  for (int r = 0; r < n; ++r) {
    const std::string off = fixed(spread * (r - (n - 1) / 2.0), 3);
    p << df << " index " << r << " using ($1+" << off << "):($2+" << off << ") with linespoints lw 2 pt 7 ps 0.4 lc "
      << r + 1 << " title 'robot " << id2(r) << "', \\\n     " << df << " index " << r
      << " every ::0::0 using 1:2 with points pt 6 ps 2.2 lw 2 lc " << r + 1 << " notitle, \\\n     ";
  }
  p << df << " index " << n << " using 1:2 with points pt 5 ps 1.6 lc rgb 'black' title 'target', \\\n     " << df
    << " index " << n << " using 1:2:6 with labels offset 0,1.1 font ',8' noenhanced notitle";
  if (!L.collisions.empty())
    p << ", \\\n     " << df << " index " << n + 4
      << " using 1:2 with points pt 3 ps 3.5 lw 3 lc rgb '#e00000' title 'collision', \\\n     " << df << " index "
      << n + 4 << " using 1:2:7 with labels offset 0,-1.3 font ',8' tc rgb '#e00000' noenhanced notitle";
  p << "\n";
  // The copies per link (or per receiver).
  p << "set origin 0.5," << fixed(tl, 4) << "\nset size noratio 0.5," << fixed(top, 4) << "\n"
    << "unset xrange\nunset yrange\nset autoscale\nset xtics rotate by -45 autojustify\nset xlabel\n"
    << "set ylabel 'message copies'\nset title 'message copies per "
    << (L.per_link ? "link (sender>receiver)" : "receiver (from every sender)")
    << "' noenhanced\nset style data histograms\nset style histogram clustered\n"
    << "set style fill solid 0.8\nset ytics auto\nset grid noxtics ytics\nset yrange [0:*]\n"
    << "set key inside top right vertical\n"
    << "plot " << df << " index " << n + 1 << " using 2:xtic(4) title 'copies' lc rgb '#4c72b0', '' index " << n + 1
    << " using 3 title 'dropped' lc rgb '#dd5555'\n";
  // The timeline: one row per link (or receiver), row 0 on top; deliveries below the row's line at
  // their due time, drops above it at their decision time, coloured by cause.
  p << "set origin 0,0\nset size noratio 1," << fixed(tl, 4) << "\n"
    << "set style data points\nset style fill empty\nunset xtics\nset xtics auto norotate nomirror\n"
    << "set mxtics 5\nset grid xtics mxtics noytics lc rgb '#e4e4e4'\n"
    << "set xrange [0:" << fixed(std::max(L.t_end, 1.0) * 1.01, 3) << "]\nset yrange [" << L.rows - 0.5
    << ":-0.5]\nset xlabel 'simulated time (s)'\nset ylabel '"
    << (L.per_link ? "link (sender>receiver)" : "receiver") << "'\nset ytics (";
  const int every = std::max(1, L.rows / 24);  // at most about 24 row labels
  for (int k = 0, first = 1; k < L.rows; ++k)
    if (k % every == 0) {
      p << (first ? "" : ", ") << "'" << L.row_label[size_t(k)] << "' " << k;
      first = 0;
    }
  p << ") font ',8'\nset key outside right top vertical noenhanced\n";
  for (int k = 0; k + 1 < L.rows; ++k)  // a light line between rows
    p << "set arrow from graph 0, first " << k + 0.5 << " to graph 1, first " << k + 0.5
      << " nohead lc rgb '#e8e8e8' back\n";
  p << "set title 'message copies over time, one row per "
    << (L.per_link ? "directed link" : "receiver (from every sender)")
    << ": delivered (grey, below the row, at due time), dropped (above the row, by cause)' noenhanced\n";
  static const char* style[PlotLayout::kKinds] = {
      "pt 7 ps 0.35 lc rgb '#9a9a9a'",  // delivered
      "pt 9 ps 0.8 lc rgb '#d62728'",   // model
      "pt 5 ps 0.6 lc rgb '#7b3fb5'",   // partition
      "pt 13 ps 0.7 lc rgb '#000000'",  // blackout
      "pt 11 ps 0.8 lc rgb '#ff7f0e'",  // queue
      "pt 2 ps 0.8 lc rgb '#8c564b'",   // late
  };
  std::string clauses;
  for (int k : {1 + int(DropCause::Partition), 1 + int(DropCause::Blackout)}) {
    long count = 0;
    for (const auto& b : L.bands) count += b.kind == k;
    if (count == 0) continue;
    clauses += std::string(clauses.empty() ? "" : ", \\\n     ") + df + " index " + std::to_string(n + 3) +
               " using (($1+$2)/2):($4 == " + std::to_string(k) + " ? $3 : NaN):(($2-$1)/2+0.3):(0.42)" +
               " with boxxyerror fs solid 0.25 noborder lc rgb '" + (k == 1 + int(DropCause::Partition) ? "#7b3fb5" : "#000000") + "' title '" +
               kind_word(k) + " cut (its drops in a run)'";
  }
  for (int k = 0; k < PlotLayout::kKinds; ++k) {
    if (L.kind_count[k] == 0) continue;
    const std::string title = (k == 0 ? std::string("delivered") : std::string("dropped: ") + kind_word(k)) + " (" +
                              std::to_string(L.kind_count[k]) + ")";
    clauses += std::string(clauses.empty() ? "" : ", \\\n     ") + df + " index " + std::to_string(n + 2) +
               " using 1:($5 == " + std::to_string(k) + " ? $2 " + (k == 0 ? "+ 0.2" : "- 0.2") +
               " : NaN) with points " + style[k] + " title '" + title + "'";
  }
  if (!L.collisions.empty())
    clauses += std::string(clauses.empty() ? "" : ", \\\n     ") + df + " index " + std::to_string(n + 4) +
               " using 3:(" + std::to_string(L.rows) + " - 0.5):(0):(-" + std::to_string(L.rows) +
               ") with vectors nohead lw 2 dt 2 lc rgb '#e00000' title 'collision (" +
               std::to_string(L.collisions.size()) + ")'";
  if (clauses.empty()) clauses = "NaN title 'no message copies'";
  p << "plot " << clauses << "\nunset multiplot\n";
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
  const PlotLayout layout = plot_layout(log, s);
  write_plot_data(dat, log, s, layout);
  write_plot_script(gp, dat, o, s, layout);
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
