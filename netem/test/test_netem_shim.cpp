// The netem shim without a transport: virtual-time hold / release / drop in the WAKE's order whatever
// came first (the decision or the sample), second copies, the real-time due order and its ties, and
// the channel decisions' reproducibility under a fixed seed.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "mrtb/netem/netem_shim.hpp"

using namespace mrtb;
using namespace mrtb::netem;

namespace {

using Shim = NetemShim<std::string>;
using Refs = std::vector<Shim::Ref>;

std::string name(int s, uint32_t q) { return std::to_string(s) + ":" + std::to_string(q); }

// One WAKE whose missing samples arrive, one per pump call, from `late` (in that order); fails the
// test (throws) when a sample is awaited that `late` does not bring.
std::vector<std::string> wake(Shim& shim, const Refs& deliver, const Refs& drop, Refs late = {}) {
  std::vector<std::string> out;
  size_t next = 0;
  shim.wake(
      deliver, drop,
      [&](int, uint32_t) {
        if (next == late.size()) throw std::runtime_error("awaited a sample that never arrives");
        auto [s, q] = late[next++];
        shim.arrive(s, q, name(s, q));
      },
      [&](std::string&& p) { out.push_back(std::move(p)); });
  EXPECT_EQ(next, late.size()) << "every late sample was needed";
  return out;
}

}  // namespace

TEST(NetemShim, ReleasesInTheWakeOrderAndDiscardsDrops) {
  Shim shim;
  for (auto [s, q] : Refs{{1, 1}, {2, 1}, {1, 2}, {3, 1}}) EXPECT_EQ(shim.arrive(s, q, name(s, q)), Arrival::Held);
  EXPECT_EQ(shim.held(), 4u);
  // The world's delivery order, not the arrival order.
  EXPECT_EQ(wake(shim, {{3, 1}, {1, 2}, {1, 1}}, {{2, 1}}), (std::vector<std::string>{"3:1", "1:2", "1:1"}));
  EXPECT_EQ(shim.held(), 0u);
  EXPECT_EQ(shim.discarded(), 1);
  EXPECT_EQ(shim.duplicates(), 0);
  EXPECT_FALSE(shim.take(2, 1)) << "a dropped sample is never released";
}

TEST(NetemShim, DecisionBeforeArrival) {
  Shim shim;
  // Delivery named before the sample arrived: the WAKE waits for it (pump), then releases it in order.
  EXPECT_EQ(shim.arrive(1, 1, "1:1"), Arrival::Held);
  EXPECT_EQ(wake(shim, {{2, 1}, {1, 1}}, {}, {{2, 1}}), (std::vector<std::string>{"2:1", "1:1"}));
  // A drop decided before the arrival: the sample is discarded when it comes, never held.
  wake(shim, {}, {{3, 1}});
  EXPECT_EQ(shim.discarded(), 0);
  EXPECT_EQ(shim.arrive(3, 1, "3:1"), Arrival::Discarded);
  EXPECT_EQ(shim.discarded(), 1);
  EXPECT_EQ(shim.held(), 0u);
  // The pump may bring other samples first; they stay held for a later WAKE.
  EXPECT_EQ(wake(shim, {{4, 2}}, {}, {{4, 1}, {4, 2}}), (std::vector<std::string>{"4:2"}));
  EXPECT_TRUE(shim.holds(4, 1));
  EXPECT_EQ(wake(shim, {{4, 1}}, {}), (std::vector<std::string>{"4:1"}));
}

TEST(NetemShim, ArrivalBeforeDecisionIsHeldUntilNamed) {
  Shim shim;
  EXPECT_EQ(shim.arrive(1, 1, "1:1"), Arrival::Held);
  EXPECT_EQ(shim.arrive(1, 2, "1:2"), Arrival::Held);
  EXPECT_EQ(wake(shim, {}, {}), (std::vector<std::string>{}));  // a WAKE naming neither keeps both
  EXPECT_EQ(shim.held(), 2u);
  EXPECT_EQ(wake(shim, {{1, 2}}, {{1, 1}}), (std::vector<std::string>{"1:2"}));
  EXPECT_EQ(shim.discarded(), 1);
}

