// The terminal view (docs/observing.md): the interactive replay of a recorded trial and the live view
// of a running one (tailing its event log as it is written), in ncurses; plain text when stdout is
// not a terminal.
#include "mrtb/orchestrator/view.hpp"

#include <curses.h>
#include <signal.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstring>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include "mrtb/core/errors.hpp"
#include "mrtb/orchestrator/signals.hpp"
#include "mrtb/sim/tables.hpp"

namespace mrtb {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

volatile sig_atomic_t g_interrupted = 0;
void on_sigint(int) { g_interrupted = 1; }

// The curses screen, always given back (quit, Ctrl-C, an exception).
struct Screen {
  Screen() {
    initscr();
    if (has_colors()) {  // one colour per robot (ids mod 6), on the terminal's own background
      start_color();
      use_default_colors();
      const short c[6] = {COLOR_MAGENTA, COLOR_GREEN, COLOR_CYAN, COLOR_YELLOW, COLOR_BLUE, COLOR_RED};
      for (short i = 0; i < 6; ++i) init_pair(short(i + 1), c[i], -1);
    }
    cbreak();  // Ctrl-C stays a signal (the run's own handler tears the run down)
    noecho();
    keypad(stdscr, TRUE);
    nodelay(stdscr, TRUE);
    curs_set(0);
  }
  ~Screen() {
    curs_set(1);
    endwin();
  }
};

void draw(const std::string& frame, const std::string& status, const std::string& keys) {
  erase();
  const int rows = LINES, cols = COLS;
  std::istringstream in(frame);
  std::string line;
  int y = 0;
  int grid_rows = -1;  // the grid: the lines between the two "   +---" borders
  while (y < rows - 2 && std::getline(in, line)) {
    mvaddnstr(y, 0, line.c_str(), cols);
    if (line.rfind("   +", 0) == 0) grid_rows = grid_rows < 0 ? 0 : -2;
    else if (grid_rows >= 0 && has_colors()) {  // colour the robots (id + heading) and their paths
      for (size_t x = 4; x + 1 < line.size() && int(x) < cols; x += 3) {  // three characters a cell
        const char a = line[x], b = line[x + 1];
        int r = -1;
        if (std::isdigit((unsigned char)a) && std::strchr("^>v<?", b)) r = a - '0';
        else if (a >= 'A' && a <= 'Z' && std::strchr("^>v<?", b)) r = 10 + a - 'A';
        else if (a >= 'a' && a <= 'z' && b == ' ') r = a - 'a';
        if (r < 0) continue;
        mvchgat(y, int(x), b == ' ' ? 1 : 2, b == ' ' ? A_NORMAL : A_BOLD, short(r % 6 + 1), nullptr);
      }
    }
    ++y;
  }
  attron(A_REVERSE);
  mvaddnstr(rows - 2, 0, (status + std::string(size_t(std::max(0, cols - int(status.size()))), ' ')).c_str(), cols);
  attroff(A_REVERSE);
  mvaddnstr(rows - 1, 0, keys.c_str(), cols);
  refresh();
}

// Frame boundaries of a log: the index after each S record (and after the header: 0; the end: size).
std::vector<size_t> frame_marks(const EventLog& log) {
  std::vector<size_t> m{0};
  for (size_t i = 0; i < log.events.size(); ++i)
    if (std::holds_alternative<StepEvent>(log.events[i]) || std::holds_alternative<EndEvent>(log.events[i]))
      m.push_back(i + 1);
  return m;
}

double time_of(const EventLog& log, size_t mark) {
  if (mark == 0) return 0.0;
  return std::visit([](const auto& e) { return e.t; }, log.events[mark - 1]);
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

void sleep_ms(int ms) {
  timespec ts{0, long(ms) * 1000000L};
  nanosleep(&ts, nullptr);
}

}  // namespace

int run_terminal_replay(const EventLog& log, FrameOptions fo) {
  const std::vector<size_t> marks = frame_marks(log);
  size_t k = 0;  // current frame: marks[k] records applied
  ReplayState st = state_after(log, 0);
  bool playing = false;
  double speed = 8.0;  // simulated seconds per wall second
  double play_t = 0.0;
  auto seek = [&](size_t nk) {
    nk = std::min(nk, marks.size() - 1);
    if (nk < k) {
      st = state_after(log, marks[nk]);
    } else {
      for (size_t i = marks[k]; i < marks[nk]; ++i) st.apply(log.events[i]);
    }
    k = nk;
    play_t = time_of(log, marks[k]);
  };
  auto seek_time = [&](double t) {
    const size_t idx = records_until(log, t);
    size_t nk = size_t(std::upper_bound(marks.begin(), marks.end(), idx) - marks.begin()) - 1;
    seek(nk);
    play_t = std::max(0.0, t);
  };
  g_interrupted = 0;
  struct sigaction sa{}, old_int{}, old_term{};
  sa.sa_handler = on_sigint;
  sigaction(SIGINT, &sa, &old_int);
  sigaction(SIGTERM, &sa, &old_term);
  {
    Screen screen;
    auto last = Clock::now();
    for (;;) {
      if (g_interrupted) break;
      int ch = getch();
      bool quit = false;
      while (ch != ERR && !quit) {  // after q, leave the rest of the input to the shell
        switch (ch) {
          case 'q':
          case 'Q':
          case 3: quit = true; break;
          case ' ': playing = !playing; break;
          case '+':
          case '=': speed = std::min(speed * 2, 4096.0); break;
          case '-': speed = std::max(speed / 2, 0.125); break;
          case 'n':
          case KEY_RIGHT:
            playing = false;
            seek(k + 1);
            break;
          case 'p':
          case KEY_LEFT:
            playing = false;
            if (k > 0) seek(k - 1);
            break;
          case ']':
          case KEY_UP: seek_time(play_t + 10); break;
          case '[':
          case KEY_DOWN: seek_time(std::max(0.0, play_t - 10)); break;
          case 'g':
          case KEY_HOME: seek(0); break;
          case 'G':
          case KEY_END: seek(marks.size() - 1); break;
          case 't': fo.paths = !fo.paths; break;
          case KEY_RESIZE: clear(); break;
          default: break;
        }
        if (!quit) ch = getch();
      }
      if (quit) break;
      const auto now = Clock::now();
      const double dt = std::chrono::duration<double>(now - last).count();
      last = now;
      if (playing) {
        play_t += dt * speed;
        size_t nk = k;
        while (nk + 1 < marks.size() && time_of(log, marks[nk + 1]) <= play_t) ++nk;
        if (nk != k) seek(nk), play_t = std::max(play_t, time_of(log, marks[k]));
        if (k + 1 == marks.size()) playing = false;
      }
      const std::string status = std::string(playing ? "PLAYING" : "PAUSED ") + "  frame " + std::to_string(k) + "/" +
                                 std::to_string(marks.size() - 1) + "  sim t=" + fmt("%.3f", st.clock) +
                                 " s  speed x" + fmt("%g", speed) + "  " + log.file;
      draw(render_frame(st, fo), status,
           "space play/pause  n/p or arrows step  [ ] seek 10 s  g/G start/end  +/- speed  t paths  q quit");
      sleep_ms(40);
    }
  }
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);
  return g_interrupted ? 130 : 0;
}

