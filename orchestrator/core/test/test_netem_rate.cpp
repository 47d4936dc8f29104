// The bandwidth model (netem RateConfig) as configured and run: the channel's rate keys are checked and
// dumped only when set, and the per-link counters in the tables add up.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "mrtb/core/errors.hpp"
#include "mrtb/netem/channel.hpp"
#include "mrtb/description/channel_yaml.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/orchestrator/runner.hpp"
#include "mrtb/sim/tables.hpp"
#include "netem_config.hpp"

using namespace mrtb;
using namespace mrtb::test::netem_config;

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
