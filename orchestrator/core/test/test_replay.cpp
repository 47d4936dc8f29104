// mrtb replay (docs/observing.md): the replayed final state equals what the run's tables say (both
// runners), frames, --at, the picture, and the command's errors.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "mrtb/core/csv.hpp"
#include "mrtb/core/format.hpp"
#include "mrtb/orchestrator/observe.hpp"

#include "support/test_util.hpp"

using namespace mrtb;
namespace fs = std::filesystem;

namespace {

std::string replay_dir(const std::string& name) { return test::scratch_dir("mrtb-replay", name); }

using test::read_file_or_empty;

// Rows of a table as header -> value maps.
std::vector<std::map<std::string, std::string>> table(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> head, f;
  size_t line = 0;
  std::vector<std::map<std::string, std::string>> rows;
  read_csv_record(in, head, line);
  while (read_csv_record(in, f, line)) {
    std::map<std::string, std::string> m;
    for (size_t i = 0; i < head.size() && i < f.size(); ++i) m[head[i]] = f[i];
    rows.push_back(m);
  }
  return rows;
}

int run_mrtb(const std::vector<std::string>& args, const std::string& log) {
  std::vector<std::string> a{std::string(MRTB_BIN_DIR) + "/mrtb"};
  a.insert(a.end(), args.begin(), args.end());
  pid_t pid = test::spawn_logged(a, log);
  int st = 0;
  ::waitpid(pid, &st, 0);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

std::string cfg_file(const std::string& d, const std::string& channel, const std::string& testbed = "") {
  std::ofstream(d + "/cfg.yaml") << (testbed.empty() ? "" : "testbed: " + testbed + "\n") << "mission:\n  grid_size: 19\n  robots: 4\n  scenario_file: " << MRTB_SOURCE_DIR
                                 << "/configs/scenarios/known_visit_10target_300.csv\n  num_trials: 3\n"
                                 << "allocator: {name: acbba, bundle_length: 3}\nchannel: " << channel << "\n";
  return d + "/cfg.yaml";
}

std::string cells_text(const std::vector<Cell>& v) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ";" : "") + ("(" + std::to_string(v[i].x) + "," + std::to_string(v[i].y) + ")");
  return s;
}

// The replayed end state of every trial of a run folder against its tables.
void expect_replay_equals_tables(const std::string& run) {
  auto summary = table(run + "/trial_summary.csv");
  auto robots = table(run + "/robot_performance.csv");
  auto targets = table(run + "/target_performance.csv");
  ASSERT_EQ(summary.size(), 3u);
  for (auto& row : summary) {
    const std::string id = row["trial_id"];
    const EventLog log = read_event_log(run + "/trials/trial_" + id + "/events.csv");
    const ReplayState s = state_after(log, log.events.size());
    EXPECT_TRUE(s.ended);
    EXPECT_EQ(s.status, row["status"]);
    EXPECT_EQ(cells_text(s.pos), row["robot_end_locations"]) << run << " trial " << id;
    EXPECT_EQ(std::to_string(s.events), row["events_processed"]);
    EXPECT_EQ(std::to_string(s.collisions), row["collisions"]) << run << " trial " << id;
    int done = 0;
    for (int f : s.finder) done += f >= 0;
    EXPECT_EQ(std::to_string(done), row["completed_target_count"]);
    for (auto& rr : robots) {
      if (rr["trial_id"] != id) continue;
      const int r = std::stoi(rr["robot_id"]), n = s.h.robots;
      EXPECT_EQ(std::to_string(s.steps[size_t(r)]), rr["steps_total"]) << "trial " << id << " robot " << r;
      EXPECT_EQ(std::to_string(s.found[size_t(r)]), rr["targets_found"]);
      long sent = 0, to = 0, dropped_to = 0;
      for (int o = 0; o < n; ++o) {
        if (o == r) continue;
        to += s.link_delivered[size_t(o * n + r)];
        dropped_to += s.link_dropped[size_t(o * n + r)];
      }
      for (auto& ev : log.events)
        if (auto* p = std::get_if<PublishEvent>(&ev); p && p->sender == r) ++sent;
      EXPECT_EQ(std::to_string(sent), rr["messages_sent"]);
      EXPECT_EQ(std::to_string(to), rr["messages_delivered_to_robot"]) << "trial " << id << " robot " << r;
      EXPECT_EQ(std::to_string(dropped_to), rr["messages_dropped_to_robot"]);
    }
    for (auto& tr : targets) {
      if (tr["trial_id"] != id) continue;
      const size_t t = size_t(std::stoi(tr["target_index"]) - 1);
      EXPECT_EQ(std::to_string(s.visits[t]), tr["total_visits"]);
      if (s.finder[t] >= 0) {
        EXPECT_EQ(std::stoi(tr["first_finder_robot_id"]), s.finder[t]);
        EXPECT_EQ(py_repr(s.found_at[t]), tr["first_completion_sim_time_s"]) << "trial " << id << " target " << t + 1;
      }
    }
  }
}

