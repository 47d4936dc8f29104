// Unit tests of the PI allocator's decision rules (model.md §10, 6, 12), for messages and reactions:
// repair, outbound, receive, the lost goal, the collision trigger and stall recovery (the path build is in
// test_pi_build.cpp). Every test builds a RobotState by hand and calls the allocator's hooks directly.
#include <gtest/gtest.h>

#include <limits>

#include "mrtb/robot/allocator.hpp"
#include "mrtb/robot/pi.hpp"
#include "pi_test_util.hpp"

namespace mrtb {
namespace {

using namespace test;

// ------------------------------------------------------------------ 8.4 repair

TEST(PiRepair, CompletingFirstCellKeepsTheRestOfThePath) {
  auto s = make_state(0, {0, 0}, {{2, 0}, {4, 0}, {9, 9}});
  PiAllocator a(cfg_b(2));
  ASSERT_EQ(a.choose_goal(s), (Cell{2, 0}));
  ASSERT_EQ(a.path(), (Path{{2, 0}, {4, 0}}));
  const double t40 = a.time(s, {4, 0});
  // the robot reaches (2,0): searched, completed
  s.pos = {2, 0};
  s.searched.insert({2, 0});
  s.active.erase({2, 0});
  s.current_goal.reset();
  auto g = a.choose_goal(s);
  EXPECT_EQ(g, (Cell{4, 0}));
  ASSERT_EQ(a.path().size(), 2u);
  EXPECT_EQ(a.path()[0], (Cell{4, 0}));
  EXPECT_EQ(a.path()[1], (Cell{9, 9}));
  EXPECT_EQ(a.owner(s, {2, 0}), std::nullopt);
  // (4,0) is re-scored from the new position: 2/6 alone (unchanged), then 0 once (9,9) follows it
  EXPECT_NEAR(a.sig(s, {4, 0}), 0.0, 1e-12);
  EXPECT_NE(a.time(s, {4, 0}), t40);
}

TEST(PiRepair, LosingAMiddleCellRemovesOnlyThatCell) {
  auto s = make_state(1, {0, 0}, {{0, 3}, {3, 3}, {6, 3}});
  PiAllocator a(cfg_b(3));
  a.choose_goal(s);
  ASSERT_EQ(a.path(), (Path{{0, 3}, {3, 3}, {6, 3}}));
  s.current_goal = Cell{0, 3};
  a.receive(s, 0, entry(0, {3, 3}, 0.0, 1.0, {{3, 3}}));  // lower id, sig 0 <= mine (0) tie
  EXPECT_EQ(a.owner(s, {3, 3}), 0);
  EXPECT_EQ(a.path(), (Path{{0, 3}, {6, 3}}));
  EXPECT_EQ(a.owner(s, {0, 3}), 1);
  EXPECT_EQ(a.owner(s, {6, 3}), 1);
  EXPECT_EQ(s.current_goal, (Cell{0, 3}));
}

TEST(PiRepair, InvalidatedCellIsClearedAtChooseGoal) {
  auto s = make_state(0, {0, 0}, {{1, 0}, {5, 0}});
  PiAllocator a(cfg_b(2));
  a.choose_goal(s);
  std::vector<Payload> out;
  a.outbound(s, out);
  ASSERT_FALSE(a.pending_snapshot());
  s.temp_invalid_until.push_back({{5, 0}, 99.0});
  a.choose_goal(s);
  EXPECT_EQ(a.path(), (Path{{1, 0}}));
  EXPECT_EQ(a.owner(s, {5, 0}), std::nullopt);
  EXPECT_TRUE(a.pending_snapshot());
}

TEST(PiRepair, InvalidPeerEntriesAreClearedAtChooseGoal) {
  auto s = make_state(0, {0, 0}, {{1, 0}, {5, 0}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {5, 0}, 2, 0.1, 3.0);
  s.active.erase({5, 0});
  a.choose_goal(s);
  EXPECT_EQ(a.owner(s, {5, 0}), std::nullopt);
  EXPECT_EQ(a.sig(s, {5, 0}), kInf);
}

// ------------------------------------------------------------------ 8.6 outbound

TEST(PiOutbound, SendsOneEntryPerPathCellWithPathList) {
  auto s = make_state(2, {0, 0}, {{3, 0}, {6, 0}});
  PiAllocator a(cfg_b(2));
  a.choose_goal(s);
  std::vector<Payload> out;
  a.outbound(s, out);
  ASSERT_EQ(out.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const auto& e = std::get<PiEntry>(out[i]);
    EXPECT_EQ(e.sender, 2);
    EXPECT_EQ(e.owner, 2);
    EXPECT_EQ(e.order, int(i));
    EXPECT_EQ(e.cell, a.path()[i]);
    EXPECT_EQ(e.significance, a.sig(s, e.cell));
    EXPECT_EQ(e.timestamp, a.time(s, e.cell));
    EXPECT_TRUE(e.has_path);
    EXPECT_EQ(e.path_cells, a.path());
  }
  EXPECT_FALSE(a.pending_snapshot());
}

TEST(PiOutbound, NothingWithoutPendingSnapshot) {
  auto s = make_state(2, {0, 0}, {{3, 0}});
  PiAllocator a(cfg_b(2));
  a.choose_goal(s);
  std::vector<Payload> out;
  a.outbound(s, out);
  out.clear();
  a.outbound(s, out);  // after a move: not pending
  EXPECT_TRUE(out.empty());
}

TEST(PiOutbound, EqualSignatureSuppressesAndClearsPending) {
  auto s = make_state(2, {0, 0}, {{3, 0}, {9, 9}});
  PiAllocator a(cfg_b(1));
  a.choose_goal(s);
  std::vector<Payload> out;
  a.outbound(s, out);
  ASSERT_EQ(out.size(), 1u);
  // A stale own entry outside the path sets pending again without changing the path signature.
  a.set_entry(s, {9, 9}, 2, 1.0, 50.0);
  a.choose_goal(s);
  EXPECT_TRUE(a.pending_snapshot());
  out.clear();
  a.outbound(s, out);
  EXPECT_TRUE(out.empty());
  EXPECT_FALSE(a.pending_snapshot());
}

TEST(PiOutbound, EmptyPathSendsClearPathWithIncrementedCounter) {
  auto s = make_state(2, {0, 0}, {});
  PiAllocator a(cfg_b(3));
  EXPECT_EQ(a.choose_goal(s), std::nullopt);
  // nothing changed: not pending, nothing sent
  std::vector<Payload> out;
  a.outbound(s, out);
  EXPECT_TRUE(out.empty());

  auto s2 = make_state(2, {0, 0}, {{4, 4}});
  PiAllocator b(cfg_b(3));
  b.choose_goal(s2);
  b.outbound(s2, out);
  ASSERT_EQ(out.size(), 1u);
  const long before = b.time_counter();
  s2.active.erase({4, 4});
  b.choose_goal(s2);  // path becomes empty -> pending
  out.clear();
  b.outbound(s2, out);
  ASSERT_EQ(out.size(), 1u);
  const auto& cp = std::get<PiClearPath>(out[0]);
  EXPECT_EQ(cp.sender, 2);
  EXPECT_EQ(cp.timestamp, double(before + 1));
  EXPECT_EQ(b.time_counter(), before + 1);
  // a second empty-path round with pending set is suppressed by the (empty) signature
  b.set_entry(s2, {1, 1}, 2, 0.0, 1.0);  // stale own entry (also invalid) -> pending again
  b.choose_goal(s2);
  out.clear();
  b.outbound(s2, out);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(b.time_counter(), before + 1);
}

TEST(PiOutbound, FirstEmptyPathAnnouncementIsSentAfterAReleaseOfNothing) {
  // The very first signature comparison is against "none": an empty path with pending set sends
  // one clear-path even though nothing was ever announced.
  auto s = make_state(1, {0, 0}, {{4, 4}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {4, 4}, 0, 0.0, 1.0);  // peer 0 owns it with sig 0: cannot include
  a.set_entry(s, {8, 8}, 1, 0.0, 1.0);  // stale invalid own entry -> pending
  EXPECT_EQ(a.choose_goal(s), std::nullopt);
  std::vector<Payload> out;
  a.outbound(s, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(std::holds_alternative<PiClearPath>(out[0]));
  EXPECT_EQ(std::get<PiClearPath>(out[0]).timestamp, 1.0);
}

TEST(PiOutbound, CounterIncrementsAcrossInsertionsAndClearPaths) {
  auto s = make_state(0, {0, 0}, {{4, 4}});
  PiAllocator a(cfg_b(1));
  a.choose_goal(s);
  EXPECT_EQ(a.time_counter(), 1);
  std::vector<Payload> out;
  a.outbound(s, out);
  s.active.erase({4, 4});
  a.choose_goal(s);
  a.outbound(s, out);
  EXPECT_EQ(a.time_counter(), 2);
  s.active.insert({5, 5});
  a.choose_goal(s);
  EXPECT_EQ(a.time(s, {5, 5}), 3.0);
}

// ------------------------------------------------------------------ 8.7 receive

TEST(PiReceive, ClearPathClearsAllOfTheSendersEntries) {
  auto s = make_state(0, {0, 0}, {{1, 1}, {2, 2}, {3, 3}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {1, 1}, 2, 0.5, 1.0);
  a.set_entry(s, {2, 2}, 2, 0.5, 2.0);
  a.set_entry(s, {3, 3}, 3, 0.5, 2.0);
  a.receive(s, 2, clear_path(2));
  EXPECT_EQ(a.owner(s, {1, 1}), std::nullopt);
  EXPECT_EQ(a.owner(s, {2, 2}), std::nullopt);
  EXPECT_EQ(a.time(s, {2, 2}), kNoTime);
  EXPECT_EQ(a.owner(s, {3, 3}), 3);
}

TEST(PiReceive, OwnMessagesAreIgnored) {
  auto s = make_state(2, {0, 0}, {{1, 1}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {1, 1}, 2, 0.5, 1.0);
  a.receive(s, 2, clear_path(2));
  EXPECT_EQ(a.owner(s, {1, 1}), 2);
  a.receive(s, 2, entry(2, {1, 1}, 0.0, 9.0, {}));
  EXPECT_EQ(a.time(s, {1, 1}), 1.0);
}

TEST(PiReceive, SendersEntriesNotInPathCellsAreCleared) {
  auto s = make_state(0, {0, 0}, {{1, 1}, {2, 2}, {3, 3}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {1, 1}, 2, 0.5, 1.0);
  a.set_entry(s, {2, 2}, 2, 0.5, 2.0);
  a.set_entry(s, {3, 3}, 1, 0.5, 2.0);
  a.receive(s, 2, entry(2, {2, 2}, 0.25, 5.0, {{2, 2}}));
  EXPECT_EQ(a.owner(s, {1, 1}), std::nullopt);  // not in path_cells
  EXPECT_EQ(a.owner(s, {2, 2}), 2);
  EXPECT_EQ(a.sig(s, {2, 2}), 0.25);
  EXPECT_EQ(a.owner(s, {3, 3}), 1);  // another robot's entry untouched
}

TEST(PiReceive, EntryWithoutPathListClearsNothingElse) {
  auto s = make_state(0, {0, 0}, {{1, 1}, {2, 2}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {1, 1}, 2, 0.5, 1.0);
  auto e = entry(2, {2, 2}, 0.25, 5.0, {});
  e.has_path = false;
  a.receive(s, 2, e);
  EXPECT_EQ(a.owner(s, {1, 1}), 2);
  EXPECT_EQ(a.owner(s, {2, 2}), 2);
}

TEST(PiReceive, SameOwnerAcceptsNewerOrEqualTimeOnly) {
  auto s = make_state(0, {0, 0}, {{2, 2}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {2, 2}, 2, 0.5, 5.0);
  a.receive(s, 2, entry(2, {2, 2}, 0.9, 4.0, {{2, 2}}));  // older: rejected even if different sig
  EXPECT_EQ(a.sig(s, {2, 2}), 0.5);
  a.receive(s, 2, entry(2, {2, 2}, 0.9, 5.0, {{2, 2}}));  // equal time: accepted (higher sig too)
  EXPECT_EQ(a.sig(s, {2, 2}), 0.9);
  a.receive(s, 2, entry(2, {2, 2}, 1.5, 7.0, {{2, 2}}));
  EXPECT_EQ(a.sig(s, {2, 2}), 1.5);
  EXPECT_EQ(a.time(s, {2, 2}), 7.0);
}

TEST(PiReceive, UnownedLocalAcceptsAnything) {
  auto s = make_state(0, {0, 0}, {{2, 2}});
  PiAllocator a(cfg_b(1));
  a.receive(s, 3, entry(3, {2, 2}, 4.0, -3.0, {{2, 2}}));
  EXPECT_EQ(a.owner(s, {2, 2}), 3);
  EXPECT_EQ(a.sig(s, {2, 2}), 4.0);
  EXPECT_EQ(a.time(s, {2, 2}), -3.0);
}

TEST(PiReceive, DifferentOwnerNeedsLowerSignificanceOrTieWithLowerId) {
  auto s = make_state(0, {0, 0}, {{2, 2}});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {2, 2}, 2, 0.5, 5.0);
  a.receive(s, 3, entry(3, {2, 2}, 0.6, 99.0, {{2, 2}}));  // higher sig: rejected
  EXPECT_EQ(a.owner(s, {2, 2}), 2);
  a.receive(s, 3, entry(3, {2, 2}, 0.5, 99.0, {{2, 2}}));  // tie, id 3 > 2: rejected
  EXPECT_EQ(a.owner(s, {2, 2}), 2);
  a.receive(s, 1, entry(1, {2, 2}, 0.5 + 1e-10, 1.0, {{2, 2}}));  // tie within EPS, id 1 < 2
  EXPECT_EQ(a.owner(s, {2, 2}), 1);
  a.receive(s, 3, entry(3, {2, 2}, 0.1, 1.0, {{2, 2}}));  // strictly lower sig: accepted
  EXPECT_EQ(a.owner(s, {2, 2}), 3);
  EXPECT_EQ(a.sig(s, {2, 2}), 0.1);
}

TEST(PiReceive, NonFiniteSignificanceBecomesInfinite) {
  auto s = make_state(0, {0, 0}, {{2, 2}});
  PiAllocator a(cfg_b(1));
  a.receive(s, 3, entry(3, {2, 2}, std::numeric_limits<double>::quiet_NaN(), 1.0, {{2, 2}}));
  EXPECT_EQ(a.sig(s, {2, 2}), kInf);
  a.receive(s, 3, entry(3, {2, 2}, -4.0, 2.0, {{2, 2}}));  // clamped to 0
  EXPECT_EQ(a.sig(s, {2, 2}), 0.0);
}

TEST(PiReceive, InvalidCellClearsOnlyAMatchingOwner) {
  auto s = make_state(0, {0, 0}, {{2, 2}, {4, 4}});
  s.temp_invalid_until.push_back({{2, 2}, 50.0});
  s.temp_invalid_until.push_back({{4, 4}, 50.0});
  PiAllocator a(cfg_b(1));
  a.set_entry(s, {2, 2}, 3, 0.5, 5.0);
  a.set_entry(s, {4, 4}, 1, 0.5, 5.0);
  auto e = entry(3, {2, 2}, 0.1, 6.0, {{2, 2}, {4, 4}});
  a.receive(s, 3, e);
  EXPECT_EQ(a.owner(s, {2, 2}), std::nullopt);  // same owner -> cleared, not updated
  auto e2 = entry(3, {4, 4}, 0.1, 6.0, {{2, 2}, {4, 4}});
  a.receive(s, 3, e2);
  EXPECT_EQ(a.owner(s, {4, 4}), 1);  // different owner -> untouched
}

TEST(PiReceive, LosingMyCellRemovesItFromMyPath) {
  auto s = make_state(1, {0, 0}, {{0, 3}});
  PiAllocator a(cfg_b(1));
  ASSERT_EQ(a.choose_goal(s), (Cell{0, 3}));
  s.current_goal = Cell{0, 3};
  a.receive(s, 2, entry(2, {0, 3}, 0.1, 1.0, {{0, 3}}));
  EXPECT_TRUE(a.path().empty());
  EXPECT_EQ(a.owner(s, {0, 3}), 2);
  EXPECT_EQ(s.current_goal, std::nullopt);  // path empty -> goal synced to none
  EXPECT_TRUE(a.pending_snapshot());
}

TEST(PiReceive, NeverRepliesFromReceive) {
  auto s = make_state(1, {0, 0}, {{0, 3}, {5, 5}});
  PiAllocator a(cfg_b(2));
  a.choose_goal(s);
  std::vector<Payload> out;
  a.outbound(s, out);
  out.clear();
  a.receive(s, 2, entry(2, {5, 5}, 0.0, 1.0, {{5, 5}}));
  // receive itself produces nothing; the loss is announced at the next outbound
  EXPECT_TRUE(a.pending_snapshot());
  a.outbound(s, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(std::get<PiEntry>(out[0]).cell, (Cell{0, 3}));
}

// ------------------------------------------------------------------ 8.8 lost goal

TEST(PiLostGoal, GoalKeptWhileOtherPathCellsRemain) {
  auto s = make_state(1, {0, 0}, {{2, 0}, {4, 0}});
  PiAllocator a(cfg_b(2));
  ASSERT_EQ(a.choose_goal(s), (Cell{2, 0}));
  s.current_goal = Cell{2, 0};
  a.receive(s, 0, entry(0, {2, 0}, 0.0, 1.0, {{2, 0}}));  // lower id steals the 0-sig cell
  EXPECT_EQ(a.path(), (Path{{4, 0}}));
  EXPECT_EQ(s.current_goal, (Cell{2, 0}));  // still driving to the lost cell
  a.receive(s, 0, entry(0, {4, 0}, 0.0, 2.0, {{2, 0}, {4, 0}}));
  EXPECT_TRUE(a.path().empty());
  EXPECT_EQ(s.current_goal, std::nullopt);
}

TEST(PiLostGoal, ClearPathFromPeerSyncsGoalOnlyWhenPathEmpty) {
  auto s = make_state(1, {0, 0}, {{2, 0}});
  PiAllocator a(cfg_b(1));
  s.current_goal = Cell{2, 0};  // goal without a path (e.g. after a stall reset)
  a.receive(s, 3, clear_path(3));
  EXPECT_EQ(s.current_goal, std::nullopt);
  PiAllocator b(cfg_b(1));
  ASSERT_EQ(b.choose_goal(s), (Cell{2, 0}));
  s.current_goal = Cell{2, 0};
  b.receive(s, 3, clear_path(3));
  EXPECT_EQ(s.current_goal, (Cell{2, 0}));
}

// ------------------------------------------------------------------ collision trigger (model.md §8)

TEST(PiCollision, RisingEdgeReleasesWholePathAndRebuilds) {
  auto s = make_state(0, {0, 0}, {{2, 0}, {4, 0}});
  PiAllocator a(cfg_b(2));
  a.choose_goal(s);
  const double t20 = a.time(s, {2, 0}), t40 = a.time(s, {4, 0});
  const long ctr = a.time_counter();
  s.collision_avoidance_active = true;
  a.choose_goal(s);
  // same path rebuilt, but every entry was released first -> fresh timestamps
  EXPECT_EQ(a.path(), (Path{{2, 0}, {4, 0}}));
  EXPECT_GT(a.time(s, {2, 0}), double(ctr));
  EXPECT_GT(a.time(s, {4, 0}), double(ctr));
  EXPECT_NE(a.time(s, {2, 0}), t20);
  EXPECT_NE(a.time(s, {4, 0}), t40);
  EXPECT_TRUE(a.pending_snapshot());
}

TEST(PiCollision, FlagStillSetAtNextCallDoesNotReleaseAgain) {
  auto s = make_state(0, {0, 0}, {{2, 0}, {4, 0}});
  PiAllocator a(cfg_b(2));
  s.collision_avoidance_active = true;
  a.choose_goal(s);  // rising edge on an empty path: nothing to release
  const long ctr = a.time_counter();
  a.choose_goal(s);  // still active: no edge
  EXPECT_EQ(a.time_counter(), ctr);
  s.collision_avoidance_active = false;
  a.choose_goal(s);
  EXPECT_EQ(a.time_counter(), ctr);
  s.collision_avoidance_active = true;
  a.choose_goal(s);  // new rising edge
  EXPECT_GT(a.time_counter(), ctr);
}

TEST(PiCollision, NoFlagKeepsPathAndTimes) {
  auto s = make_state(0, {0, 0}, {{2, 0}, {4, 0}});
  PiAllocator a(cfg_b(2));
  a.choose_goal(s);
  const long ctr = a.time_counter();
  a.choose_goal(s);
  EXPECT_EQ(a.time_counter(), ctr);
}

// ------------------------------------------------------------------ stall recovery

TEST(PiStall, RecoverResetsEverything) {
  auto s = make_state(0, {0, 0}, {{2, 0}, {4, 0}});
  PiAllocator a(cfg_b(2));
  a.set_entry(s, {4, 0}, 3, 0.0, 9.0);
  a.choose_goal(s);
  std::vector<Payload> out;
  a.outbound(s, out);
  ASSERT_GT(a.time_counter(), 0);
  EXPECT_TRUE(a.recover_stalled(s));
  EXPECT_TRUE(a.path().empty());
  EXPECT_EQ(a.time_counter(), 0);
  EXPECT_FALSE(a.pending_snapshot());
  EXPECT_EQ(a.owner(s, {2, 0}), std::nullopt);
  EXPECT_EQ(a.owner(s, {4, 0}), std::nullopt);  // peer entries too
  // after the reset the path is rebuilt with timestamps from 1, and the last-sent signature is gone
  a.choose_goal(s);
  EXPECT_EQ(a.path(), (Path{{2, 0}, {4, 0}}));
  EXPECT_EQ(a.time(s, {2, 0}), 2.0);
  out.clear();
  a.outbound(s, out);
  EXPECT_EQ(out.size(), 2u);
}

TEST(PiStall, ResetForgetsLastSentSignatureSoEmptyPathIsAnnouncedAgain) {
  auto s = make_state(0, {0, 0}, {{2, 0}});
  PiAllocator a(cfg_b(1));
  a.choose_goal(s);
  std::vector<Payload> out;
  a.outbound(s, out);
  s.active.erase({2, 0});
  a.choose_goal(s);
  a.outbound(s, out);  // clear path sent, last signature = ()
  ASSERT_EQ(out.size(), 2u);
  a.recover_stalled(s);
  a.set_entry(s, {7, 7}, 0, 0.0, 1.0);  // stale invalid own entry -> pending after choose_goal
  a.choose_goal(s);
  out.clear();
  a.outbound(s, out);
  ASSERT_EQ(out.size(), 1u);  // the signature was forgotten: () != none
  EXPECT_EQ(std::get<PiClearPath>(out[0]).timestamp, 1.0);
}

}  // namespace
}  // namespace mrtb
