// The event log (docs/observing.md): recording changes no outcome, the log says what the trial did
// (every count of the tables can be recomputed from it), drop causes, and the strict reader.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "mrtb/core/errors.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/orchestrator/runner.hpp"
#include "mrtb/sim/event_log.hpp"
#include "mrtb/sim/tables.hpp"

#include "support/test_util.hpp"
#include "support/trial_util.hpp"

using namespace mrtb;
using test::tables_text;
namespace fs = std::filesystem;

namespace {

std::string tmpdir(const std::string& name) { return test::scratch_dir("mrtb-observe", name); }

RunConfig config(const std::string& dir, const std::string& alloc, const std::string& channel, int robots = 4) {
  const std::string path = dir + "/cfg.yaml";
  std::ofstream(path) << "mission:\n  grid_size: 19\n  robots: " << robots << "\n  scenario_file: " << MRTB_SOURCE_DIR
                      << "/configs/scenarios/known_visit_10target_300.csv\n"
                      << "allocator: {name: " << alloc << ", bundle_length: 3}\n"
                      << "channel: " << channel << "\n";
  return load_run_config(path);
}

using test::read_file_or_empty;

const char* kSchedule =
    "{model: schedule, base: {model: bernoulli, p: 0.1}, events: [{at: 10.0, action: blackout, robot: 2, until: 40.0},"
    " {at: 50.0, action: partition, robots: [0, 1]}, {at: 90.0, action: heal}]}";
const char* kRate = "{model: bernoulli, p: 0.1, rate: {bytes_per_s: 120, queue_limit: 20}}";

// Every count the tables hold about messages, moves and targets, recomputed from the log alone.
void expect_log_matches_outcome(const EventLog& log, const TrialOutcome& out, const std::string& what) {
  const int n = log.header.robots;
  std::vector<long> sent(size_t(n * n)), dropped(size_t(n * n)), delivered(size_t(n * n));
  std::vector<int> steps(static_cast<size_t>(n)), found(static_cast<size_t>(n));
  std::vector<Cell> pos = log.header.starts;
  long published = 0, stepsrec = 0;
  ASSERT_TRUE(log.ended) << what;
  const auto& end = std::get<EndEvent>(log.events.back());
  for (auto& ev : log.events) {
    if (std::holds_alternative<PublishEvent>(ev)) ++published;
    if (auto* f = std::get_if<FateEvent>(&ev)) {
      sent[size_t(f->sender * n + f->receiver)] += 1;
      if (!f->delivered) dropped[size_t(f->sender * n + f->receiver)] += 1;
      if (f->delivered && f->t <= end.t + 1e-12) delivered[size_t(f->sender * n + f->receiver)] += 1;
    }
    if (auto* m = std::get_if<MoveEvent>(&ev)) {
      EXPECT_EQ(m->from, pos[size_t(m->robot)]) << what;
      pos[size_t(m->robot)] = m->to;
      steps[size_t(m->robot)] += 1;
      if (m->first_visit) found[size_t(m->robot)] += 1;
    }
    if (auto* s = std::get_if<StepEvent>(&ev)) {
      ++stepsrec;
      EXPECT_EQ(s->pos, pos[size_t(s->robot)]) << what;
    }
  }
  EXPECT_EQ(published, out.bus.sent_total) << what;
  EXPECT_EQ(sent, out.bus.link_sent) << what;
  EXPECT_EQ(dropped, out.bus.link_dropped) << what;
  EXPECT_EQ(delivered, out.bus.link_delivered) << what;
  EXPECT_EQ(stepsrec, out.events) << what;
  EXPECT_EQ(end.events, out.events) << what;
  EXPECT_EQ(end.t, out.clock) << what;
  EXPECT_EQ(end.status, status_name(out.status)) << what;
  EXPECT_EQ(pos, out.truth->positions()) << what;
  for (int r = 0; r < n; ++r) {
    EXPECT_EQ(steps[size_t(r)], out.truth->credit()[size_t(r)].steps_total) << what << " robot " << r;
    EXPECT_EQ(found[size_t(r)], out.truth->credit()[size_t(r)].targets_found) << what << " robot " << r;
  }
}

}  // namespace

