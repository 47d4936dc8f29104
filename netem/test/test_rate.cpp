// The bandwidth model (netem RateConfig): per-sender FIFO drained at bytes_per_s, queueing delay,
// tail drop on a full queue.
#include <gtest/gtest.h>

#include "mrtb/netem/channel.hpp"

using namespace mrtb;

namespace {

netem::RateConfig rate(double bps, int limit) {
  netem::RateConfig c;
  c.bytes_per_s = bps;
  c.queue_limit = limit;
  return c;
}

}  // namespace

// S = 100 bytes at R = 1000 B/s take S/R = 0.1 s; publishing every 0.05 s is twice the rate, so message
// k waits k * (S/R - 0.05) = 0.05 k s in the queue before its 0.1 s of transmission.
TEST(NetemRate, SenderAtTwiceItsRateSeesTheExpectedQueueingDelay) {
  netem::RateQueues q(rate(1000.0, 1000000), 4);
  for (int k = 0; k < 200; ++k) {
    const double t = 0.05 * k;
    const auto d = q.admit(1, t, 100, false);
    ASSERT_TRUE(d.has_value()) << k;
    EXPECT_NEAR(*d, 0.1 + 0.05 * k, 1e-9) << k;
  }
  // another sender's queue is independent: an idle sender sees only its transmission time
  const auto other = q.admit(2, 5.0, 250, false);
  ASSERT_TRUE(other.has_value());
  EXPECT_NEAR(*other, 0.25, 1e-12);
}

TEST(NetemRate, AtItsRateThereIsNoQueueingAndNoDrop) {
  // 128 bytes at 1024 B/s = 0.125 s, binary-exact: each message has left exactly when the next arrives
  netem::RateQueues q(rate(1024.0, 1), 4);
  for (int k = 0; k < 100; ++k) {
    const auto d = q.admit(0, 0.125 * k, 128, false);
    ASSERT_TRUE(d.has_value()) << k;
    EXPECT_EQ(*d, 0.125);
  }
}

TEST(NetemRate, DropsOnlyWhenTheQueueIsFull) {
  const int limit = 5;
  netem::RateQueues q(rate(1000.0, limit), 4);
  int drops = 0, first_drop = -1;
  double last_finish = 0.0;
  for (int k = 0; k < 100; ++k) {
    const double t = 0.05 * k;
    const size_t backlog = q.backlog(0, t);
    const auto d = q.admit(0, t, 100, false);
    EXPECT_EQ(!d.has_value(), backlog >= size_t(limit)) << "k=" << k << " backlog " << backlog;
    EXPECT_LE(backlog, size_t(limit));
    if (!d) {
      ++drops;
      if (first_drop < 0) first_drop = k;
      continue;
    }
    // an admitted message finishes 0.1 s after the previous admitted one (drops take no link time)
    const double finish = t + *d;
    if (k > 0) {
      EXPECT_NEAR(finish, std::max(t, last_finish) + 0.1, 1e-9) << k;
    }
    last_finish = finish;
  }
  EXPECT_GT(drops, 0);
  // backlog after k messages at twice the rate is about k/2: the first drop comes once it reaches 5
  EXPECT_GE(first_drop, 2 * limit - 1);
  EXPECT_LE(first_drop, 2 * limit + 2);
  // a protected message is queued even on a full queue
  netem::RateQueues p(rate(10.0, 1), 2);
  ASSERT_TRUE(p.admit(0, 0.0, 100, false).has_value());
  EXPECT_FALSE(p.admit(0, 0.0, 100, false).has_value());
  const auto pd = p.admit(0, 0.0, 100, true);
  ASSERT_TRUE(pd.has_value());
  EXPECT_NEAR(*pd, 20.0, 1e-9);  // behind the first message: 10 s + its own 10 s
}
