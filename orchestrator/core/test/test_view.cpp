// The terminal view in a real terminal (tmux: send-keys, capture-pane): the interactive replay shows
// the robots and targets where the event log says at a given frame, the live view of `mrtb run --view`
// pauses the world and quits, and the terminal is usable afterwards (also after Ctrl-C).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "mrtb/orchestrator/observe.hpp"

#include "support/test_util.hpp"

using namespace mrtb;
namespace fs = std::filesystem;

namespace {

std::string sh(const std::string& cmd) {
  std::string out;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return out;
  char b[4096];
  size_t n;
  while ((n = std::fread(b, 1, sizeof b, p)) > 0) out.append(b, n);
  ::pclose(p);
  return out;
}
bool have_tmux() { return std::system("command -v tmux >/dev/null 2>&1") == 0; }
void sleep_ms(int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); }

// One tmux session with a plain shell, 100 x 40, killed at the end.
struct Tmux {
  std::string name = "mrtb-view-test-" + std::to_string(::getpid());
  Tmux() {
    sh("tmux kill-session -t " + name + " 2>/dev/null");
    sh("tmux new-session -d -s " + name + " -x 100 -y 40 'env -i PATH=/usr/bin:/bin TERM=xterm-256color HOME=/tmp "
       "bash --norc --noprofile'");
    for (int i = 0; i < 600 && capture().find_first_not_of(" \n") == std::string::npos; ++i)
      sleep_ms(50);  // its prompt
  }
  ~Tmux() { sh("tmux kill-session -t " + name + " 2>/dev/null"); }
  void keys(const std::string& k) { sh("tmux send-keys -t " + name + " " + k); }
  void type(const std::string& line) { sh("tmux send-keys -t " + name + " -l '" + line + "'"), keys("Enter"); }
  std::string capture() { return sh("tmux capture-pane -p -t " + name); }
  // Waits (generously) until the screen holds `what`.
  std::string wait_for(const std::string& what, int seconds = 30) {
    std::string s;
    for (int i = 0; i < seconds * 20; ++i) {
      s = capture();
      if (s.find(what) != std::string::npos) return s;
      sleep_ms(50);
    }
    return s;
  }
};

std::vector<std::string> lines_of(const std::string& s) {
  std::vector<std::string> v;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);) v.push_back(l);
  return v;
}

// The screen's grid (rows 2 .. 2 + G - 1, columns 4 .. 4 + 3G) equals the log's grid at that state.
void expect_grid(const std::string& screen, const ReplayState& s, const std::string& what) {
  auto lines = lines_of(screen);
  const auto want = grid_rows(s, true);
  ASSERT_GE(lines.size(), size_t(2 + s.h.grid_side)) << screen;
  for (int y = 0; y < s.h.grid_side; ++y) {
    const std::string& l = lines[size_t(2 + y)];
    ASSERT_GE(l.size(), size_t(4 + 3 * s.h.grid_side)) << what << "\n" << screen;
    EXPECT_EQ(l.substr(4, size_t(3 * s.h.grid_side)), want[size_t(y)]) << what << " row " << y << "\n" << screen;
  }
}

std::string cfg(const std::string& d) {
  std::ofstream(d + "/cfg.yaml") << "mission:\n  grid_size: 19\n  robots: 4\n  scenario_file: " << MRTB_SOURCE_DIR
                                 << "/configs/scenarios/known_visit_10target_300.csv\n  num_trials: 1\n"
                                 << "allocator: {name: acbba, bundle_length: 3}\nchannel: {model: bernoulli, p: 0.25}\n";
  return d + "/cfg.yaml";
}

const std::string kMrtb = std::string(MRTB_BIN_DIR) + "/mrtb";

}  // namespace

