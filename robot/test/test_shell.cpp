#include <gtest/gtest.h>

#include "mrtb/robot/nearest.hpp"
#include "mrtb/robot/shell.hpp"

using namespace mrtb;

namespace {
struct FakeHost : ShellHost {
  std::vector<Message> published;
  std::vector<std::pair<int, Cell>> moves;
  std::vector<double> draws_requested;
  double next_draw = 2.5;
  void publish(const Message& m) override { published.push_back(m); }
  void moved(int rid, Cell pos, double) override { moves.push_back({rid, pos}); }
  double backoff_draw(double hi) override {
    draws_requested.push_back(hi);
    return next_draw;
  }
  std::optional<IntentMsg> last_intent() const {
    for (auto it = published.rbegin(); it != published.rend(); ++it)
      if (auto* i = std::get_if<IntentMsg>(&it->payload)) return *i;
    return std::nullopt;
  }
};

Message msg_from(int sender, Payload p) {
  Message m;
  m.sender = sender;
  m.seq = 1;
  m.payload = std::move(p);
  return m;
}

struct ShellFixture {
  FakeHost host;
  ShellConfig cfg;
  std::unique_ptr<RobotShell> shell;
  void make(std::vector<Cell> targets, BlockedGoalRule rule = BlockedGoalRule::Legacy) {
    cfg.blocked_goal_rule = rule;
    shell = std::make_unique<RobotShell>(0, 2, Grid{19}, Cell{0, 0}, Cell{1, 0}, targets, cfg,
                                         std::make_unique<NearestAllocator>(), &host);
    shell->start();
  }
};
}  // namespace

TEST(Shell, StartPublishesInitialState) {
  ShellFixture f;
  f.make({{3, 0}});
  ASSERT_EQ(f.host.published.size(), 1u);
  EXPECT_EQ(std::get<StateMsg>(f.host.published[0].payload).loc, (Cell{0, 0}));
  EXPECT_EQ(f.host.published[0].seq, 1u);
}

TEST(Shell, StraightStepIsIntentSyncThenMove) {
  ShellFixture f;
  f.make({{3, 0}});
  auto r = f.shell->step(0.1);
  EXPECT_EQ(r.reason, StepReason::IntentSync);
  ASSERT_TRUE(f.host.last_intent());
  EXPECT_EQ(f.host.last_intent()->intent, (Cell{1, 0}));
  r = f.shell->step(0.2);
  EXPECT_EQ(r.reason, StepReason::Moved);
  EXPECT_TRUE(r.moved);
  EXPECT_EQ(f.shell->state().pos, (Cell{1, 0}));
  ASSERT_EQ(f.host.moves.size(), 1u);
  EXPECT_EQ(f.shell->counters().steps_total, 1);
  // a state message follows the move
  EXPECT_EQ(std::get<StateMsg>(f.host.published.back().payload).loc, (Cell{1, 0}));
  // the goal is kept after a move that did not complete it
  EXPECT_EQ(f.shell->state().current_goal, (Cell{3, 0}));
}

TEST(Shell, TurnsComeFirstOneQuarterPerWake) {
  ShellFixture f;
  f.make({{0, 3}});  // north of the start, robot faces east
  auto r = f.shell->step(0.1);
  EXPECT_EQ(r.reason, StepReason::Turn);
  EXPECT_EQ(f.shell->state().heading, (Cell{0, 1}));
  EXPECT_EQ(f.shell->step(0.4).reason, StepReason::IntentSync);
  EXPECT_EQ(f.shell->step(0.5).reason, StepReason::Moved);
  EXPECT_EQ(f.shell->state().pos, (Cell{0, 1}));
}

TEST(Shell, CollisionBlockedNextCellReplansAroundIt) {
  ShellFixture f;
  f.make({{3, 0}});
  // peer 1 announces it will enter (1,0)
  f.shell->deliver(msg_from(1, IntentMsg{{1, 1}, Cell{1, 0}}));
  auto r = f.shell->step(0.1);
  EXPECT_EQ(f.shell->counters().path_replans, 1);
  EXPECT_EQ(f.shell->counters().collision_prevention_events, 1);
  // it replanned around (1,0): the intent is another neighbour, and the first action is a turn
  ASSERT_TRUE(f.host.last_intent());
  ASSERT_TRUE(f.host.last_intent()->intent);
  EXPECT_NE(*f.host.last_intent()->intent, (Cell{1, 0}));
  EXPECT_EQ(r.reason, StepReason::Turn);
  EXPECT_EQ(f.shell->state().current_goal, (Cell{3, 0}));
}

