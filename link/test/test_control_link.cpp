// The control link's policy (control_link.hpp) with a fake transport: each stream message once and in
// order whatever the paths lose, reorder or duplicate; copies from the kCopiesAfter-th message only
// its copy brought; re-sends as written; the retry rounds' growing intervals and their pace.
#include <gtest/gtest.h>

#include <deque>
#include <random>
#include <string>
#include <vector>

#include "mrtb/link/control_link.hpp"

using namespace mrtb::dds;

namespace {

struct Msg {
  uint64_t seq = 0;
  std::string body;
};

// The two paths of one stream: what was written on each, in order; the test decides what arrives.
struct FakeTransport {
  std::vector<Msg> reliable, copies;
  void write(const Msg& m) { reliable.push_back(m); }
  void write_copy(const Msg& m) { copies.push_back(m); }
};

Msg& send(StreamSender<Msg>& s, FakeTransport& t, const std::string& body, bool copies) {
  s.last() = Msg{s.next_seq(), body};
  s.write(t, copies);
  return s.last();
}

struct Sink {
  std::vector<std::string> got;
  bool push(StreamReceiver<std::string>& r, const Msg& m, bool via_copy) {
    return r.push(m.seq, std::string(m.body), via_copy, [&](std::string&& b) { got.push_back(std::move(b)); });
  }
};

}  // namespace

TEST(ControlLink, SenderNumbersKeepsAndResendsAsWritten) {
  StreamSender<Msg> s;
  FakeTransport t;
  EXPECT_FALSE(s.resend(t)) << "nothing sent yet: nothing to re-send";
  EXPECT_FALSE(s.resend_if_lacking(1, t));
  send(s, t, "begin", false);
  send(s, t, "wake", false);
  EXPECT_EQ(t.reliable.size(), 2u);
  EXPECT_TRUE(t.copies.empty()) << "no copies before they are switched on";
  EXPECT_EQ(t.reliable[1].seq, 2u);
  EXPECT_TRUE(s.resend(t));
  ASSERT_EQ(t.copies.size(), 1u);
  EXPECT_EQ(t.copies[0].seq, 2u) << "the re-send keeps its number";
  EXPECT_EQ(t.copies[0].body, "wake");
  // The peer lacks 3 and up: our last (2) is not among them; lacking 2, it is.
  EXPECT_FALSE(s.resend_if_lacking(3, t));
  EXPECT_TRUE(s.resend_if_lacking(2, t));
  EXPECT_EQ(t.copies.size(), 2u);
  send(s, t, "stop", true);  // copies on: the original and its copy at once
  EXPECT_EQ(t.reliable.back().seq, 3u);
  EXPECT_EQ(t.copies.back().seq, 3u);
  EXPECT_EQ(s.sent(), 3u);
}

TEST(ControlLink, ReceiverTakesEachOnceInOrderAndNamesCopiesThatReleased) {
  StreamReceiver<std::string> r;
  Sink k;
  const Msg m1{1, "a"}, m2{2, "b"}, m3{3, "c"}, m4{4, "d"};
  EXPECT_FALSE(k.push(r, m1, false));
  EXPECT_FALSE(k.push(r, m1, true)) << "the copy after its original: a duplicate, released nothing";
  EXPECT_TRUE(k.push(r, m2, true)) << "the original of 2 is lost: its copy released it";
  EXPECT_FALSE(k.push(r, m2, false));  // the late original
  EXPECT_FALSE(k.push(r, m4, true)) << "a copy overtaking the gap at 3 is held, not released";
  EXPECT_EQ(r.held(), 1u);
  EXPECT_EQ(r.first_lacking(), 3u);
  EXPECT_FALSE(k.push(r, m3, false));  // the reliable stream fills the gap: 3 then 4
  EXPECT_EQ(k.got, (std::vector<std::string>{"a", "b", "c", "d"}));
  EXPECT_EQ(r.first_lacking(), 5u);
  EXPECT_EQ(r.duplicates(), 2);
}