TEST(TerminalView, ReplayShowsTheLogsCellsStepsAndQuitsCleanly) {
  if (!have_tmux()) GTEST_SKIP() << "tmux not installed (scripts/install-deps.sh installs it)";
  const std::string d = test::scratch_dir("mrtb-view", "replay");
  ASSERT_EQ(std::system((kMrtb + " run " + cfg(d) + " --transport inproc --out " + d + "/r --quiet >/dev/null").c_str()), 0);
  const std::string trial = d + "/r/trials/trial_0";
  const EventLog log = read_event_log(trial + "/events.csv");
  std::vector<size_t> marks{0};
  for (size_t i = 0; i < log.events.size(); ++i)
    if (std::holds_alternative<StepEvent>(log.events[i]) || std::holds_alternative<EndEvent>(log.events[i]))
      marks.push_back(i + 1);
  Tmux t;
  t.type(kMrtb + " replay " + trial);
  std::string s = t.wait_for("PAUSED   frame 0/");
  ASSERT_NE(s.find("PAUSED   frame 0/"), std::string::npos) << s;
  expect_grid(s, state_after(log, 0), "frame 0");
  t.keys("n n n n n");  // five wakes forward
  s = t.wait_for("frame 5/");
  expect_grid(s, state_after(log, marks[5]), "frame 5");
  t.keys("p");  // one back
  s = t.wait_for("frame 4/");
  expect_grid(s, state_after(log, marks[4]), "frame 4");
  t.keys("G");  // the end
  s = t.wait_for("frame " + std::to_string(marks.size() - 1) + "/");
  expect_grid(s, state_after(log, log.events.size()), "the end");
  EXPECT_NE(s.find("  ok\n"), std::string::npos) << s;
  t.keys("g");  // back to the start, still paused
  s = t.wait_for("PAUSED   frame 0/");
  ASSERT_NE(s.find("PAUSED   frame 0/"), std::string::npos) << s;
  t.keys("+ + + +");
  t.keys("space");  // play, fast: the frame number moves
  long frame = 0;
  for (int i = 0; i < 600 && frame <= 0; ++i) {  // up to 30 s: the machine may be loaded
    s = t.capture();
    const size_t k = s.find("  frame ");  // PLAYING, or PAUSED again at the end
    if (k != std::string::npos) frame = std::atol(s.c_str() + k + 8);
    if (frame <= 0) sleep_ms(50);
  }
  EXPECT_GT(frame, 0) << "playing did not move the frame:\n" << s;
  t.keys("q");
  t.type("echo usable-$((40+2))");
  s = t.wait_for("usable-42");
  EXPECT_NE(s.find("usable-42"), std::string::npos) << s;
  EXPECT_EQ(s.find("PAUSED"), std::string::npos) << "the view is still on the screen:\n" << s;
}

namespace {
long shown_event(const std::string& screen) {
  const size_t k = screen.find("  event ");
  return k == std::string::npos ? -1 : std::atol(screen.c_str() + k + 8);
}
}  // namespace

namespace {
void live_view_pauses_and_quits(const std::string& transport) {
  if (!have_tmux()) GTEST_SKIP() << "tmux not installed";
  const std::string d = test::scratch_dir("mrtb-view", "live-" + transport);
  Tmux t;
  t.type(kMrtb + " run " + cfg(d) + " --transport " + transport + " --out " + d + "/r --view --view-speed 8");
  std::string s = t.wait_for("LIVE");
  ASSERT_NE(s.find("LIVE"), std::string::npos) << s;
  for (int i = 0; i < 1200 && shown_event(t.capture()) < 5; ++i) sleep_ms(50);  // up to 60 s on a loaded machine
  t.keys("space");
  s = t.wait_for("PAUSED");
  ASSERT_NE(s.find("PAUSED"), std::string::npos) << s;
  // The step in flight when the pause came may still show up: wait until the screen has shown the same
  // event for a second (up to 60 s), then it must stay there while paused.
  long a = shown_event(t.capture());
  for (int i = 0, same = 0; i < 600 && same < 10; ++i) {
    sleep_ms(100);
    const long now = shown_event(t.capture());
    same = now == a ? same + 1 : 0;
    a = now;
  }
  sleep_ms(1500);
  const long b = shown_event(t.capture());
  EXPECT_GT(a, 0);
  EXPECT_EQ(a, b) << "the world went on while paused";
  t.keys("space");
  s = t.wait_for("LIVE");
  long c = b;
  for (int i = 0; i < 1200 && c <= b; ++i) {  // up to 60 s
    sleep_ms(50);
    c = shown_event(t.capture());
  }
  EXPECT_GT(c, b) << "the world did not resume";
  t.keys("q");  // the view goes, the run finishes unpaced and prints its lines
  s = t.wait_for("1 trials (1 ok, 0 failed)");
  EXPECT_NE(s.find("1 trials (1 ok, 0 failed)"), std::string::npos) << s;
  t.type("echo usable-$((40+2))");
  EXPECT_NE(t.wait_for("usable-42").find("usable-42"), std::string::npos);
  EXPECT_TRUE(fs::exists(d + "/r/trials/trial_0/events.csv"));
  read_event_log(d + "/r/trials/trial_0/events.csv");
}
}  // namespace