// The protocol as the reference has it (model.md 5.6): a peer's intent replaces its collision cell by
// the cell it means to enter, so the cell it still holds until it moves is free for the others. This
// is how two robots come to stand on one cell in either clock (docs/testbed.md, "What differs from
// virtual time, and why").
TEST(Shell, APeerThatAnnouncesLeavingItsCellNoLongerBlocksIt) {
  for (bool leaving : {false, true}) {
    SCOPED_TRACE(leaving ? "peer announces leaving (1,0)" : "peer announces no intent at (1,0)");
    ShellFixture f;
    f.make({{3, 0}});
    ASSERT_EQ(f.shell->step(0.1).reason, StepReason::IntentSync);  // plans into (1,0): nothing known of peer 1
    ASSERT_EQ(f.host.last_intent()->intent, (Cell{1, 0}));
    // peer 1 stands in (1,0); it announces either that it stays or that it leaves for (1,1)
    f.shell->deliver(msg_from(1, IntentMsg{{1, 0}, leaving ? std::optional<Cell>(Cell{1, 1}) : std::nullopt}));
    const auto r = f.shell->step(0.2);
    EXPECT_EQ(r.moved, leaving);
    EXPECT_EQ(f.shell->state().pos, leaving ? (Cell{1, 0}) : (Cell{0, 0}));
    EXPECT_EQ(f.shell->counters().collision_prevention_events, leaving ? 0 : 1);
  }
}

TEST(Shell, SecondBlockForTheSameGoalTriggersTheLegacyBackoff) {
  ShellFixture f;
  f.make({{3, 0}});
  f.shell->deliver(msg_from(1, IntentMsg{{1, 1}, Cell{1, 0}}));
  f.shell->step(0.1);  // blocked once, turns north toward (0,1)
  Cell planned = *f.host.last_intent()->intent;
  // the peer now claims the detour cell too; the live check at the move blocks a second time
  f.shell->deliver(msg_from(1, IntentMsg{{1, 0}, planned}));
  StepResult r;
  for (int i = 0; i < 4; ++i) {
    r = f.shell->step(0.5 + i * 0.3);
    if (r.reason == StepReason::BlockedGoalBackoff) break;
  }
  ASSERT_EQ(r.reason, StepReason::BlockedGoalBackoff);
  ASSERT_EQ(f.host.draws_requested.size(), 1u);
  EXPECT_EQ(f.host.draws_requested[0], 5.0);
  EXPECT_EQ(r.time_cost_s, 2.5);                // sleeps the drawn wait
  EXPECT_FALSE(f.shell->state().current_goal);  // goal dropped
  EXPECT_TRUE(f.shell->state().is_quarantined({3, 0}));
  EXPECT_FALSE(f.host.last_intent()->intent);                  // intent cleared
  EXPECT_EQ(f.shell->counters().blocked_task_quarantines, 0);  // legacy has no quarantine counters
}

TEST(Shell, SecondBlockForTheSameGoalTriggersTheScheduleQuarantine) {
  ShellFixture f;
  f.make({{3, 0}}, BlockedGoalRule::Schedule);
  f.shell->deliver(msg_from(1, IntentMsg{{1, 1}, Cell{1, 0}}));
  f.shell->step(0.1);
  Cell planned = *f.host.last_intent()->intent;
  f.shell->deliver(msg_from(1, IntentMsg{{1, 0}, planned}));
  StepResult r;
  double t = 0.5;
  for (int i = 0; i < 4; ++i, t += 0.3) {
    r = f.shell->step(t);
    if (r.reason == StepReason::BlockedGoalBackoff) break;
  }
  ASSERT_EQ(r.reason, StepReason::BlockedGoalBackoff);
  EXPECT_TRUE(f.host.draws_requested.empty());  // no RNG draw under the schedule rule
  EXPECT_EQ(r.time_cost_s, 0.3);
  EXPECT_EQ(f.shell->counters().blocked_task_quarantines, 1);
  EXPECT_EQ(f.shell->counters().blocked_task_quarantine_time_s, 5.0);
  EXPECT_EQ(f.shell->counters().maximum_quarantine_level, 1);
  ASSERT_EQ(f.shell->state().temp_invalid_until.size(), 1u);
  EXPECT_DOUBLE_EQ(f.shell->state().temp_invalid_until[0].second, t + 5.0);
  // the quarantine expires at its time
  f.shell->step(t + 5.0);
  EXPECT_FALSE(f.shell->state().is_quarantined({3, 0}));
}