TEST(ControlLink, CopiesSwitchOnAtTheThirdCopyFirstAndStayOn) {
  CopiesSwitch c;
  EXPECT_FALSE(c.on());
  EXPECT_FALSE(c.copy_first());
  EXPECT_FALSE(c.copy_first());
  EXPECT_FALSE(c.on()) << "two losses are not yet transport loss";
  EXPECT_TRUE(c.copy_first()) << "the kCopiesAfter-th turns copies on";
  EXPECT_EQ(CopiesSwitch::kCopiesAfter, 3);
  EXPECT_TRUE(c.on());
  EXPECT_FALSE(c.copy_first()) << "only once";
  EXPECT_EQ(c.copy_first_count(), 4);
  c.follow(false);
  EXPECT_TRUE(c.on()) << "sticky";
  CopiesSwitch agent;
  agent.follow(false);
  EXPECT_FALSE(agent.on());
  agent.follow(true);  // the world's word
  agent.follow(false);
  EXPECT_TRUE(agent.on());
}

TEST(ControlLink, RetryRoundsGrowByAQuarterUpToTheCap) {
  RetryRounds r(1000, 1000, 4000, true);
  EXPECT_EQ(r.next(), 2000);
  EXPECT_FALSE(r.due(1999));
  std::vector<int64_t> at;
  int64_t now = 2000;
  for (int k = 0; k < 8; ++k) {
    ASSERT_TRUE(r.due(now));
    at.push_back(now);
    now = r.next();
  }
  // Intervals 1250, 1562, 1952, 2440, 3050, 3812, then the cap 4000.
  EXPECT_EQ(at, (std::vector<int64_t>{2000, 3250, 4812, 6764, 9204, 12254, 16066, 20066}));
  EXPECT_EQ(r.rounds(), 8);
  EXPECT_EQ(r.first_round(), 2000);
  // A round runs late (the wait woke late): the next interval counts from when it ran.
  RetryRounds late(0, 100, 1000, true);
  ASSERT_TRUE(late.due(500));
  EXPECT_EQ(late.next(), 625);
  RetryRounds off(0, 100, 1000, false);
  EXPECT_FALSE(off.due(int64_t(1) << 60));
  EXPECT_EQ(off.next(), RetryRounds::kNever);
}

TEST(ControlLink, EventTimesPaceTheRoundsPerRobotThenBySession) {
  EventTimes t;
  t.begin_trial(2);
  EXPECT_EQ(t.retry_after(0), EventTimes::kRetryMinNs) << "no event yet: the floor";
  EXPECT_EQ(t.retry_interval_max(0), EventTimes::kRetryMaxIntervalNs);
  for (int k = 0; k < 8; ++k) t.note(0, 1000000);  // robot 0: 1 ms events
  t.note(1, 50000000);                             // robot 1: one 50 ms event (fewer than 8 of its own)
  EXPECT_EQ(t.fast(0), 1000000);
  EXPECT_EQ(t.retry_after(0), 2000000);
  EXPECT_EQ(t.retry_interval_max(0), 4000000);
  EXPECT_EQ(t.fast(1), 50000000) << "its own first event sets it";
  EXPECT_EQ(t.retry_after(1), 100000000);
  EXPECT_EQ(t.retry_interval_max(1), 200000000);
  EXPECT_EQ(t.median(), 1000000);
  EXPECT_EQ(t.trial().size(), 9u);
  for (int k = 0; k < 20; ++k) t.note(1, 300000000);  // slow: the first round's cap, the interval's cap
  EXPECT_EQ(t.retry_after(1), EventTimes::kRetryFirstMaxNs);
  EXPECT_EQ(t.retry_interval_max(1), EventTimes::kRetryMaxIntervalCapNs);
  t.begin_trial(2);  // a new trial: its times start empty, the session's pace stays
  EXPECT_TRUE(t.trial().empty());
  EXPECT_EQ(t.median(), 0);
  EXPECT_EQ(t.fast(0), 1000000);
}

