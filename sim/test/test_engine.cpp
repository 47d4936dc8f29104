#include <gtest/gtest.h>

#include <sstream>
#include <variant>

#include "mrtb/core/format.hpp"
#include "mrtb/core/pyrandom.hpp"
#include "mrtb/sim/tables.hpp"
#include "mrtb/sim/trial.hpp"

using namespace mrtb;

namespace {
TrialSpec spec_for(const std::vector<Cell>& targets, uint64_t seed = 0) {
  TrialSpec s;
  s.grid_side = 19;
  s.robots = 4;
  s.starts = edge_even_starts(19, 4);
  s.scenario.trial_id = 0;
  s.scenario.targets = targets;
  s.seed = seed;
  s.allocator.name = "nearest";
  return s;
}
Message state_msg(int rid, Cell c) {
  Message m;
  m.sender = rid;
  m.seq = 1;
  m.payload = StateMsg{c};
  return m;
}
}  // namespace

TEST(Scheduler, InitialWakesFollowTheBroadcastDrawsAndPopInTimeOrder) {
  auto spec = spec_for({{5, 5}}, 11);
  TrialEngine e(spec);
  for (int r = 0; r < 4; ++r) e.on_publish(state_msg(r, spec.starts[size_t(r)]));
  e.schedule_initial_wakes();
  // replica of the reference draw order: 12 jitter draws (ideal: no drop draws), then 4 spreads
  PyRandom rng(11);
  for (int i = 0; i < 12; ++i) rng.uniform(-0.01, 0.01);
  std::vector<std::pair<double, int>> expect;
  const double span = 1.6 * 0.1;
  for (int r = 0; r < 4; ++r) expect.push_back({rng.uniform(0.0, span), r});
  std::sort(expect.begin(), expect.end());
  for (auto& [t, r] : expect) {
    int rid;
    double clock;
    ASSERT_TRUE(e.next_event(rid, clock));
    EXPECT_EQ(rid, r);
    EXPECT_EQ(clock, t);
    ASSERT_TRUE(e.finish_step(rid, StepResult{StepReason::Turn, false, 0}));
  }
  EXPECT_EQ(e.events(), 4);
}

TEST(Scheduler, IntervalsPerStepReason) {
  auto spec = spec_for({{5, 5}}, 3);
  struct Case {
    StepResult r;
    double interval;
  };
  std::vector<Case> cases{{{StepReason::Turn, false, 0}, 0.3},
                          {{StepReason::IntentSync, false, 0}, 0.1},
                          {{StepReason::PathFailed, false, 0}, 0.3},
                          {{StepReason::NoGoal, false, 0}, 0.5},
                          {{StepReason::Idle, false, 0}, 0.5},
                          {{StepReason::BlockedGoalBackoff, false, 2.25}, 2.25},
                          {{StepReason::BlockedGoalBackoff, false, 0.0}, 1e-3}};
  for (auto& c : cases) {
    TrialEngine e(spec);
    e.schedule_initial_wakes();
    int rid;
    double t0;
    ASSERT_TRUE(e.next_event(rid, t0));
    const int first = rid;
    ASSERT_TRUE(e.finish_step(rid, c.r));
    double t = 0;
    for (int k = 0; k < 100; ++k) {  // the other robots' wakes come first
      ASSERT_TRUE(e.next_event(rid, t));
      if (rid == first) break;
      ASSERT_TRUE(e.finish_step(rid, {StepReason::NoGoal, false, 0}));
    }
    EXPECT_EQ(rid, first);
    EXPECT_DOUBLE_EQ(t, t0 + c.interval) << reason_name(c.r.reason);
  }
}

TEST(Scheduler, MoveIntervalIsOneJitterDrawClampedToBounds) {
  auto spec = spec_for({{5, 5}}, 5);
  TrialEngine e(spec);
  e.schedule_initial_wakes();
  PyRandom rng(5);
  for (int r = 0; r < 4; ++r) rng.uniform(0.0, 1.6 * 0.1);
  int rid;
  double t0;
  ASSERT_TRUE(e.next_event(rid, t0));
  ASSERT_TRUE(e.finish_step(rid, {StepReason::Moved, true, 1.6}));
  double expect = t0 + std::max(1.5, std::min(1.7, 1.6 + rng.uniform(-0.1, 0.1)));
  const int first = rid;
  double t = 0;
  do {
    ASSERT_TRUE(e.next_event(rid, t));
    if (rid != first) e.finish_step(rid, {StepReason::NoGoal, false, 0});
  } while (rid != first);
  EXPECT_EQ(t, expect);
  EXPECT_EQ(e.rng_draws(), rng.draws());
}