TEST(Shell, PeerStateOnATargetCompletesItLocallyAndCancelsTheGoal) {
  ShellFixture f;
  f.make({{3, 0}, {0, 5}});
  EXPECT_EQ(f.shell->step(0.1).reason, StepReason::IntentSync);  // heading for (3,0)
  EXPECT_EQ(f.shell->state().current_goal, (Cell{3, 0}));
  f.shell->deliver(msg_from(1, StateMsg{{3, 0}}));
  EXPECT_FALSE(f.shell->state().is_active({3, 0}));
  EXPECT_FALSE(f.shell->state().current_goal);
  // the pending move was cancelled: the next wake plans again, toward the other target
  auto r = f.shell->step(0.2);
  EXPECT_NE(r.reason, StepReason::Moved);
  EXPECT_EQ(f.shell->state().current_goal, (Cell{0, 5}));
  EXPECT_EQ(f.shell->state().peer_positions[1], (Cell{3, 0}));
}

TEST(Shell, PeerStateOnAnUnrelatedTargetAlsoClearsTheGoal) {
  ShellFixture f;
  f.make({{3, 0}, {9, 9}});
  f.shell->step(0.1);
  ASSERT_EQ(f.shell->state().current_goal, (Cell{3, 0}));
  f.shell->deliver(msg_from(1, StateMsg{{9, 9}}));
  EXPECT_FALSE(f.shell->state().current_goal);  // model.md §5.8 step 3
  f.shell->step(0.2);
  EXPECT_EQ(f.shell->state().current_goal, (Cell{3, 0}));
}

TEST(Shell, OwnVisitCompletesTheTarget) {
  ShellFixture f;
  f.make({{1, 0}, {5, 5}});
  f.shell->step(0.1);
  auto r = f.shell->step(0.2);
  EXPECT_EQ(r.reason, StepReason::TargetVisited);
  EXPECT_FALSE(f.shell->state().is_active({1, 0}));
  EXPECT_FALSE(f.shell->state().current_goal);
}

TEST(Shell, NoGoalWhenNothingIsLeft) {
  ShellFixture f;
  f.make({{1, 0}});
  f.shell->deliver(msg_from(1, StateMsg{{1, 0}}));
  EXPECT_EQ(f.shell->step(0.1).reason, StepReason::NoGoal);
}

TEST(Shell, AllocationMessageAboutAnInactiveCellIsFiltered) {
  ShellFixture f;
  f.make({{1, 0}, {5, 5}});
  AcbbaEntry e;
  e.sender = 1;
  e.cell = {9, 9};  // not a task
  f.shell->deliver(msg_from(1, e));
  EXPECT_EQ(f.shell->counters().messages_ignored, 1);
  HipcEntry h;
  h.sender = 1;
  h.cell = {9, 9};
  h.removed = true;  // releases bypass the filter
  f.shell->deliver(msg_from(1, h));
  EXPECT_EQ(f.shell->counters().messages_ignored, 1);
}

TEST(Shell, FirstPlanAfterAMoveUsesTheSnapshotTakenAtTheMove) {
  ShellFixture f;
  f.make({{4, 0}});
  f.shell->step(0.1);
  f.shell->step(0.2);  // moved to (1,0); snapshot captured with no peers known
  // a peer state arrives after the move: the live map knows it, the snapshot does not
  f.shell->deliver(msg_from(1, StateMsg{{2, 0}}));
  EXPECT_EQ(f.shell->state().peer_positions[1], (Cell{2, 0}));
  // the next plan uses the snapshot: (2,0) is not an obstacle, so the robot goes straight
  f.shell->step(1.8);
  auto in = f.host.last_intent();
  ASSERT_TRUE(in && in->intent);
  EXPECT_EQ(*in->intent, (Cell{2, 0}));
}