TEST(EventLog, RecordingChangesNoOutcomeAndTheLogHoldsEveryCount) {
  std::map<std::string, long> causes;
  for (auto alloc : {"acbba", "pi", "hipc"})
    for (auto ch : {"{model: ideal}", "{model: bernoulli, p: 0.25}", kSchedule, kRate}) {
      const std::string d = tmpdir(std::string(alloc) + "-" + std::to_string(causes.size()));
      RunConfig cfg = config(d, alloc, ch);
      auto scs = load_selected_scenarios(cfg);
      for (int t : {0, 7}) {
        TrialSpec spec = make_trial_spec(cfg, scs[size_t(t)]);
        const std::string what = std::string(alloc) + " " + ch + " trial " + std::to_string(t);
        TrialOutcome plain = run_trial_inproc(spec);
        const std::string path = d + "/events_" + std::to_string(t) + ".csv";
        TrialOutcome logged;
        {
          EventLogWriter w(path, event_log_header(spec));
          logged = run_trial_inproc(spec, &w);
        }
        EXPECT_EQ(tables_text(spec, plain), tables_text(spec, logged)) << what;
        EXPECT_EQ(plain.rng_draws, logged.rng_draws) << what;
        EventLog log = read_event_log(path);
        expect_log_matches_outcome(log, logged, what);
        for (auto& ev : log.events)
          if (auto* f = std::get_if<FateEvent>(&ev); f && !f->delivered) causes[drop_cause_name(f->cause)] += 1;
        // Every record reads back to the line it was written as.
        std::istringstream lines(read_file_or_empty(path));
        std::string line;
        std::vector<std::string> all;
        while (std::getline(lines, line)) all.push_back(line);
        for (size_t i = 0; i < log.events.size(); ++i)
          ASSERT_EQ(event_line(log.events[i]), all[size_t(log.lines[i] - 1)]) << what;
      }
    }
  // The schedule's cuts and the rate queue's tail drops are named as such.
  EXPECT_GT(causes["model"], 0);
  EXPECT_GT(causes["partition"], 0);
  EXPECT_GT(causes["blackout"], 0);
  EXPECT_GT(causes["queue"], 0);
}

TEST(EventLog, StepRecordsCarryGoalBundleAndPlannedPath) {
  const std::string d = tmpdir("steps");
  RunConfig cfg = config(d, "acbba", "{model: ideal}");
  TrialSpec spec = make_trial_spec(cfg, load_selected_scenarios(cfg)[0]);
  {
    EventLogWriter w(d + "/e.csv", event_log_header(spec));
    run_trial_inproc(spec, &w);
  }
  EventLog log = read_event_log(d + "/e.csv");
  long with_path = 0, with_bundle = 0;
  for (auto& ev : log.events)
    if (auto* s = std::get_if<StepEvent>(&ev)) {
      if (!s->path.empty()) {
        ++with_path;
        EXPECT_EQ(s->path.front(), s->pos);  // from where the robot is ...
        ASSERT_TRUE(s->goal);
        EXPECT_EQ(s->path.back(), *s->goal);  // ... to its goal
      }
      if (!s->bundle.empty()) ++with_bundle;
    }
  EXPECT_GT(with_path, 10);
  EXPECT_GT(with_bundle, 10);
}