TEST(NetemShim, SecondCopiesAreDuplicatesWhateverBecameOfTheFirst) {
  Shim shim;
  EXPECT_EQ(shim.arrive(1, 1, "1:1"), Arrival::Held);
  EXPECT_EQ(shim.arrive(1, 1, "1:1 copy"), Arrival::Duplicate);  // while the first is held
  EXPECT_EQ(wake(shim, {{1, 1}}, {}), (std::vector<std::string>{"1:1"})) << "the first copy is released";
  EXPECT_EQ(shim.arrive(1, 1, "1:1 late original"), Arrival::Duplicate);  // after its release
  wake(shim, {}, {{2, 1}});
  EXPECT_EQ(shim.arrive(2, 1, "2:1"), Arrival::Discarded);
  EXPECT_EQ(shim.arrive(2, 1, "2:1 copy"), Arrival::Duplicate);  // after its discard
  EXPECT_EQ(shim.held(), 0u);
  EXPECT_EQ(shim.duplicates(), 3);
  EXPECT_EQ(shim.discarded(), 1);
  // A copy ahead of the reliable stream (seq 3 before 2) is new; each is taken once.
  EXPECT_EQ(shim.arrive(1, 3, "1:3"), Arrival::Held);
  EXPECT_EQ(shim.arrive(1, 2, "1:2"), Arrival::Held);
  EXPECT_EQ(shim.arrive(1, 3, "1:3 original"), Arrival::Duplicate);
  EXPECT_EQ(wake(shim, {{1, 2}, {1, 3}}, {}), (std::vector<std::string>{"1:2", "1:3"}));
  // A fresh trial forgets everything: seq 1 is new again, the counters start at zero.
  shim.reset();
  EXPECT_EQ(shim.duplicates(), 0);
  EXPECT_EQ(shim.discarded(), 0);
  EXPECT_EQ(shim.arrive(1, 1, "1:1"), Arrival::Held);
}

TEST(NetemShim, SeenSamplesAcceptsEachSenderSeqOnce) {
  SeenSamples s;
  EXPECT_TRUE(s.first(1, 1));
  EXPECT_FALSE(s.first(1, 1));  // the second copy
  EXPECT_TRUE(s.first(1, 3));   // a copy ahead of the reliable stream
  EXPECT_TRUE(s.first(2, 1));   // another sender's seq 1
  EXPECT_TRUE(s.first(1, 2));   // the gap fills
  EXPECT_FALSE(s.first(1, 2));
  EXPECT_FALSE(s.first(1, 3));  // below the watermark now
  EXPECT_TRUE(s.first(1, 4));
  std::mt19937 rng(7);  // every seq offered twice in a random order: each accepted exactly once
  std::vector<uint32_t> v;
  for (uint32_t q = 1; q <= 500; ++q) v.insert(v.end(), {q, q});
  std::shuffle(v.begin(), v.end(), rng);
  int accepted = 0;
  for (uint32_t q : v) accepted += s.first(3, q) ? 1 : 0;
  EXPECT_EQ(accepted, 500);
  s.clear();  // a new trial: seqs start again
  EXPECT_TRUE(s.first(1, 1));
}

namespace {

// A fixed delay (no jitter): the due time is the publish time + 0.04 s.
ChannelConfig fixed_delay(LossConfig loss = IdealLoss{}) {
  ChannelConfig cc;
  cc.loss = loss;
  cc.delay.kind = DelayKind::Fixed;
  cc.delay.mean_s = 0.04;
  return cc;
}

struct Out {
  std::string payload;
  double due;
};
std::vector<Out> release(Shim& shim, double now) {
  std::vector<Out> out;
  shim.release_due(now, [&](std::string&& p, const Shim::Released& r) {
    EXPECT_EQ(p, name(r.sender, r.seq));
    out.push_back({std::move(p), r.due});
  });
  return out;
}
std::vector<std::string> payloads(const std::vector<Out>& v) {
  std::vector<std::string> out;
  for (auto& o : v) out.push_back(o.payload);
  return out;
}

}  // namespace

TEST(NetemShim, RealtimeReleasesByDueThenSenderThenSeq) {
  Shim shim;
  shim.start_realtime(fixed_delay(), 4, 0, 11, 0);
  ASSERT_TRUE(shim.realtime());
  const int cat = 0;
  // Arrival order is not release order: due (sent_at + 0.04), then sender, then seq on ties.
  auto arrive = [&](int s, uint32_t q, double sent_at, double arrival) {
    return shim.arrive_realtime(s, q, cat, sent_at, arrival, std::nullopt, name(s, q)).what;
  };
  EXPECT_EQ(arrive(3, 1, 0.20, 0.21), Arrival::Held);
  EXPECT_EQ(arrive(2, 2, 0.10, 0.11), Arrival::Held);
  EXPECT_EQ(arrive(1, 1, 0.10, 0.12), Arrival::Held);
  EXPECT_EQ(arrive(2, 1, 0.10, 0.13), Arrival::Held);
  EXPECT_EQ(arrive(1, 2, 0.30, 0.40), Arrival::Held);  // arrives after its due time 0.34: late
  EXPECT_EQ(release(shim, 0.1399).size(), 0u) << "nothing is due before 0.14";
  auto first = release(shim, 0.1401);
  EXPECT_EQ(payloads(first), (std::vector<std::string>{"1:1", "2:1", "2:2"}));
  for (auto& o : first) EXPECT_DOUBLE_EQ(o.due, 0.14);
  EXPECT_EQ(payloads(release(shim, 0.3)), (std::vector<std::string>{"3:1"}));
  auto last = release(shim, 1.0);
  ASSERT_EQ(last.size(), 1u);
  EXPECT_EQ(last[0].payload, "1:2");
  EXPECT_EQ(shim.delivered(), 5);
  // Every delivery recorded in arrival order with its sender, emulated delay (due - publish) and
  // lateness (arrival - due): early ones negative (held until due), the late one 0.06 s after its due.
  const auto& d = shim.deliveries();
  ASSERT_EQ(d.size(), 5u);
  const std::vector<int> senders{3, 2, 1, 2, 1};
  const std::vector<double> lateness{-0.03, -0.03, -0.02, -0.01, 0.06};
  for (size_t k = 0; k < d.size(); ++k) {
    EXPECT_EQ(d[k].sender, senders[k]) << k;
    EXPECT_NEAR(d[k].delay, 0.04, 1e-12) << k;
    EXPECT_NEAR(d[k].lateness, lateness[k], 1e-12) << k;
  }
  EXPECT_EQ(shim.held(), 0u);
  // A second copy while the first is held is a clash; after its release it is decided again.
  EXPECT_EQ(arrive(2, 3, 1.0, 1.01), Arrival::Held);
  EXPECT_EQ(arrive(2, 3, 1.0, 1.02), Arrival::Clash);
  EXPECT_EQ(shim.delivered(), 6);
}

