// The real-time world's rules (RealtimeReferee): report order, move checks, collisions, counters, the end.
#include <gtest/gtest.h>

#include "mrtb/sim/realtime_referee.hpp"

using namespace mrtb;

namespace {
TrialSpec spec_for(std::vector<Cell> starts, std::vector<Cell> targets) {
  TrialSpec s;
  s.grid_side = 19;
  s.robots = int(starts.size());
  s.starts = std::move(starts);
  s.scenario.trial_id = 0;
  s.scenario.targets = std::move(targets);
  s.allocator.name = "nearest";
  return s;  // scheduler defaults: moves >= 1.5 s apart, longest interval 1.7 s
}
RtAction mv(Cell to, double t) {
  RtAction a;
  a.kind = RtAction::Kind::Move;
  a.to = to;
  a.t = t;
  return a;
}
RtStep step(int r, double t, std::vector<RtAction> acts = {}, double next = -1) {
  return RtStep{r, t, next < 0 ? t + 0.3 : next, std::move(acts)};
}
struct Recorder : EventSink {
  std::vector<CollisionEvent> collisions;
  std::vector<MoveEvent> moves;
  void step(const StepEvent&) override {}
  void publish(const PublishEvent&) override {}
  void fate(const FateEvent&) override {}
  void move(const MoveEvent& e) override { moves.push_back(e); }
  void collision(const CollisionEvent& e) override { collisions.push_back(e); }
  void end(const EndEvent&) override {}
};
// The referee with a far-off wall clock (no report is "from the future").
constexpr double kNow = 1e9;
}  // namespace

TEST(RealtimeReferee, NextRobotIsTheEarliestQueuedOrPromisedReport) {
  auto spec = spec_for({{0, 0}, {0, 2}, {0, 4}}, {{9, 9}});
  TrialEngine e(spec);
  RealtimeReferee ref(e, nullptr);
  ref.apply(step(0, 0.0, {}, 0.5), kNow, false);
  ref.apply(step(1, 0.0, {}, 0.2), kNow, false);
  ref.apply(step(2, 0.0, {}, 0.9), kNow, false);
  EXPECT_EQ(ref.next_robot({std::nullopt, std::nullopt, std::nullopt}), 1);  // promises 0.5 / 0.2 / 0.9
  EXPECT_EQ(ref.next_robot({std::nullopt, std::nullopt, 0.1}), 2);           // a queued report at 0.1
  EXPECT_EQ(ref.next_robot({0.2, std::nullopt, std::nullopt}), 0);           // tie at 0.2: the lower id
}

TEST(RealtimeReferee, EnteringAHeldCellIsACollision) {
  auto spec = spec_for({{5, 5}, {6, 5}}, {{9, 9}});
  TrialEngine e(spec);
  Recorder rec;
  RealtimeReferee ref(e, &rec);
  ref.apply(step(0, 2.0, {mv({6, 5}, 2.0)}), kNow);
  ASSERT_EQ(ref.collisions().size(), 1u);
  const CollisionEvent& c = ref.collisions()[0];
  EXPECT_EQ(c.a, 0);
  EXPECT_EQ(c.b, 1);
  EXPECT_EQ(c.cell, (Cell{6, 5}));
  EXPECT_FALSE(c.swap);
  EXPECT_DOUBLE_EQ(c.t, 2.0);
  ASSERT_EQ(rec.collisions.size(), 1u);  // the sink got it
  EXPECT_EQ(e.truth().position(0), (Cell{6, 5}));  // the move is applied all the same
}