namespace {
std::string one_log(const std::string& d) {
  RunConfig cfg = config(d, "hipc", "{model: bernoulli, p: 0.25}", 2);
  TrialSpec spec = make_trial_spec(cfg, load_selected_scenarios(cfg)[0]);
  EventLogWriter w(d + "/good.csv", event_log_header(spec));
  run_trial_inproc(spec, &w);
  return read_file_or_empty(d + "/good.csv");
}
std::string error_of(const std::string& path) {
  try {
    read_event_log(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

// The N record carries what the picture's title names: the loss model with its parameters, the delay
// model, the rate limit and the real-time scale; a schema-1 log (without it) still reads.
TEST(EventLog, HeaderRecordsTheChannelAndTheClockAndSchemaOneStillReads) {
  const std::string d = tmpdir("header");
  RunConfig cfg = config(d, "hipc", kRate, 2);
  TrialSpec spec = make_trial_spec(cfg, load_selected_scenarios(cfg)[0]);
  spec.channel.delay = netem::DelayConfig{netem::DelayKind::Normal, 0.5, 0.125};
  {
    EventLogWriter w(d + "/rt.csv", event_log_header(spec, "realtime", 0.25));
    run_trial_inproc(spec, &w);
  }
  const EventLog rt = read_event_log(d + "/rt.csv");
  EXPECT_EQ(rt.header.schema, 2);
  EXPECT_TRUE(rt.header.details);
  EXPECT_EQ(rt.header.clock, "realtime");
  EXPECT_EQ(rt.header.scale, 0.25);
  EXPECT_EQ(rt.header.delay_kind, "normal");
  EXPECT_EQ(rt.header.delay_mean_s, 0.5);
  EXPECT_EQ(rt.header.delay_jitter_s, 0.125);
  EXPECT_EQ(rt.header.rate_bytes_per_s, 120);
  EXPECT_EQ(rt.header.queue_limit, 20);
  EXPECT_EQ(rt.header.loss, "bernoulli p=0.1");
  const std::string text = read_file_or_empty(d + "/rt.csv");
  EXPECT_NE(text.find("\nN,normal,0.5,0.125,120,20,0.25,bernoulli p=0.1\n"), std::string::npos) << text.substr(0, 200);

  cfg = config(d, "hipc", kSchedule, 4);
  spec = make_trial_spec(cfg, load_selected_scenarios(cfg)[0]);
  {
    EventLogWriter w(d + "/v.csv", event_log_header(spec));
    run_trial_inproc(spec, &w);
  }
  const EventLog v = read_event_log(d + "/v.csv");
  EXPECT_EQ(v.header.scale, 0);
  EXPECT_EQ(v.header.delay_kind, "uniform");
  EXPECT_EQ(v.header.loss,
            "schedule over bernoulli p=0.1: blackout 2 10-40 s; partition {0 1} at 50 s; heal at 90 s");
  std::vector<std::string> lines;
  {
    std::istringstream in(read_file_or_empty(d + "/v.csv"));
    for (std::string l; std::getline(in, l);) lines.push_back(l);
  }
  ASSERT_EQ(lines[0], "V,mrtb-events,2");
  ASSERT_EQ(lines[2].rfind("N,uniform,0.04,0.01,0,1000,-,", 0), 0u) << lines[2];
  auto write_lines = [&](const std::string& name, const std::vector<std::string>& ls) {
    std::ofstream o(d + "/" + name, std::ios::binary);
    for (auto& l : ls) o << l << "\n";
    return d + "/" + name;
  };
  // Schema 1: no N record; the same events, the details unknown.
  auto old = lines;
  old[0] = "V,mrtb-events,1";
  old.erase(old.begin() + 2);
  const EventLog o = read_event_log(write_lines("old.csv", old));
  EXPECT_FALSE(o.header.details);
  EXPECT_EQ(o.header.channel, "schedule");
  ASSERT_EQ(o.events.size(), v.events.size());
  for (size_t i = 0; i < v.events.size(); ++i) EXPECT_EQ(event_line(o.events[i]), event_line(v.events[i]));
  // Schema 2 without its N record, a scale in virtual time, an N record among the events: errors.
  auto bad = old;
  bad[0] = "V,mrtb-events,2";
  EXPECT_NE(error_of(write_lines("non.csv", bad)).find(":3: expected the channel record N"), std::string::npos)
      << error_of(d + "/non.csv");
  bad = lines;
  bad[2] = "N,uniform,0.04,0.01,0,1000,1,ideal";
  EXPECT_NE(error_of(write_lines("scale.csv", bad)).find(":3: scale: must be - in virtual time"), std::string::npos);
  bad = lines;
  bad.insert(bad.end() - 1, lines[2]);
  EXPECT_NE(error_of(write_lines("late.csv", bad)).find("a header record after the first event"), std::string::npos);
}

TEST(EventLog, CorruptOrTruncatedLogIsAOneLineErrorNamingFileAndLine) {
  const std::string d = tmpdir("strict");
  const std::string good = one_log(d);
  EXPECT_EQ(error_of(d + "/good.csv"), "");
  std::vector<std::string> lines;
  {
    std::istringstream in(good);
    std::string l;
    while (std::getline(in, l)) lines.push_back(l);
  }
  auto write_lines = [&](const std::string& name, const std::vector<std::string>& v, bool last_nl = true) {
    std::string p = d + "/" + name;
    std::ofstream o(p, std::ios::binary);
    for (size_t i = 0; i < v.size(); ++i) o << v[i] << (i + 1 < v.size() || last_nl ? "\n" : "");
    return p;
  };
  auto expect_error = [&](const std::string& p, int line, const std::string& part) {
    const std::string e = error_of(p);
    EXPECT_EQ(e.rfind(p + ":" + std::to_string(line) + ": ", 0), 0u) << e;
    EXPECT_NE(e.find(part), std::string::npos) << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  };
  // a corrupted number in the middle
  size_t mid = lines.size() / 2;
  while (lines[mid][0] != 'S') ++mid;
  auto bad = lines;
  bad[mid].replace(2, 1, "z");
  expect_error(write_lines("num.csv", bad), int(mid + 1), "time");
  // a robot out of range
  bad = lines;
  bad[mid] = "S,1.0,7,0,0,1,0,moved,1,-,-,-";
  expect_error(write_lines("robot.csv", bad), int(mid + 1), "robot");
  // an unknown record
  bad = lines;
  bad[mid] = "Q,1.0";
  expect_error(write_lines("kind.csv", bad), int(mid + 1), "unknown record type");
  // truncated: the end record is missing
  bad.assign(lines.begin(), lines.end() - 1);
  expect_error(write_lines("noend.csv", bad), int(bad.size()), "truncated");
  // truncated mid-line
  bad.assign(lines.begin(), lines.begin() + long(mid) + 1);
  bad.back() = bad.back().substr(0, bad.back().size() / 2);
  expect_error(write_lines("cut.csv", bad, false), int(mid + 1), "truncated line");
  // not a log at all / another schema
  expect_error(write_lines("other.csv", {"a,b,c"}), 1, "not an mrtb event log");
  bad = lines;
  bad[0] = "V,mrtb-events,99";
  expect_error(write_lines("schema.csv", bad), 1, "schema 99");
  // a record after the end
  bad = lines;
  bad.push_back(lines[mid]);
  expect_error(write_lines("after.csv", bad), int(bad.size()), "after the end record");
}

// An events.csv that is a folder is said to be one (it was reported as an "empty event log"), by the
// reader and by `mrtb replay` of the trial folder.
TEST(EventLog, AnEventLogThatIsAFolderIsSaidToBeOne) {
  const std::string d = tmpdir("folder-log");
  fs::create_directories(d + "/trial/events.csv");
  try {
    read_event_log(d + "/trial/events.csv");
    FAIL() << "read a folder as an event log";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("events.csv: is a folder, not an event log"), std::string::npos) << e.what();
  }
  const std::string err = d + "/err.txt";
  EXPECT_EQ(test::run_command({test::mrtb_tool(), "replay", d + "/trial"}, d + "/out.txt", err), 2);
  std::ifstream f(err);
  const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("is a folder, not an event log"), std::string::npos) << text;
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1) << text;
}

TEST(EventLog, ParserFedInPiecesReadsWhatAWholeReadReads) {
  const std::string d = tmpdir("pieces");
  const std::string good = one_log(d);
  EventLogParser p("x");
  for (size_t i = 0; i < good.size(); i += 97) p.feed(good.substr(i, 97));
  p.finish();
  EventLog whole = read_event_log(d + "/good.csv");
  ASSERT_EQ(p.log().events.size(), whole.events.size());
  for (size_t i = 0; i < whole.events.size(); ++i) EXPECT_EQ(event_line(p.log().events[i]), event_line(whole.events[i]));
}

TEST(EventLog, ConfigKeyIsStrictAndDumped) {
  const std::string d = tmpdir("cfg");
  auto load = [&](const std::string& v) {
    std::ofstream(d + "/c.yaml") << "mission:\n  scenario_file: " << MRTB_SOURCE_DIR
                                 << "/configs/scenarios/known_visit_10target_300.csv\noutput:\n  event_log: " << v << "\n";
    return load_run_config(d + "/c.yaml");
  };
  EXPECT_EQ(load("true").event_log, EventLogMode::On);
  EXPECT_EQ(load("false").event_log, EventLogMode::Off);
  EXPECT_EQ(load("failed").event_log, EventLogMode::Failed);
  try {
    load("sometimes");
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("key 'output.event_log': must be true, false or failed (got 'sometimes')"),
              std::string::npos)
        << e.what();
  }
  RunConfig c = load("failed");
  EXPECT_NE(dump_run_config(c).find("event_log: failed"), std::string::npos);
  EXPECT_EQ(load_run_config((std::ofstream(d + "/again.yaml") << dump_run_config(c), d + "/again.yaml")).event_log,
            EventLogMode::Failed);
}