TEST(NetemShim, RealtimeCountsDropsAndLatencies) {
  Shim shim;
  shim.start_realtime(fixed_delay(BernoulliLoss{0.5}), 4, 0, 5, 2);
  const int prot = category_index("collision_intent");  // protected by default: never dropped
  ASSERT_GE(prot, 0);
  long long dropped = 0;
  for (uint32_t q = 1; q <= 200; ++q) {
    const auto r = shim.arrive_realtime(1, q, 0, 0.0, 0.0, double(q), name(1, q));
    if (r.what == Arrival::Discarded) {
      ++dropped;
      EXPECT_EQ(r.why, DropWhy::Model);
    } else {
      EXPECT_EQ(r.what, Arrival::Held);
    }
    EXPECT_EQ(shim.arrive_realtime(2, q, prot, 0.0, 0.0, std::nullopt, name(2, q)).what, Arrival::Held);
  }
  EXPECT_GT(dropped, 50);
  EXPECT_LT(dropped, 150);
  EXPECT_EQ(shim.discarded(), dropped);
  EXPECT_EQ(shim.delivered(), 400 - dropped);
  EXPECT_EQ(shim.deliveries().size(), size_t(400 - dropped));
  ASSERT_EQ(shim.latency_ms().size(), 200u) << "only the measured latencies, in arrival order";
  EXPECT_EQ(shim.latency_ms().front(), 1.0);
  EXPECT_EQ(shim.latency_ms().back(), 200.0);
  EXPECT_EQ(release(shim, 1.0).size(), size_t(400 - dropped));
  shim.reset();  // a fresh virtual-time trial
  EXPECT_FALSE(shim.realtime());
  EXPECT_EQ(shim.delivered(), 0);
  EXPECT_TRUE(shim.deliveries().empty());
  EXPECT_TRUE(shim.latency_ms().empty());
}

TEST(NetemShim, RealtimeDecisionsAreReproducibleAndOrderIndependent) {
  ChannelConfig cc;  // the reference's jittered delay
  cc.loss = BernoulliLoss{0.3};
  std::vector<std::pair<int, uint32_t>> arrivals;
  for (uint32_t q = 1; q <= 100; ++q)
    for (int s = 1; s < 4; ++s) arrivals.push_back({s, q});
  auto fates = [&](uint64_t seed, int receiver, bool shuffled) {
    Shim shim;
    shim.start_realtime(cc, 4, receiver, seed, 7);
    auto order = arrivals;
    if (shuffled) std::shuffle(order.begin(), order.end(), std::mt19937(3));
    for (auto [s, q] : order) shim.arrive_realtime(s, q, 0, 0.01 * q, 0.0, std::nullopt, name(s, q));
    std::map<std::string, double> due;  // delivered sample -> due time
    shim.release_due(1e9, [&](std::string&& p, const Shim::Released& r) { due[p] = r.due; });
    return due;
  };
  const auto base = fates(42, 0, false);
  EXPECT_EQ(fates(42, 0, false), base) << "the same seed gives the same fates and delays";
  EXPECT_EQ(fates(42, 0, true), base) << "whatever the arrival order";
  EXPECT_NE(fates(43, 0, false), base) << "another seed, other fates";
  EXPECT_NE(fates(42, 2, false), base) << "another receiver, other links";
  // The decider is the channel's local source for this receiver.
  RealtimeDecider d(cc, 4, 0, 42, 7);
  ChannelConfig lc = cc;
  lc.decisions = DecisionSource::Local;
  Channel ch(lc, 4, 42, 7);
  PyRandom unused(0);
  for (auto [s, q] : arrivals) {
    const LinkEvent ev{s, 0, Cell{}, Cell{}, 0.01 * q, 0, q};
    const auto f = d.decide(s, q, 0, 0.01 * q);
    ASSERT_EQ(f.delivered, ch.deliver(ev, unused));
    if (f.delivered) {
      EXPECT_EQ(f.due, 0.01 * q + ch.delay(ev, unused));
      EXPECT_EQ(base.count(name(s, q)), 1u);
    }
  }
}