TEST(Scheduler, EqualTimesGoToTheEarlierPush) {
  auto spec = spec_for({{5, 5}});
  spec.scheduler.async_initial_spread_s = 0.0;  // every robot wakes at exactly 0, no draw
  TrialEngine e(spec);
  e.schedule_initial_wakes();
  EXPECT_EQ(e.rng_draws(), 0u);
  for (int r = 0; r < 4; ++r) {
    int rid;
    double t;
    ASSERT_TRUE(e.next_event(rid, t));
    EXPECT_EQ(rid, r);
    EXPECT_EQ(t, 0.0);
    e.finish_step(rid, {StepReason::NoGoal, false, 0});
  }
}

TEST(Scheduler, DeliveriesArePumpedAtTheFirstWakeAfterTheirDelay) {
  auto spec = spec_for({{5, 5}});
  spec.scheduler.async_initial_spread_s = 0.0;
  spec.channel.delay.kind = netem::DelayKind::Fixed;  // exactly 0.04 s
  TrialEngine e(spec);
  e.schedule_initial_wakes();
  int rid;
  double t;
  ASSERT_TRUE(e.next_event(rid, t));  // robot 0 at t = 0
  e.on_publish(state_msg(0, {0, 1}));
  e.finish_step(rid, {StepReason::IntentSync, false, 0});  // robot 0 again at 0.1
  for (int r = 1; r < 4; ++r) {                            // robots 1..3 at t = 0: nothing due yet
    ASSERT_TRUE(e.next_event(rid, t));
    EXPECT_TRUE(e.inbox(rid).empty());
    e.finish_step(rid, {StepReason::NoGoal, false, 0});
  }
  ASSERT_TRUE(e.next_event(rid, t));  // t = 0.1 >= 0.04: all three deliveries pumped now
  EXPECT_EQ(rid, 0);
  EXPECT_EQ(e.bus().delivered_total, 3);
  for (int r = 1; r < 4; ++r) EXPECT_EQ(e.inbox(r).size(), 1u);
}

TEST(Scheduler, ProtectedMessagesAreNeverDroppedAndMakeNoModelDraw) {
  auto spec = spec_for({{5, 5}});
  spec.channel.loss = netem::BernoulliLoss{1.0};  // drop everything droppable
  TrialEngine e(spec);
  Message intent;
  intent.sender = 0;
  intent.seq = 1;
  intent.payload = IntentMsg{{0, 0}, Cell{1, 0}};
  e.on_publish(intent);
  EXPECT_EQ(e.rng_draws(), 3u * 2u);  // only the 3 jitter draws (2 words each)
  e.on_publish(state_msg(0, {0, 0}));
  EXPECT_EQ(e.bus().dropped_total, 3);
  EXPECT_EQ(e.bus().sent_total, 2);
  EXPECT_EQ(e.bus().protected_sent, 1);
}

// The baseline allocator completes every one of the 300 study scenarios, ideal and lossy, and the
// tables are consistent with world truth.
class BaselineAll300 : public ::testing::TestWithParam<bool> {};