// The data lines of the picture data's index whose header line names `what` ("# index K: what ...").
std::vector<std::string> dat_index(const std::string& dat, const std::string& what) {
  std::istringstream in(dat);
  std::vector<std::string> out;
  bool inside = false;
  for (std::string l; std::getline(in, l);) {
    if (l.rfind("# index ", 0) == 0) {
      inside = l.find(": " + what) != std::string::npos;
      continue;
    }
    if (inside && !l.empty() && l[0] != '#') out.push_back(l);
  }
  return out;
}

// Per kind word (delivered, model, partition, ...): the fates the log holds, and the timeline marks the
// picture data holds.
std::map<std::string, long> log_fates(const EventLog& log) {
  std::map<std::string, long> m;
  for (auto& ev : log.events)
    if (auto* f = std::get_if<FateEvent>(&ev)) ++m[f->delivered ? "delivered" : drop_cause_name(f->cause)];
  return m;
}
std::map<std::string, long> dat_fates(const std::string& dat) {
  std::map<std::string, long> m;
  for (auto& l : dat_index(dat, "fates")) {
    std::istringstream f(l);
    std::string t, row, a, b, kind, word;
    f >> t >> row >> a >> b >> kind >> word;
    ++m[word];
  }
  return m;
}

}  // namespace

TEST(Replay, FinalStateEqualsTheTablesForBothRunners) {
  const std::string d = replay_dir("both");
  const std::string cfg = cfg_file(d, "{model: bernoulli, p: 0.25}");
  for (const char* tr : {"inproc", "dds"}) {
    const std::string out = d + "/" + tr;
    ASSERT_EQ(run_mrtb({"run", cfg, "--transport", tr, "--out", out, "--quiet"}, d + "/" + tr + ".log"), 0)
        << read_file_or_empty(d + "/" + tr + ".log");
    expect_replay_equals_tables(out);
    EXPECT_NE(read_file_or_empty(out + "/config_used.yaml").find("event_log: true"), std::string::npos);
  }
  for (int t = 0; t < 3; ++t) {
    const std::string f = "/trials/trial_" + std::to_string(t) + "/events.csv";
    EXPECT_TRUE(read_file_or_empty(d + "/inproc" + f) == read_file_or_empty(d + "/dds" + f)) << f;
  }
}

