// outcome.yaml, the world process's exact record of a trial: round trips to the bit and refuses garbage.
#include <gtest/gtest.h>

#include <random>
#include <sstream>

#include "mrtb/sim/tables.hpp"
#include "mrtb/world/outcome_io.hpp"

using namespace mrtb;

TEST(OutcomeIo, RoundTripsExactly) {
  std::mt19937_64 g(7);
  std::vector<Cell> targets{{3, 4}, {10, 10}, {18, 2}}, starts{{0, 0}, {0, 6}, {0, 12}, {0, 18}};
  dds::TruthLog log{19, targets, starts, {}};
  WorldTruth w(Grid{19}, targets, starts);
  std::uniform_int_distribution<int> c(0, 18), r(0, 3);
  std::uniform_real_distribution<double> t(0, 1000);
  for (int i = 0; i < 500; ++i) {
    dds::MoveRecord m{r(g), Cell{c(g), c(g)}, t(g) / 3.0};
    w.apply_move(m.rid, m.cell, m.t);
    log.moves.push_back(m);
  }
  w.apply_move(1, Cell{10, 10}, 0.1 + 0.2);
  log.moves.push_back({1, Cell{10, 10}, 0.1 + 0.2});
  TrialOutcome o;
  o.status = TrialStatus::Stagnation;
  o.error = "no progress for 2000 events: \"quoted\"\n";
  o.events = 12345;
  o.clock = 1234.5678901234567;
  o.algorithm = "HIPC";
  o.rng_draws = 987654321012ULL;
  o.truth = w;
  o.bus = BusCounters(4);
  o.bus.sent_total = 77;
  o.bus.link_dropped[5] = 3;
  o.bus.sent_by_category[2] = 11;
  ShellCounters s;
  s.steps_total = 4;
  s.blocked_task_quarantine_time_s = 1.0 / 3.0;
  s.messages_ignored = 9;
  o.shell = {s, ShellCounters{}, s, ShellCounters{}};
  netem::TraceRecord tr;
  tr.trial_id = 3;
  tr.time = 0.1 + 0.2;
  tr.sender = 1;
  tr.receiver = 2;
  tr.msg_seq = 17;
  tr.category = 2;
  tr.delivered = false;
  tr.delay = 0.041;
  tr.stream_draws = 2;
  o.channel_trace = {tr, netem::TraceRecord{}};
  std::string text = dds::outcome_to_yaml(o, log);
  TrialOutcome back = dds::outcome_from_yaml(text);
  std::string why;
  EXPECT_TRUE(dds::outcomes_equal(o, back, &why)) << why;
  EXPECT_EQ(dds::outcome_to_yaml(back, log), text);
  EXPECT_FALSE(dds::outcome_to_yaml(TrialOutcome(), dds::TruthLog()).empty());
  // the tables agree too
  TrialSpec spec;
  spec.robots = 4;
  spec.starts = starts;
  spec.scenario.targets = targets;
  TrialTables a, b;
  append_trial(a, spec, o, RunMeta{});
  append_trial(b, spec, back, RunMeta{});
  std::ostringstream sa, sb;
  a.system_performance.write_csv(sa);
  b.system_performance.write_csv(sb);
  EXPECT_EQ(sa.str(), sb.str());
}

TEST(OutcomeIo, RejectsGarbage) {
  EXPECT_THROW(dds::outcome_from_yaml("status: [\n"), std::runtime_error);
  EXPECT_THROW(dds::outcome_from_yaml("status: weird\n"), std::runtime_error);
  // the move log and the counters are lines of numbers: a short line or a stray character is refused
  std::vector<Cell> targets{{3, 4}}, starts{{0, 0}, {0, 6}};
  dds::TruthLog log{19, targets, starts, {{0, Cell{1, 0}, 0.5}, {1, Cell{1, 6}, 0.75}}};
  TrialOutcome o;
  o.truth = WorldTruth(Grid{19}, targets, starts);
  o.bus = BusCounters(2);
  o.bus.link_sent = {0, 3, 4, 0};
  const std::string text = dds::outcome_to_yaml(o, log);
  ASSERT_NE(text.find("1 1 6 0x1.8p-1\n"), std::string::npos) << text;
  ASSERT_NE(text.find("link_sent: \"0 3 4 0\""), std::string::npos) << text;
  EXPECT_NO_THROW(dds::outcome_from_yaml(text));
  auto refused = [&](const std::string& from, const std::string& to) {
    std::string bad = text;
    bad.replace(bad.find(from), from.size(), to);
    try {
      dds::outcome_from_yaml(bad);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(refused("1 1 6 0x1.8p-1", "1 1 0x1.8p-1"), "outcome: moves: line 2 has 3 fields, not 4");
  EXPECT_EQ(refused("1 1 6 0x1.8p-1", "1 1x 6 0x1.8p-1"), "outcome: bad integer '1x'");
  EXPECT_EQ(refused("1 1 6 0x1.8p-1", "1 1 4294967296 0x1.8p-1"), "outcome: bad integer '4294967296'");  // not an int
  EXPECT_EQ(refused("1 1 6 0x1.8p-1", "1 1 6 0x1.8q-1"), "outcome: bad number '0x1.8q-1'");
  EXPECT_EQ(refused("\"0 3 4 0\"", "\"0 3 4 z\""), "outcome: bad integer 'z'");
  EXPECT_EQ(refused("link_sent:", "link_sen:"), "outcome: missing bus.link_sent");
}