TEST_P(BaselineAll300, EveryRunCompletesWithInvariants) {
  auto scenarios = load_scenarios(std::string(MRTB_SOURCE_DIR) + "/configs/scenarios/known_visit_10target_300.csv", 19,
                                  edge_even_starts(19, 4));
  ASSERT_EQ(scenarios.size(), 300u);
  for (auto& sc : scenarios) {
    TrialSpec s = spec_for(sc.targets, uint64_t(sc.trial_id));
    s.scenario = sc;
    if (GetParam()) s.channel.loss = netem::BernoulliLoss{0.25};
    TrialOutcome out = run_trial_inproc(s);
    ASSERT_EQ(out.status, TrialStatus::Completed) << "trial " << sc.trial_id << ": " << out.error;
    TrialTables t;
    append_trial(t, s, out, RunMeta{});
    long jsum = std::stol(t.system_performance.get(0, "total_team_steps"));
    long jmax = std::stol(t.system_performance.get(0, "max_robot_steps"));
    long sum_rows = 0;
    for (size_t r = 0; r < t.robot_performance.size(); ++r)
      sum_rows += std::stol(t.robot_performance.get(r, "steps_total"));
    EXPECT_EQ(jsum, sum_rows);
    EXPECT_LE(jmax, jsum);
    for (int r = 0; r < 4; ++r) EXPECT_EQ(out.shell[size_t(r)].steps_total, out.truth->credit()[size_t(r)].steps_total);
    ASSERT_EQ(t.target_performance.size(), 10u);
    for (size_t i = 0; i < 10; ++i) {
      EXPECT_FALSE(t.target_performance.get(i, "first_finder_robot_id").empty());
      EXPECT_FALSE(t.target_performance.get(i, "first_completion_time_s").empty());
    }
    EXPECT_EQ(t.system_performance.get(0, "all_targets_visited"), "True");
    if (!GetParam()) {
      EXPECT_EQ(out.bus.dropped_total, 0);
    }
  }
}
INSTANTIATE_TEST_SUITE_P(Channels, BaselineAll300, ::testing::Values(false, true),
                         [](auto& i) { return i.param ? "bernoulli" : "ideal"; });

TEST(Tables, CommonColumnsAndStepsGini) {
  auto spec = spec_for({{3, 0}, {3, 6}});
  TrialOutcome out = run_trial_inproc(spec);
  ASSERT_EQ(out.status, TrialStatus::Completed);
  TrialTables t;
  RunMeta meta{"ideal", "1.0", "cond", "file.csv", {{"scenario_set", "t2"}}};
  append_trial(t, spec, out, meta);
  const auto& cols = t.system_performance.columns();
  std::vector<std::string> first(cols.begin(), cols.begin() + 11);
  EXPECT_EQ(first,
            (std::vector<std::string>{"trial_id", "trial_mode", "algorithm", "comm_model", "comm_level", "grid_size",
                                      "grid_cells", "robot_count", "target_count", "condition_id", "scenario_file"}));
  EXPECT_EQ(t.system_performance.get(0, "algorithm"), "NEAREST");
  EXPECT_EQ(t.system_performance.get(0, "scenario_set"), "t2");
  std::vector<double> steps;
  for (auto& c : out.truth->credit()) steps.push_back(c.steps_total);
  EXPECT_EQ(t.system_performance.get(0, "workload_gini_steps"), py_repr(gini(steps)));
  EXPECT_EQ(t.robot_performance.size(), 4u);
  EXPECT_EQ(t.target_performance.size(), 2u);
}

// ---------------- collisions in virtual time (CollisionWatch through the engine) ----------------

namespace {
struct EventRecorder : EventSink {
  std::vector<std::variant<MoveEvent, CollisionEvent>> seen;  // moves and collisions, in order
  void step(const StepEvent&) override {}
  void publish(const PublishEvent&) override {}
  void fate(const FateEvent&) override {}
  void move(const MoveEvent& e) override { seen.emplace_back(e); }
  void collision(const CollisionEvent& e) override { seen.emplace_back(e); }
  void end(const EndEvent&) override {}
};
std::string tables_csv(const TrialSpec& s, const TrialOutcome& out) {
  TrialTables t;
  append_trial(t, s, out, RunMeta{});
  std::ostringstream o;
  for (const Table* x : {&t.trial_summary, &t.system_performance, &t.robot_performance, &t.target_performance,
                         &t.link_performance})
    x->write_csv(o);
  return o.str();
}
}  // namespace