// Virtual time finds collisions with the real-time rule (CollisionWatch): the study's HIPC B=3 ideal
// trial 84 (configs/loss/ideal.yaml) has one, robot 01 entering (12, 5) while robot 00 is there. Its
// log holds the C record just before that move, the tables count it, and the replay and the picture
// show it.
TEST(Replay, AVirtualTimeCollisionIsLoggedCountedAndPictured) {
  const std::string d = replay_dir("vcoll");
  const std::string out = d + "/r";
  ASSERT_EQ(run_mrtb({"run", std::string(MRTB_SOURCE_DIR) + "/configs/loss/ideal.yaml", "--transport", "inproc",
                      "--first-trial", "84", "--num-trials", "1", "--out", out, "--quiet"},
                     d + "/run.log"),
            0)
      << read_file_or_empty(d + "/run.log");
  const std::string trial = out + "/trials/trial_84";
  const std::string text = read_file_or_empty(trial + "/events.csv");
  const size_t c = text.find("\nC,");
  ASSERT_NE(c, std::string::npos) << "no C record";
  EXPECT_EQ(text.find("\nC,", c + 1), std::string::npos) << "one C record";
  const std::string rec = text.substr(c + 1, text.find('\n', c + 1) - c - 1);
  EXPECT_EQ(rec.rfind("C,29.5", 0), 0u) << rec;
  EXPECT_EQ(rec.substr(rec.size() - 11), ",1,0,12,5,0") << rec;
  const std::string t = rec.substr(2, rec.find(',', 2) - 2);
  EXPECT_EQ(text.find("\nM," + t + ",1,11,5,12,5,", c), text.find('\n', c + 1)) << "its move comes next";
  const auto rows = table(out + "/system_performance.csv");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].at("collisions"), "1");
  const EventLog log = read_event_log(trial + "/events.csv");
  EXPECT_EQ(state_after(log, log.events.size()).collisions, 1);
  // The replay's frames say so from the collision on: not at 29 s, at 30 s.
  ASSERT_EQ(run_mrtb({"replay", trial, "--at", "29"}, d + "/at29.txt"), 0);
  EXPECT_EQ(read_file_or_empty(d + "/at29.txt").find("collision"), std::string::npos)
      << read_file_or_empty(d + "/at29.txt");
  ASSERT_EQ(run_mrtb({"replay", trial, "--at", "30"}, d + "/at30.txt"), 0);
  const std::string at30 = read_file_or_empty(d + "/at30.txt");
  EXPECT_NE(at30.substr(0, at30.find('\n')).find("targets 6/10  1 collision  running"), std::string::npos) << at30;
  ASSERT_EQ(run_mrtb({"replay", trial, "--plot", d + "/v.png"}, d + "/plot.log"), 0)
      << read_file_or_empty(d + "/plot.log");
  const auto coll = dat_index(read_file_or_empty(d + "/v.dat"), "collisions");
  ASSERT_EQ(coll.size(), 1u);
  EXPECT_EQ(coll[0].rfind("12 5 29.5", 0), 0u) << coll[0];
  EXPECT_NE(coll[0].find(" 1 0 0 \"collision 01/00 29.5s\""), std::string::npos) << coll[0];
  const std::string gp = read_file_or_empty(d + "/v.gp");
  EXPECT_NE(gp.find("  1 collision\\n"), std::string::npos) << "the title counts it";
  EXPECT_NE(gp.find("title 'collision (1)'"), std::string::npos);
}

// The real-time world writes the same log from the agents' reports and its own grid truth: replaying it
// gives what the real-time run's tables say.
TEST(Replay, RealtimeFinalStateEqualsTheTables) {
  const std::string d = replay_dir("realtime");
  const std::string cfg = cfg_file(d, "{model: bernoulli, p: 0.25}", "{clock: realtime, realtime_scale: 0.05}");
  const std::string out = d + "/out";
  ASSERT_EQ(run_mrtb({"run", cfg, "--out", out, "--quiet"}, d + "/run.log"), 0) << read_file_or_empty(d + "/run.log");
  expect_replay_equals_tables(out);
  const std::string log = read_file_or_empty(out + "/trials/trial_0/events.csv");
  EXPECT_NE(log.find(",realtime,"), std::string::npos) << "the header names the clock";
  EXPECT_NE(log.find("\nS,"), std::string::npos) << "step records with the agents' details";
  EXPECT_EQ(read_event_log(out + "/trials/trial_0/events.csv").header.scale, 0.05);
  // Its picture names the clock and the scale.
  ASSERT_EQ(run_mrtb({"replay", out + "/trials/trial_0", "--plot", d + "/rt.png"}, d + "/plot.log"), 0)
      << read_file_or_empty(d + "/plot.log");
  EXPECT_EQ(read_file_or_empty(d + "/rt.png").substr(0, 4), "\x89PNG");
  EXPECT_NE(read_file_or_empty(d + "/rt.gp").find("clock realtime at scale 0.05 (wall s per simulated s)"),
            std::string::npos);
  EXPECT_NE(read_file_or_empty(d + "/rt.gp").find("delay uniform mean 0.04 s jitter +-0.01 s"), std::string::npos);
}