TEST(TerminalView, LiveViewPausesTheRunAndQuitsLeavingTheRunToFinish) { live_view_pauses_and_quits("inproc"); }
// Over DDS the pause holds mrtb-world (its writer waits at the step); the agents idle meanwhile.
TEST(TerminalView, LiveViewOverDdsPausesTheWorld) { live_view_pauses_and_quits("dds"); }

TEST(TerminalView, CtrlCEndsTheLiveRunAndGivesTheTerminalBack) {
  if (!have_tmux()) GTEST_SKIP() << "tmux not installed";
  const std::string d = test::scratch_dir("mrtb-view", "ctrlc");
  Tmux t;
  t.type(kMrtb + " run " + cfg(d) + " --transport inproc --out " + d + "/r --view --view-speed 2; echo rc=$?");
  ASSERT_NE(t.wait_for("LIVE").find("LIVE"), std::string::npos);
  sleep_ms(500);
  t.keys("C-c");
  std::string s = t.wait_for("rc=130");
  EXPECT_NE(s.find("rc=130"), std::string::npos) << s;
  t.type("echo usable-$((40+2))");
  EXPECT_NE(t.wait_for("usable-42").find("usable-42"), std::string::npos);
  EXPECT_FALSE(fs::exists(d + "/r"));  // interrupted: no run folder
}

TEST(TerminalView, PlainTextWhenNotATerminal) {
  const std::string d = test::scratch_dir("mrtb-view", "plain");
  const std::string out =
      sh(kMrtb + " run " + cfg(d) + " --transport inproc --out " + d + "/r --view --view-speed 1000 </dev/null 2>&1");
  EXPECT_NE(out.find("=== "), std::string::npos) << out;
  EXPECT_NE(out.find("targets 10/10  ok"), std::string::npos) << out;
  EXPECT_NE(out.find("1 trials (1 ok, 0 failed)"), std::string::npos) << out;
  const std::string replay = sh(kMrtb + " replay " + d + "/r/trials/trial_0 </dev/null");
  EXPECT_NE(replay.find("targets 10/10  ok"), std::string::npos) << replay;
  // mrtb view on a finished trial's log, not in a terminal: its final frame.
  const std::string view = sh(kMrtb + " view " + d + "/r/trials/trial_0 </dev/null");
  EXPECT_NE(view.find("targets 10/10  ok"), std::string::npos) << view;
  EXPECT_EQ(view.find(" \n"), std::string::npos) << "a frame line ends in spaces:\n" << view;
  EXPECT_NE(view.find(" copies on links, "), std::string::npos) << view;
}

TEST(TerminalView, AMissingPathIsAnErrorAfterTheStatedWait) {
  const std::string d = test::scratch_dir("mrtb-view", "missing");
  const auto t0 = std::chrono::steady_clock::now();
  const std::string out = sh(kMrtb + " view " + d + "/nothing-here --wait 1 </dev/null 2>&1; echo rc=$?");
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_NE(out.find("waiting up to 1 s for " + d + "/nothing-here"), std::string::npos) << out;
  EXPECT_NE(out.find("mrtb: error: " + d + "/nothing-here: no such event log, trial folder or run folder (waited 1 s"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("rc=2"), std::string::npos) << out;
  EXPECT_GE(s, 1.0);
}

TEST(TerminalView, AFinishedTrialOpensAsAReplayInATerminal) {
  if (!have_tmux()) GTEST_SKIP() << "tmux not installed";
  const std::string d = test::scratch_dir("mrtb-view", "finished");
  ASSERT_EQ(std::system((kMrtb + " run " + cfg(d) + " --transport inproc --out " + d + "/r --quiet >/dev/null").c_str()), 0);
  Tmux t;
  t.type(kMrtb + " view " + d + "/r/trials/trial_0; echo view-ended-$((40+2))");
  std::string s = t.wait_for("PAUSED   frame 0/");  // the replay's paused first frame, not an instant exit
  ASSERT_NE(s.find("PAUSED   frame 0/"), std::string::npos) << s;
  EXPECT_EQ(s.find("view-ended-42"), std::string::npos) << s;
  t.keys("q");
  s = t.wait_for("view-ended-42");
  EXPECT_NE(s.find("view-ended-42"), std::string::npos) << s;
}

TEST(TerminalView, ReplayOfAFolderWithoutALogSaysHowToKeepOne) {
  const std::string d = test::scratch_dir("mrtb-view", "nolog");
  const std::string out = sh(kMrtb + " replay " + d + " </dev/null 2>&1; echo rc=$?");
  EXPECT_NE(out.find(d + ": holds no event log (events.csv): its run did not keep one; output.event_log: true"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("rc=2"), std::string::npos) << out;
}