TEST(EventLog, InprocRunnerWritesTheLogIntoTheTrialFolderOnlyWhenAsked) {
  const std::string d = tmpdir("runner");
  RunConfig cfg = config(d, "acbba", "{model: ideal}", 2);
  TrialSpec spec = make_trial_spec(cfg, load_selected_scenarios(cfg)[0]);
  InprocRunner r;
  r.run(cfg, spec, d + "/default");
  EXPECT_FALSE(fs::exists(d + "/default/events.csv"));  // Default (a campaign's) records nothing
  cfg.event_log = EventLogMode::On;
  TrialOutcome o = r.run(cfg, spec, d + "/on");
  ASSERT_TRUE(fs::exists(d + "/on/events.csv"));
  finish_trial_observation(cfg, d + "/on", o.status == TrialStatus::Completed);
  EXPECT_TRUE(fs::exists(d + "/on/events.csv"));
  cfg.event_log = EventLogMode::Failed;
  o = r.run(cfg, spec, d + "/failed");
  ASSERT_TRUE(fs::exists(d + "/failed/events.csv"));
  finish_trial_observation(cfg, d + "/failed", true);  // an ok trial's log is not kept
  EXPECT_FALSE(fs::exists(d + "/failed/events.csv"));
  o = r.run(cfg, spec, d + "/failed2");
  finish_trial_observation(cfg, d + "/failed2", false);  // a failed one's is
  EXPECT_TRUE(fs::exists(d + "/failed2/events.csv"));
}