TEST(Replay, FramesAndAtAreTheLogsStateAtThoseTimes) {
  const std::string d = replay_dir("frames");
  ASSERT_EQ(run_mrtb({"run", cfg_file(d, "{model: ideal}"), "--transport", "inproc", "--out", d + "/r", "--quiet"},
                     d + "/run.log"),
            0);
  const std::string trial = d + "/r/trials/trial_0";
  const EventLog log = read_event_log(trial + "/events.csv");
  const double end = std::get<EndEvent>(log.events.back()).t;
  ASSERT_EQ(run_mrtb({"replay", trial, "--frames", "5"}, d + "/frames.txt"), 0);
  const std::string text = read_file_or_empty(d + "/frames.txt");
  // Five frames, the i-th being the log's state at end * i / 4, drawn from the log's own positions.
  size_t at = 0;
  for (int i = 0; i < 5; ++i) {
    const double t = end * i / 4.0;
    const ReplayState s = state_after(log, records_until(log, t));
    const std::string frame = render_frame(s);
    // numbered from 0 (the start), as docs/observing.md and the interactive replay number them
    const std::string head = "=== frame " + std::to_string(i) + "/5 at t=";
    ASSERT_NE(text.find(head, at), std::string::npos) << head << "\n" << text;
    const size_t k = text.find(frame, at);
    ASSERT_NE(k, std::string::npos) << "frame " << i;
    at = k + frame.size();
    // Each robot is drawn at its cell: its id at column 4 + 3x of row (G - 1 - y); every cell ends in a
    // space, so neighbours (a visited target beside a robot: "#1 1>") never run together.
    std::vector<std::string> lines;
    std::istringstream in(frame);
    for (std::string l; std::getline(in, l);) lines.push_back(l);
    for (int r = 0; r < s.h.robots; ++r) {
      const Cell c = s.pos[size_t(r)];
      EXPECT_EQ(lines[size_t(2 + (s.h.grid_side - 1 - c.y))][size_t(4 + 3 * c.x)], char('0' + r)) << "frame " << i;
    }
    for (int y = 0; y < s.h.grid_side; ++y)
      for (int x = 0; x < s.h.grid_side; ++x)
        EXPECT_EQ(lines[size_t(2 + y)][size_t(4 + 3 * x + 2)], ' ') << "frame " << i << " row " << y << " cell " << x;
    // Before any move the robots are at their starts; the last frame is the end.
    if (i == 0) {
      EXPECT_EQ(s.pos, log.header.starts);
    }
    if (i == 4) {
      EXPECT_TRUE(s.ended);
    }
  }
  EXPECT_EQ(text.find("=== frame 5/"), std::string::npos);
  // --at T: every wake with clock <= T, nothing later.
  const double T = end / 3;
  ASSERT_EQ(run_mrtb({"replay", trial, "--at", std::to_string(T)}, d + "/at.txt"), 0);
  const ReplayState s = state_after(log, records_until(log, std::stod(std::to_string(T))));
  EXPECT_EQ(read_file_or_empty(d + "/at.txt"), render_frame(s));
  EXPECT_LE(s.clock, T);
  EXPECT_FALSE(s.ended);
  EXPECT_GT(s.events, 0);
}

// A log that stops early (its trial's process was killed) replays up to its last complete record and
// says so; a partial last line is dropped. Corruption inside a log stays an error (exit 2, file and line).
TEST(Replay, TruncatedLogReplaysUpToItsLastRecordAndSaysSo) {
  const std::string d = replay_dir("cut");
  ASSERT_EQ(run_mrtb({"run", cfg_file(d, "{model: ideal}"), "--transport", "inproc", "--out", d + "/r", "--quiet"},
                     d + "/run.log"),
            0);
  const std::string whole = read_file_or_empty(d + "/r/trials/trial_0/events.csv");
  std::string text = whole.substr(0, whole.size() / 2);
  const std::string partial = text.substr(text.rfind('\n') + 1);  // half a line
  text.resize(text.rfind('\n') + 1);
  for (const bool with_partial : {false, true}) {
    SCOPED_TRACE(with_partial ? "a partial last line" : "cut at a line end");
    std::ofstream(d + "/cut.csv") << text << (with_partial ? partial : "");
    const EventLog cut = read_event_log(d + "/cut.csv", true);
    ASSERT_TRUE(cut.truncated());
    EXPECT_FALSE(cut.ended);
    EXPECT_NE(cut.truncation.find("no end record after line "), std::string::npos) << cut.truncation;
    EXPECT_EQ(cut.truncation.find("partial last line") != std::string::npos, with_partial) << cut.truncation;
    // Strictly read (the live view's "finished" test, the tables' checks) it is still refused.
    EXPECT_THROW(read_event_log(d + "/cut.csv"), InputError);
    ASSERT_EQ(run_mrtb({"replay", d + "/cut.csv", "--frames", "2"}, d + "/frames.txt"), 0)
        << read_file_or_empty(d + "/frames.txt");
    const std::string out = read_file_or_empty(d + "/frames.txt");
    EXPECT_NE(out.find("mrtb replay: " + d + "/cut.csv: truncated: no end record after line "), std::string::npos)
        << out;
    // The last frame is the state after every complete record, marked truncated, not "running" or an end.
    const ReplayState last = state_after(cut, cut.events.size());
    EXPECT_EQ(state_word(last), "truncated");
    EXPECT_NE(out.find(render_frame(last)), std::string::npos) << out;
    EXPECT_NE(out.find("log truncated: no end record"), std::string::npos) << out;
    EXPECT_GT(last.events, 0);
    // Earlier frames are not marked.
    EXPECT_EQ(state_word(state_after(cut, cut.events.size() - 1)), "running");
  }
  // A trial that failed before its first event leaves the header alone: its start, at t = 0.
  std::string header;
  for (size_t a = 0, nl; (nl = whole.find('\n', a)) != std::string::npos; a = nl + 1) {
    const char k = whole[a];
    if (k != 'V' && k != 'T' && k != 'N' && k != 'G' && k != 'R') break;
    header += whole.substr(a, nl + 1 - a);
  }
  std::ofstream(d + "/header.csv") << header;
  const EventLog h = read_event_log(d + "/header.csv", true);
  EXPECT_TRUE(h.truncated());
  EXPECT_TRUE(h.events.empty());
  EXPECT_NE(h.truncation.find("t = 0.000 s"), std::string::npos) << h.truncation;
  ASSERT_EQ(run_mrtb({"replay", d + "/header.csv", "--frames", "1"}, d + "/h.txt"), 0)
      << read_file_or_empty(d + "/h.txt");
  EXPECT_NE(read_file_or_empty(d + "/h.txt").find("t=0.000 s  event 0  targets 0/10  truncated"), std::string::npos)
      << read_file_or_empty(d + "/h.txt");
}