namespace {

// A lock-step world <-> agent exchange over lossy paths, as the testbed runs it: the world sends a
// command and waits for its report; an overdue wait runs retry rounds (the world re-sends its last
// command as a copy and asks the agent for the reports it lacks). Each path loses each message with
// probability `loss`, copies as well as originals, and may deliver a path's messages twice.
struct Exchange {
  Exchange(double p, unsigned seed) : loss(p), rng(seed) {}
  double loss;
  std::mt19937 rng;
  ControlLink<Msg, std::string> world;
  ControlLink<Msg, std::string> agent;
  CopiesSwitch world_copies, agent_copies;
  FakeTransport to_agent, to_world;
  std::vector<std::string> agent_got, world_got;
  long long copy_first = 0, rounds = 0, switched_at = -1;

  bool lost() { return std::uniform_real_distribution<double>(0, 1)(rng) < loss; }
  // Hands what was written to the receiving end (each message survives or not; a survivor may be
  // duplicated), copies before originals when both arrive (the copy path's messages overtake).
  template <class Fn>
  void carry(FakeTransport& t, Fn&& deliver) {
    for (auto* path : {&t.copies, &t.reliable}) {
      for (auto& m : *path)
        if (!lost()) {
          deliver(m, path == &t.copies);
          if (std::uniform_real_distribution<double>(0, 1)(rng) < 0.1) deliver(m, path == &t.copies);
        }
      path->clear();
    }
  }
  void to_agent_now() {
    carry(to_agent, [&](const Msg& m, bool copy) {
      agent.in.push(m.seq, std::string(m.body), copy, [&](std::string&& b) {
        agent_got.push_back(b);
        agent_copies.follow(world_copies.on());  // the command's copies flag
        agent.out.last() = Msg{agent.out.next_seq(), "report " + b};
        agent.out.write(to_world, agent_copies.on());
      });
    });
  }
  void to_world_now() {
    carry(to_world, [&](const Msg& m, bool copy) {
      const bool first =
          world.in.push(m.seq, std::string(m.body), copy, [&](std::string&& b) { world_got.push_back(std::move(b)); });
      if (first) {
        ++copy_first;
        if (world_copies.copy_first()) switched_at = (long long)world_got.size();
      }
    });
  }
  void run(int commands) {
    for (int c = 1; c <= commands; ++c) {
      world.out.last() = Msg{world.out.next_seq(), "cmd " + std::to_string(c)};
      world.out.write(to_agent, world_copies.on());
      while (world_got.size() < size_t(c)) {  // the wait; each pass is one retry round
        to_agent_now();
        to_world_now();
        if (world_got.size() >= size_t(c)) break;
        ++rounds;
        world.out.resend(to_agent);                                       // our last command, as a copy
        agent.out.resend_if_lacking(world.in.first_lacking(), to_world);  // the nudge: its last report
      }
    }
  }
};

}  // namespace

TEST(ControlLink, LockStepOverLossyPathsDeliversEachOnceInOrder) {
  Exchange x(0.3, 5);
  x.run(300);
  ASSERT_EQ(x.agent_got.size(), 300u);
  ASSERT_EQ(x.world_got.size(), 300u);
  for (int c = 1; c <= 300; ++c) {
    EXPECT_EQ(x.agent_got[size_t(c - 1)], "cmd " + std::to_string(c));
    EXPECT_EQ(x.world_got[size_t(c - 1)], "report cmd " + std::to_string(c));
  }
  EXPECT_GT(x.rounds, 0) << "losses needed retry rounds";
  EXPECT_GT(x.agent.in.duplicates(), 0);
  EXPECT_GT(x.world.in.duplicates(), 0);
  EXPECT_GE(x.copy_first, CopiesSwitch::kCopiesAfter);
  EXPECT_TRUE(x.world_copies.on());
  EXPECT_TRUE(x.agent_copies.on()) << "the agent follows the world's word";
  EXPECT_GT(x.switched_at, 0);
}

TEST(ControlLink, LossFreePathsNeedNoRoundAndNoCopies) {
  Exchange x(0.0, 5);
  x.run(50);
  EXPECT_EQ(x.world_got.size(), 50u);
  EXPECT_EQ(x.rounds, 0);
  EXPECT_EQ(x.copy_first, 0);
  EXPECT_FALSE(x.world_copies.on());
}
