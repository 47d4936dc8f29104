// The bandwidth model (netem RateConfig): per-sender FIFO drained at bytes_per_s, queueing delay,
// tail drop on a full queue, per-link counters; message sizes from agents' payload_bytes.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "mrtb/agents/message.hpp"
#include "mrtb/netem/channel.hpp"
#include "mrtb/orchestrator/channel_yaml.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/orchestrator/runner.hpp"
#include "mrtb/sim/tables.hpp"
#include "mrtb/world/errors.hpp"

using namespace mrtb;

namespace {

netem::RateConfig rate(double bps, int limit) {
  netem::RateConfig c;
  c.bytes_per_s = bps;
  c.queue_limit = limit;
  return c;
}

const std::string kLossDir = std::string(MRTB_SOURCE_DIR) + "/configs/loss";

RunConfig parse(const std::string& channel_yaml, int trials = 2) {
  YAML::Node root = YAML::Load("mission:\n  scenario_file: ../scenarios/known_visit_10target_300.csv\n  num_trials: " +
                               std::to_string(trials) + "\n" + channel_yaml);
  return parse_run_config(root, kLossDir + "/inline_test.yaml", kLossDir);
}

std::string error_of(const std::string& channel_yaml) {
  try {
    parse(channel_yaml);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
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

TEST(NetemRate, PayloadBytesCountEveryIdlField) {
  Message m;
  m.payload = StateMsg{{3, 4}};
  EXPECT_EQ(payload_bytes(m), 25u + 8u);
  m.payload = IntentMsg{{3, 4}, std::nullopt};
  EXPECT_EQ(payload_bytes(m), 25u + 17u);
  AcbbaEntry a;
  a.bundle_cells = {{1, 1}, {2, 2}, {3, 3}};
  m.payload = a;
  EXPECT_EQ(payload_bytes(m), 25u + 42u + 24u);
  PiEntry pe;
  m.payload = pe;
  EXPECT_EQ(payload_bytes(m), 25u + 42u);
  m.payload = PiClearPath{};
  EXPECT_EQ(payload_bytes(m), 25u + 12u);
  HipcEntry h;
  h.bundle_cells = {{1, 1}};
  m.payload = h;
  EXPECT_EQ(payload_bytes(m), 25u + 43u + 8u);
}

TEST(NetemRate, YamlKeysAreCheckedAndDumpedOnlyWhenSet) {
  RunConfig c = parse("channel: {model: bernoulli, p: 0.1, rate: {bytes_per_s: 200, queue_limit: 7}}\n");
  EXPECT_DOUBLE_EQ(c.channel.rate.bytes_per_s, 200.0);
  EXPECT_EQ(c.channel.rate.queue_limit, 7);
  EXPECT_EQ(channel_label(c.channel), "bernoulli_0.1_rate_200.0");
  EXPECT_NE(dump_run_config(c).find("rate: {bytes_per_s: 200.0, queue_limit: 7}"), std::string::npos)
      << dump_run_config(c);
  RunConfig plain = parse("channel: {model: bernoulli, p: 0.1}\n");
  EXPECT_FALSE(plain.channel.rate.enabled());
  EXPECT_EQ(dump_run_config(plain).find("rate"), std::string::npos);
  EXPECT_NE(error_of("channel: {model: ideal, rate: {bytes_per_s: 0}}\n").find("channel.rate.bytes_per_s"),
            std::string::npos);
  EXPECT_NE(error_of("channel: {model: ideal, rate: {queue_limit: 3}}\n").find("channel.rate.bytes_per_s"),
            std::string::npos);
  EXPECT_NE(
      error_of("channel: {model: ideal, rate: {bytes_per_s: 100, queue_limit: 0}}\n").find("channel.rate.queue_limit"),
      std::string::npos);
  EXPECT_NE(error_of("channel: {model: ideal, rate: {bytes_per_s: 100, burst: 3}}\n").find("burst"), std::string::npos);
}

// Through the trial engine: a tight rate drops at the senders' queues (for every receiver of the
// message at once) and delays the rest; the per-link counters add up.
TEST(NetemRate, PerLinkCountersInTheTables) {
  RunConfig cfg = parse("channel: {model: ideal, rate: {bytes_per_s: 40, queue_limit: 2}}\n");
  RunMeta meta = run_meta(cfg);
  TrialTables t;
  long bytes_expected = 0;
  for (auto& sc : load_selected_scenarios(cfg)) {
    TrialSpec spec = make_trial_spec(cfg, sc);
    TrialOutcome out = run_trial_inproc(spec);
    EXPECT_EQ(out.status, TrialStatus::Completed) << out.error;
    const int n = out.bus.robots;
    for (int s = 0; s < n; ++s) {
      long qd = -1;
      for (int r = 0; r < n; ++r) {
        if (r == s) continue;
        const size_t li = size_t(s * n + r);
        // ideal loss: every drop is a queue drop; one queue per sender: every receiver sees the same drops
        EXPECT_EQ(out.bus.link_dropped[li], out.bus.link_queue_dropped[li]);
        if (qd >= 0) {
          EXPECT_EQ(out.bus.link_queue_dropped[li], qd);
        }
        qd = out.bus.link_queue_dropped[li];
        EXPECT_GT(out.bus.link_rate_delay_us[li], 0);
        bytes_expected += out.bus.link_bytes[li];
      }
    }
    long drops = 0;
    for (long x : out.bus.link_queue_dropped) drops += x;
    EXPECT_GT(drops, 0) << "40 B/s with a queue of 2 should overflow";
    append_trial(t, spec, out, meta);
  }
  long bytes = 0, qdrop = 0, drop = 0;
  double delay = 0.0;
  for (size_t i = 0; i < t.link_performance.size(); ++i) {
    bytes += std::stol(t.link_performance.get(i, "bytes_sent"));
    qdrop += std::stol(t.link_performance.get(i, "messages_queue_dropped"));
    drop += std::stol(t.link_performance.get(i, "messages_dropped"));
    delay += std::stod(t.link_performance.get(i, "rate_delay_s_total"));
  }
  EXPECT_EQ(bytes, bytes_expected);
  EXPECT_EQ(qdrop, drop);
  EXPECT_GT(delay, 0.0);
  // Without a rate the new counters stay zero (and outcomes are those of the channel alone).
  RunConfig plain = parse("channel: {model: ideal}\n", 1);
  TrialSpec spec = make_trial_spec(plain, load_selected_scenarios(plain).front());
  TrialOutcome out = run_trial_inproc(spec);
  for (long x : out.bus.link_queue_dropped) EXPECT_EQ(x, 0);
  for (long x : out.bus.link_rate_delay_us) EXPECT_EQ(x, 0);
  long b = 0;
  for (long x : out.bus.link_bytes) b += x;
  EXPECT_GT(b, 0);
}