TEST(Replay, CorruptLogIsExitTwoWithFileAndLine) {
  const std::string d = replay_dir("corrupt");
  ASSERT_EQ(run_mrtb({"run", cfg_file(d, "{model: ideal}"), "--transport", "inproc", "--out", d + "/r", "--quiet"},
                     d + "/run.log"),
            0);
  std::string text = read_file_or_empty(d + "/r/trials/trial_0/events.csv");
  const size_t mid = text.find("\nS,", text.size() / 2) + 1;  // a step record in the middle
  text.replace(mid + 2, 1, "z");                                  // its time is no number
  std::ofstream(d + "/bad.csv") << text;
  EXPECT_EQ(run_mrtb({"replay", d + "/bad.csv", "--frames", "2"}, d + "/err.txt"), 2);
  const std::string err = read_file_or_empty(d + "/err.txt");
  EXPECT_EQ(err.rfind("mrtb: error: " + d + "/bad.csv:", 0), 0u) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  // A truncated log whose header is incomplete has nothing to replay: still exit 2.
  std::ofstream(d + "/head.csv") << text.substr(0, text.find('\n') + 1);
  EXPECT_EQ(run_mrtb({"replay", d + "/head.csv"}, d + "/err1.txt"), 2);
  EXPECT_NE(read_file_or_empty(d + "/err1.txt").find("the header is incomplete"), std::string::npos)
      << read_file_or_empty(d + "/err1.txt");
  EXPECT_EQ(run_mrtb({"replay", d + "/nothing-here"}, d + "/err2.txt"), 2);
}