TEST(RealtimeReferee, AHeadOnSwapIsTheEntryThenTheCrossing) {
  auto spec = spec_for({{5, 5}, {6, 5}}, {{9, 9}});
  TrialEngine e(spec);
  RealtimeReferee ref(e, nullptr);
  ref.apply(step(0, 2.0, {mv({6, 5}, 2.0)}), kNow);  // robot 0 enters robot 1's cell
  ref.apply(step(1, 2.1, {mv({5, 5}, 2.1)}), kNow);  // robot 1 crosses it into robot 0's old cell
  ASSERT_EQ(ref.collisions().size(), 2u);
  EXPECT_FALSE(ref.collisions()[0].swap);
  const CollisionEvent& c = ref.collisions()[1];
  EXPECT_TRUE(c.swap);
  EXPECT_EQ(c.a, 1);
  EXPECT_EQ(c.b, 0);
  EXPECT_EQ(c.cell, (Cell{5, 5}));
}

TEST(RealtimeReferee, FollowingIntoAFreedCellIsNoCollision) {
  auto spec = spec_for({{5, 5}, {6, 5}}, {{9, 9}});
  TrialEngine e(spec);
  RealtimeReferee ref(e, nullptr);
  ref.apply(step(1, 2.0, {mv({7, 5}, 2.0)}), kNow);  // robot 1 moves on east
  ref.apply(step(0, 2.1, {mv({6, 5}, 2.1)}), kNow);  // robot 0 follows into the cell it left
  ref.apply(step(1, 3.6, {mv({7, 6}, 3.6)}), kNow);
  ref.apply(step(0, 3.7, {mv({7, 5}, 3.7)}), kNow);
  EXPECT_TRUE(ref.collisions().empty());
}

TEST(RealtimeReferee, ACrossingCountsOnlyWithinTheLongestInterval) {
  auto spec = spec_for({{5, 5}, {6, 5}}, {{9, 9}});
  TrialEngine e(spec);
  RealtimeReferee ref(e, nullptr);
  ref.apply(step(0, 2.0, {mv({6, 5}, 2.0)}), kNow);  // entry: a collision
  ref.apply(step(1, 4.0, {mv({5, 5}, 4.0)}), kNow);  // 2 s later (> 1.7 s): robot 0 came long ago
  ASSERT_EQ(ref.collisions().size(), 1u);
  EXPECT_FALSE(ref.collisions()[0].swap);
}

TEST(RealtimeReferee, BrokenRulesFailTheTrialWithTheReason) {
  auto spec = spec_for({{5, 5}, {0, 18}}, {{9, 9}});
  spec.channel.protected_categories = {"collision_intent"};
  auto fails = [&](std::vector<RtStep> steps, double now, const std::string& why) {
    TrialEngine e(spec);
    RealtimeReferee ref(e, nullptr);
    try {
      for (auto& s : steps) ref.apply(s, now);
      ADD_FAILURE() << "no violation, expected: " << why;
    } catch (const RealtimeViolation& v) {
      EXPECT_NE(std::string(v.what()).find(why), std::string::npos) << v.what();
    }
  };
  fails({step(0, 2.0, {mv({7, 5}, 2.0)})}, kNow, "is not to an adjacent cell");
  fails({step(0, 2.0, {mv({5, 6}, 2.0)}), step(0, 3.0, {mv({5, 7}, 3.0)})}, kNow, "simulated s apart");
  fails({step(0, 2.0, {mv({5, 6}, 2.5)})}, kNow, "move time differs");
  fails({step(0, 2.0, {}, 3.0), step(0, 2.5)}, kNow, "before its announced next step");
  fails({step(0, 2.0, {}, 2.0)}, kNow, "next step time not after");
  fails({step(0, 2.0)}, 1.0, "from the future");
  RtAction pub;
  pub.kind = RtAction::Kind::Publish;
  pub.seq = 2;  // the first publish must be seq 1
  pub.bytes = 8;
  fails({step(0, 2.0, {pub})}, kNow, "publish seq 2, expected 1");
  RtAction drop;
  drop.kind = RtAction::Kind::Fate;
  drop.sender = 1;
  drop.seq = 1;
  drop.category = Category::CollisionIntent;
  drop.delivered = false;
  fails({step(0, 2.0, {drop})}, kNow, "dropped sample of protected category collision_intent");
  RtAction edge = mv({-1, 5}, 2.0);
  TrialSpec corner = spec_for({{0, 5}, {0, 18}}, {{9, 9}});
  TrialEngine e(corner);
  RealtimeReferee ref(e, nullptr);
  EXPECT_THROW(ref.apply(step(0, 2.0, {edge}), kNow), RealtimeViolation);
}