// The engine applies the occupancy rule to every move: entering a held cell is a collision, reported
// to the sink before its move, and the move is applied all the same.
TEST(Collisions, TheEngineReportsAMoveIntoAHeldCellBeforeTheMove) {
  auto spec = spec_for({{9, 9}});
  spec.starts = {{5, 5}, {6, 5}, {0, 12}, {0, 18}};
  TrialEngine e(spec);
  EventRecorder rec;
  e.set_event_sink(&rec);
  e.on_move(1, {7, 5}, 2.0);  // robot 1 moves on east: nobody there
  e.on_move(0, {6, 5}, 2.1);  // robot 0 follows into the cell it left: no collision
  EXPECT_TRUE(e.collisions().empty());
  e.on_move(2, {0, 11}, 2.2);
  e.on_move(0, {7, 5}, 3.7);  // robot 0 enters robot 1's cell
  ASSERT_EQ(e.collisions().size(), 1u);
  const CollisionEvent& c = e.collisions()[0];
  EXPECT_EQ(c.a, 0);
  EXPECT_EQ(c.b, 1);
  EXPECT_EQ(c.cell, (Cell{7, 5}));
  EXPECT_FALSE(c.swap);
  EXPECT_DOUBLE_EQ(c.t, 3.7);
  ASSERT_EQ(rec.seen.size(), 5u);
  ASSERT_TRUE(std::holds_alternative<CollisionEvent>(rec.seen[3]));
  ASSERT_TRUE(std::holds_alternative<MoveEvent>(rec.seen[4]));
  EXPECT_EQ(std::get<MoveEvent>(rec.seen[4]).robot, 0);
  EXPECT_EQ(e.truth().position(0), (Cell{7, 5}));
}

// A study trial that collides in virtual time (HIPC B=3, ideal channel, the study's delay, scenario
// and seed 84, as configs/loss/ideal.yaml runs it): robot 01 enters (12, 5) at 29.550 s while robot
// 00 is there. The engine counts it, the sink gets it right before that move, the tables say 1, and
// detecting it changes nothing: the trial without a sink has the same outcome and tables.
TEST(Collisions, AStudyTrialCollidesInVirtualTimeAndDetectionChangesNothing) {
  auto scenarios = load_scenarios(std::string(MRTB_SOURCE_DIR) + "/configs/scenarios/known_visit_10target_300.csv", 19,
                                  edge_even_starts(19, 4));
  ASSERT_GT(scenarios.size(), 84u);
  TrialSpec s = spec_for(scenarios[84].targets, 84);
  s.scenario = scenarios[84];
  ASSERT_EQ(s.scenario.trial_id, 84);
  s.allocator.name = "hipc";
  s.allocator.bundle_length = 3;
  EventRecorder rec;
  const TrialOutcome out = run_trial_inproc(s, &rec);
  ASSERT_EQ(out.status, TrialStatus::Completed) << out.error;
  EXPECT_EQ(out.collisions, 1);
  size_t at = rec.seen.size();
  for (size_t i = 0; i < rec.seen.size(); ++i)
    if (std::holds_alternative<CollisionEvent>(rec.seen[i])) at = i;
  ASSERT_LT(at + 1, rec.seen.size()) << "no collision reported, or none before a move";
  const CollisionEvent& c = std::get<CollisionEvent>(rec.seen[at]);
  EXPECT_EQ(c.a, 1);
  EXPECT_EQ(c.b, 0);
  EXPECT_EQ(c.cell, (Cell{12, 5}));
  EXPECT_FALSE(c.swap);
  EXPECT_NEAR(c.t, 29.550, 5e-4);
  const MoveEvent& m = std::get<MoveEvent>(rec.seen[at + 1]);
  EXPECT_EQ(m.robot, 1);
  EXPECT_EQ(m.to, (Cell{12, 5}));
  EXPECT_EQ(m.t, c.t);
  // Robot 00's last move before it went into (12, 5), and it had not left.
  std::optional<Cell> zero_at;
  for (size_t i = 0; i < at; ++i)
    if (auto* mv = std::get_if<MoveEvent>(&rec.seen[i]); mv && mv->robot == 0) zero_at = mv->to;
  EXPECT_EQ(zero_at, (Cell{12, 5}));

  const TrialOutcome bare = run_trial_inproc(s);
  EXPECT_EQ(bare.collisions, 1);
  EXPECT_EQ(bare.events, out.events);
  EXPECT_EQ(bare.clock, out.clock);
  EXPECT_EQ(bare.rng_draws, out.rng_draws);
  const std::string t = tables_csv(s, out);
  EXPECT_EQ(tables_csv(s, bare), t);
  TrialTables tabs;
  append_trial(tabs, s, out, RunMeta{});
  EXPECT_EQ(tabs.system_performance.get(0, "collisions"), "1");
  EXPECT_EQ(tabs.robot_performance.get(3, "collisions"), "1");  // a trial figure, on every row
}