TEST(Replay, PlotIsAValidPictureAndItsDataHoldEveryRobotsPath) {
  const std::string d = replay_dir("plot");
  ASSERT_EQ(run_mrtb({"run", cfg_file(d, "{model: bernoulli, p: 0.25}"), "--transport", "inproc", "--out", d + "/r",
                      "--quiet"},
                     d + "/run.log"),
            0);
  const std::string trial = d + "/r/trials/trial_1";
  ASSERT_EQ(run_mrtb({"replay", trial, "--plot", d + "/pics/t.png"}, d + "/p1.log"), 0)
      << read_file_or_empty(d + "/p1.log");
  // t.svg shares t.dat and t.gp with t.png: replacing them takes --force.
  ASSERT_EQ(run_mrtb({"replay", trial, "--plot", d + "/pics/t.svg"}, d + "/p2.log"), 2)
      << read_file_or_empty(d + "/p2.log");
  ASSERT_EQ(run_mrtb({"replay", trial, "--plot", d + "/pics/t.svg", "--force"}, d + "/p2.log"), 0)
      << read_file_or_empty(d + "/p2.log");
  const std::string png = read_file_or_empty(d + "/pics/t.png"), svg = read_file_or_empty(d + "/pics/t.svg");
  ASSERT_GT(png.size(), 1000u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  // The data file: one block per robot with every cell of its path, in order.
  const EventLog log = read_event_log(trial + "/events.csv");
  const ReplayState s = state_after(log, log.events.size());
  std::istringstream dat(read_file_or_empty(d + "/pics/t.dat"));
  std::vector<std::vector<Cell>> blocks(1);
  int blank = 0;
  for (std::string l; std::getline(dat, l);) {
    if (l.empty()) {
      if (++blank == 2 && !blocks.back().empty()) blocks.emplace_back();
      continue;
    }
    blank = 0;
    if (l[0] == '#') continue;
    std::istringstream f(l);
    Cell c;
    f >> c.x >> c.y;
    blocks.back().push_back(c);
  }
  ASSERT_GE(blocks.size(), size_t(s.h.robots));
  for (int r = 0; r < s.h.robots; ++r) {
    EXPECT_EQ(blocks[size_t(r)], s.trail[size_t(r)]) << "robot " << r;
    EXPECT_EQ(int(s.trail[size_t(r)].size()), s.steps[size_t(r)] + 1);
  }
  // The title names the allocator and B, the loss model with its parameters, the delay and the clock.
  const std::string gp = read_file_or_empty(d + "/pics/t.gp"), dat_text = read_file_or_empty(d + "/pics/t.dat");
  for (const char* part : {"allocator acbba B=3", "\\nloss bernoulli p=0.25\\n",
                           "delay uniform mean 0.04 s jitter +-0.01 s", "rate unlimited", "clock virtual"})
    EXPECT_NE(gp.find(part), std::string::npos) << part << "\n" << gp;
  // The timeline: one mark per message copy, of its kind, as many of each as the log holds.
  const auto fates = log_fates(log);
  EXPECT_EQ(dat_fates(dat_text), fates);
  ASSERT_GT(fates.count("model"), 0u);
  EXPECT_NE(gp.find("title 'dropped: model (" + std::to_string(fates.at("model")) + ")'"), std::string::npos) << gp;
  EXPECT_NE(gp.find("title 'delivered (" + std::to_string(fates.at("delivered")) + ")'"), std::string::npos) << gp;
  EXPECT_NE(gp.find("ytics ('0>1' 0, '0>2' 1"), std::string::npos) << "a row per directed link";
  EXPECT_TRUE(dat_index(dat_text, "collisions").empty());
  EXPECT_EQ(gp.find("title 'collision"), std::string::npos);
  EXPECT_NE(run_mrtb({"replay", trial, "--plot", d + "/pics/t.jpg"}, d + "/p3.log"), 0);
}

// The timeline shows a partition, a blackout and the rate queue's drops by cause; a collision record is
// marked on the map and on the timeline; a schema-1 log is drawn with what it records.
TEST(Replay, PictureTimelineShowsEachDropCauseAndTheMapACollision) {
  const std::string d = replay_dir("timeline");
  // configs/loss/schedule_partition.yaml as it is: robots 0, 1 cut from 2, 3 between 30 and 90 s.
  ASSERT_EQ(run_mrtb({"run", std::string(MRTB_SOURCE_DIR) + "/configs/loss/schedule_partition.yaml", "--transport",
                      "inproc", "--num-trials", "1", "--out", d + "/part", "--quiet"},
                     d + "/part.log"),
            0)
      << read_file_or_empty(d + "/part.log");
  const std::string trial = d + "/part/trials/trial_0";
  ASSERT_EQ(run_mrtb({"replay", trial, "--plot", d + "/part.png"}, d + "/p.log"), 0)
      << read_file_or_empty(d + "/p.log");
  EXPECT_EQ(read_file_or_empty(d + "/part.png").substr(0, 4), "\x89PNG");
  const EventLog log = read_event_log(trial + "/events.csv");
  const std::string gp = read_file_or_empty(d + "/part.gp"), dat = read_file_or_empty(d + "/part.dat");
  EXPECT_NE(gp.find("loss schedule over bernoulli p=0.25: partition {0 1} at 30 s; heal at 90 s"), std::string::npos)
      << gp;
  EXPECT_NE(gp.find("allocator hipc B=3"), std::string::npos);
  const auto fates = log_fates(log);
  EXPECT_EQ(dat_fates(dat), fates);
  ASSERT_GT(fates.count("partition"), 0u) << "trial 0 runs past t = 30 s";
  EXPECT_NE(gp.find("title 'dropped: partition (" + std::to_string(fates.at("partition")) + ")'"), std::string::npos);
  long cross = 0;
  for (auto& l : dat_index(dat, "fates")) {
    std::istringstream f(l);
    double t;
    int row, a, b, kind;
    std::string word;
    f >> t >> row >> a >> b >> kind >> word;
    EXPECT_EQ(row, a * 3 + (b < a ? b : b - 1)) << l;
    if (word != "partition") continue;
    ++cross;
    EXPECT_NE(a < 2, b < 2) << "a partition drop on a cross link: " << l;
    EXPECT_TRUE(t >= 30 && t < 90) << l;
  }
  EXPECT_EQ(cross, fates.at("partition"));

  // A blackout and the rate queue (drop causes the schedule above does not make).
  const std::string sched =
      "{model: schedule, base: {model: bernoulli, p: 0.1}, events: [{at: 5.0, action: blackout, robot: 2, until: 40.0}],"
      " rate: {bytes_per_s: 120, queue_limit: 20}}";
  ASSERT_EQ(
      run_mrtb({"run", cfg_file(d, sched), "--transport", "inproc", "--num-trials", "1", "--out", d + "/bq", "--quiet"},
               d + "/bq.log"),
      0)
      << read_file_or_empty(d + "/bq.log");
  ASSERT_EQ(run_mrtb({"replay", d + "/bq/trials/trial_0", "--plot", d + "/bq.png"}, d + "/bq-p.log"), 0)
      << read_file_or_empty(d + "/bq-p.log");
  const auto bq = log_fates(read_event_log(d + "/bq/trials/trial_0/events.csv"));
  EXPECT_EQ(dat_fates(read_file_or_empty(d + "/bq.dat")), bq);
  EXPECT_GT(bq.count("blackout"), 0u);
  EXPECT_GT(bq.count("queue"), 0u);
  const std::string bq_gp = read_file_or_empty(d + "/bq.gp");
  EXPECT_NE(bq_gp.find("rate 120 B/s queue 20"), std::string::npos) << bq_gp;
  for (const char* k : {"blackout", "queue"})
    EXPECT_NE(bq_gp.find("title 'dropped: " + std::string(k) + " (" + std::to_string(bq.at(k)) + ")'"),
              std::string::npos)
        << k;

  // A collision record (as either clock's world writes one) before the end: marked on the map and the
  // timeline.
  std::string text = read_file_or_empty(trial + "/events.csv");
  const size_t end = text.rfind("\nE,") + 1;
  text.insert(end, "C,31.5,0,1,7,8,1\n");
  std::ofstream(d + "/coll.csv") << text;
  ASSERT_EQ(run_mrtb({"replay", d + "/coll.csv", "--plot", d + "/coll.png"}, d + "/c.log"), 0)
      << read_file_or_empty(d + "/c.log");
  EXPECT_EQ(read_file_or_empty(d + "/coll.png").substr(0, 4), "\x89PNG");
  const auto coll = dat_index(read_file_or_empty(d + "/coll.dat"), "collisions");
  ASSERT_EQ(coll.size(), 1u);
  EXPECT_EQ(coll[0], "7 8 31.5 0 1 1 \"collision 00<>01 31.5s\"");
  const std::string cgp = read_file_or_empty(d + "/coll.gp");
  EXPECT_NE(cgp.find("with points pt 3 ps 3.5 lw 3 lc rgb '#e00000' title 'collision'"), std::string::npos) << cgp;
  EXPECT_NE(cgp.find("with vectors nohead lw 2 dt 2 lc rgb '#e00000' title 'collision (1)'"), std::string::npos);
  EXPECT_NE(cgp.find("  1 collision\\n"), std::string::npos) << "the title counts it";

  // A schema-1 log (no N record): drawn, its title saying what it does not record.
  std::string old = read_file_or_empty(trial + "/events.csv");
  ASSERT_EQ(old.rfind("V,mrtb-events,2\n", 0), 0u);
  old.replace(0, 16, "V,mrtb-events,1\n");
  const size_t n_at = old.find("\nN,") + 1;
  old.erase(n_at, old.find('\n', n_at) + 1 - n_at);
  std::ofstream(d + "/old.csv") << old;
  ASSERT_EQ(run_mrtb({"replay", d + "/old.csv", "--plot", d + "/old.png"}, d + "/o.log"), 0)
      << read_file_or_empty(d + "/o.log");
  EXPECT_NE(
      read_file_or_empty(d + "/old.gp").find("loss schedule (a schema-1 log: parameters, delay and rate not recorded)"),
      std::string::npos);
  EXPECT_EQ(dat_fates(read_file_or_empty(d + "/old.dat")), fates);

  // A log that stops early (a killed process) is drawn up to its last record, titled truncated.
  const std::string whole = read_file_or_empty(trial + "/events.csv");
  std::ofstream(d + "/cut.csv") << whole.substr(0, whole.size() * 2 / 3);
  ASSERT_EQ(run_mrtb({"replay", d + "/cut.csv", "--plot", d + "/cut.png"}, d + "/cut.log"), 0)
      << read_file_or_empty(d + "/cut.log");
  EXPECT_EQ(read_file_or_empty(d + "/cut.png").substr(0, 4), "\x89PNG");
  EXPECT_NE(read_file_or_empty(d + "/cut.gp").find("allocator hipc B=3  log truncated at t = "), std::string::npos);
  EXPECT_EQ(dat_fates(read_file_or_empty(d + "/cut.dat")), log_fates(read_event_log(d + "/cut.csv", true)));
}

// Beyond 6 robots the timeline and the bar chart have a row per receiver, not per link.
TEST(Replay, PictureOfManyRobotsHasARowPerReceiver) {
  const std::string d = replay_dir("many");
  // A scenario of its own: the study's has targets on the start cells of 16 robots (x = 0).
  std::ofstream(d + "/sc.csv") << "trial_id,target1_x,target1_y,target2_x,target2_y,target3_x,target3_y\n"
                               << "0,16,15,9,14,7,16\n";
  std::ofstream(d + "/cfg.yaml") << "mission:\n  grid_size: 19\n  robots: 16\n  scenario_file: " << d
                                 << "/sc.csv\n  num_trials: 1\n"
                                 << "allocator: {name: acbba, bundle_length: 3}\nchannel: {model: bernoulli, p: 0.25}\n";
  ASSERT_EQ(run_mrtb({"run", d + "/cfg.yaml", "--transport", "inproc", "--out", d + "/r", "--quiet"}, d + "/run.log"),
            0)
      << read_file_or_empty(d + "/run.log");
  const std::string trial = d + "/r/trials/trial_0";
  ASSERT_EQ(run_mrtb({"replay", trial, "--plot", d + "/m.png"}, d + "/m.log"), 0) << read_file_or_empty(d + "/m.log");
  EXPECT_EQ(read_file_or_empty(d + "/m.png").substr(0, 4), "\x89PNG");
  const std::string gp = read_file_or_empty(d + "/m.gp"), dat = read_file_or_empty(d + "/m.dat");
  EXPECT_NE(gp.find("one row per receiver"), std::string::npos);
  EXPECT_NE(gp.find("ytics ('to 00' 0, 'to 01' 1"), std::string::npos) << gp;
  EXPECT_EQ(dat_index(dat, "receivers").size(), 16u);
  const EventLog log = read_event_log(trial + "/events.csv");
  EXPECT_EQ(dat_fates(dat), log_fates(log));
  for (auto& l : dat_index(dat, "fates")) {
    std::istringstream f(l);
    double t;
    int row, a, b;
    f >> t >> row >> a >> b;
    ASSERT_EQ(row, b) << l;
  }
}

TEST(Replay, OutputPlotsDrawsEveryTrialsPicture) {
  const std::string d = replay_dir("plots");
  std::string cfg = read_file_or_empty(cfg_file(d, "{model: ideal}")) + "output: {plots: true, event_log: false}\n";
  std::ofstream(d + "/p.yaml") << cfg;
  ASSERT_EQ(run_mrtb({"run", d + "/p.yaml", "--transport", "inproc", "--out", d + "/r", "--quiet"}, d + "/run.log"), 0)
      << read_file_or_empty(d + "/run.log");
  for (int t = 0; t < 3; ++t) {
    const std::string dir = d + "/r/trials/trial_" + std::to_string(t);
    EXPECT_EQ(read_file_or_empty(dir + "/trajectories.png").substr(0, 4), "\x89PNG") << dir;
    EXPECT_TRUE(fs::exists(dir + "/trajectories.dat"));
    EXPECT_FALSE(fs::exists(dir + "/events.csv"));  // event_log: false: drawn, then not kept
  }
  EXPECT_NE(read_file_or_empty(d + "/r/config_used.yaml").find("plots: true"), std::string::npos);
}