// ---------------- live ----------------

LiveTail::LiveTail(std::string path) : path_(std::move(path)), parser_(path_) {}

bool LiveTail::poll() {
  std::ifstream in(path_, std::ios::binary);
  if (!in) return false;
  in.seekg(std::streamoff(offset_));
  std::string chunk((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (chunk.empty()) return false;
  offset_ += chunk.size();
  const size_t before = parser_.log().events.size();
  parser_.feed(chunk);
  if (!state_ && parser_.header_done()) state_.emplace(parser_.log().header);
  if (state_)
    for (size_t i = applied_; i < parser_.log().events.size(); ++i) state_->apply(parser_.log().events[i]);
  applied_ = parser_.log().events.size();
  return applied_ != before || bool(state_);
}

namespace {
// Atomically, never through a link at the file or its temporary; a run that is gone is no error.
void write_control(const std::string& file, const char* word) {
  if (file.empty()) return;
  try {
    write_file_atomic(file, std::string(word) + "\n", kScratch);
  } catch (const std::exception&) {
  }
}
}  // namespace

int run_live_view(const std::function<std::string()>& current_log, const std::function<bool()>& finished,
                  const LiveOptions& lo) {
  FrameOptions fo;
  std::unique_ptr<LiveTail> tail;
  std::string path;
  bool paused = false;
  const auto t0 = Clock::now();
  auto switch_to = [&](const std::string& p) {
    if (p == path) return;
    if (paused) write_control(lo.control_file, "run");
    paused = false;
    path = p;
    tail = p.empty() ? nullptr : std::make_unique<LiveTail>(p);
  };
  if (!lo.terminal) {  // plain text: the final frame of each trial as it ends
    std::string printed;
    for (;;) {
      const bool fin = finished();
      const std::string next = current_log();
      if (tail && next != path && printed != path) {  // the trial we followed has ended meanwhile
        try {
          tail->poll();
        } catch (const InputError&) {
        }
        if (tail->state()) std::cout << "=== " << path << " ===\n" << render_frame(*tail->state(), fo) << std::flush;
        printed = path;
      }
      switch_to(next);
      if (tail) {
        try {
          tail->poll();
        } catch (const InputError& e) {
          std::cerr << "mrtb: view: " << e.what() << "\n";
          return 2;
        }
        if (tail->state() && tail->state()->ended && printed != path) {
          std::cout << "=== " << path << " ===\n" << render_frame(*tail->state(), fo) << std::flush;
          printed = path;
        }
      }
      if (fin && (!tail || printed == path)) return 0;
      if (stop_requested()) {
        write_control(lo.control_file, "nopace");
        return 130;
      }
      sleep_ms(50);
    }
  }
  Screen screen;
  for (;;) {
    if (stop_requested()) {  // Ctrl-C: let the trial in flight end at full speed, give the terminal back
      write_control(lo.control_file, "nopace");
      return 130;
    }
    bool quit = false;
    for (int ch = getch(); ch != ERR; ch = getch()) {
      if (ch == 'q' || ch == 'Q' || ch == 3) {
        quit = true;
        break;  // the rest of the input is the shell's
      }
      if (ch == 't') fo.paths = !fo.paths;
      if (ch == KEY_RESIZE) clear();
      if ((ch == ' ' || ch == 'p') && lo.can_pause) {
        paused = !paused;
        write_control(lo.control_file, paused ? "pause" : "run");
      }
    }
    if (quit) {
      write_control(lo.control_file, "nopace");
      return 0;
    }
    const bool fin = finished();
    switch_to(current_log());
    std::string err;
    if (tail) try {
        tail->poll();
      } catch (const InputError& e) {
        err = e.what();
      }
    const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
    std::string status = std::string(paused ? "PAUSED " : "LIVE   ") + " wall " + fmt("%.1f", wall) + " s  " +
                         (path.empty() ? std::string("waiting for a trial") : path) + (fin ? "  (run finished)" : "");
    if (!err.empty()) status = "log error: " + err;
    const std::string frame =
        tail && tail->state() ? render_frame(*tail->state(), fo) : std::string("waiting for the event log ...\n");
    draw(frame, status,
         std::string(lo.can_pause ? "space/p pause  " : "(this clock cannot pause)  ") + "t paths  q quit the view" +
             (lo.quit_note.empty() ? "" : " (" + lo.quit_note + ")"));
    if (fin && tail && tail->state() && tail->state()->ended && lo.exit_when_finished) {
      sleep_ms(300);
      return 0;
    }
    sleep_ms(50);
  }
}

// The event log `mrtb view PATH` follows: PATH itself (a file), PATH/events.csv, or, for a run folder
// being written (PATH may not exist yet), the newest trial log in its staging folder.
std::string find_live_log(const std::string& p) {
  std::error_code ec;
  if (fs::is_regular_file(p, ec)) return p;
  if (fs::exists(fs::path(p) / kEventLogFile, ec)) return (fs::path(p) / kEventLogFile).string();
  const fs::path target = fs::absolute(p).lexically_normal();
  const fs::path parent = target.parent_path();
  const std::string prefix = "." + target.filename().string() + ".tmp-";
  std::string best;
  fs::file_time_type best_t{};
  for (auto& e : fs::directory_iterator(parent, ec)) {
    if (e.path().filename().string().rfind(prefix, 0) != 0) continue;
    for (auto& t : fs::directory_iterator(e.path() / "trials", ec)) {
      const fs::path log = t.path() / kEventLogFile;
      std::error_code e2;
      auto mt = fs::last_write_time(log, e2);
      if (!e2 && (best.empty() || mt > best_t)) best = log.string(), best_t = mt;
    }
  }
  return best;
}

}  // namespace mrtb