TEST(RealtimeReferee, CountsPublishesAndFatesPerLink) {
  auto spec = spec_for({{0, 0}, {0, 2}, {0, 4}}, {{9, 9}});
  TrialEngine e(spec);
  RealtimeReferee ref(e, nullptr);
  RtAction pub;
  pub.kind = RtAction::Kind::Publish;
  pub.seq = 1;
  pub.category = Category::State;
  pub.bytes = 16;
  ref.apply(step(0, 0.1, {pub}), kNow);
  RtAction got;
  got.kind = RtAction::Kind::Fate;
  got.sender = 0;
  got.seq = 1;
  got.delivered = true;
  RtAction lost = got;
  lost.delivered = false;
  ref.apply(step(1, 0.2, {got}), kNow);
  ref.apply(step(2, 0.2, {lost}), kNow);
  const BusCounters& b = ref.bus();
  EXPECT_EQ(b.sent_total, 1);
  EXPECT_EQ(b.link_sent[0 * 3 + 1], 1);
  EXPECT_EQ(b.link_sent[0 * 3 + 2], 1);
  EXPECT_EQ(b.link_delivered[0 * 3 + 1], 1);
  EXPECT_EQ(b.link_dropped[0 * 3 + 2], 1);
  EXPECT_EQ(b.delivered_total, 1);
  EXPECT_EQ(b.dropped_total, 1);
  EXPECT_EQ(ref.events(), 3);
}

TEST(RealtimeReferee, EndsWhenEveryTargetIsVisitedOrAtTheCaps) {
  {
    auto spec = spec_for({{5, 5}, {0, 18}}, {{6, 6}});
    TrialEngine e(spec);
    Recorder rec;
    RealtimeReferee ref(e, &rec);
    ref.apply(step(0, 2.0, {mv({5, 6}, 2.0)}), kNow);
    EXPECT_FALSE(ref.ended());
    ref.apply(step(0, 3.6, {mv({6, 6}, 3.6)}), kNow);
    ASSERT_TRUE(ref.ended());
    EXPECT_EQ(ref.ended()->first, TrialStatus::Completed);
    ASSERT_EQ(rec.moves.size(), 2u);
    EXPECT_TRUE(rec.moves[1].first_visit);
    EXPECT_DOUBLE_EQ(ref.clock(), 3.6);
    EXPECT_THROW(ref.apply(step(1, 4.0), kNow), RealtimeViolation);  // nothing after the end
  }
  {
    auto spec = spec_for({{5, 5}, {0, 18}}, {{9, 9}});
    spec.caps.max_events = 3;
    TrialEngine e(spec);
    RealtimeReferee ref(e, nullptr);
    for (int i = 0; i < 3; ++i) ref.apply(step(i % 2, 0.1 * (i + 1), {}, 0.1 * (i + 1) + 0.15), kNow);
    ASSERT_TRUE(ref.ended());
    EXPECT_EQ(ref.ended()->first, TrialStatus::EventCap);
  }
  {
    auto spec = spec_for({{5, 5}, {0, 18}}, {{9, 9}});
    spec.caps.max_stagnant_events = 10;  // 10 x 1.6 s / 2 robots = 8 simulated s without progress
    TrialEngine e(spec);
    RealtimeReferee ref(e, nullptr);
    ref.apply(step(0, 1.0), kNow);
    ref.apply(step(0, 7.9, {}, 8.0), kNow);
    EXPECT_FALSE(ref.ended());
    ref.apply(step(0, 8.1), kNow);  // 8.1 s after the last change (the trial's start)
    ASSERT_TRUE(ref.ended());
    EXPECT_EQ(ref.ended()->first, TrialStatus::Stagnation);
  }
}
