// netem: Gilbert-Elliott burst statistics on one link carrying protected and unprotected messages.
// Protected messages are never decided (the bus and the real-time shim skip the loss decision), so
// the drop sequence of the unprotected messages is the chain's own: P(drop | previous unprotected
// message dropped) and the mean loss-burst length are the configured ones, for the sequenced source,
// the local source and the real-time decider (the local source, as the agents use it).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "mrtb/netem/channel.hpp"
#include "mrtb/netem/netem_shim.hpp"

using namespace mrtb;
using namespace mrtb::netem;

namespace {

constexpr int kState = 0, kIntent = 1;  // channel categories: state (unprotected), collision_intent (protected)
constexpr double kSe = 5.0;             // tolerance in standard errors

enum class Path { Sequenced, Local, Realtime };
const char* path_name(Path p) {
  return p == Path::Sequenced ? "sequenced" : p == Path::Local ? "local" : "realtime decider";
}

struct Stream {
  std::vector<bool> dropped;  // fates of the unprotected messages, in order
  long protected_dropped = 0;
};

// `messages` messages of sender 0 to receiver 1, seq 1, 2, ...; each is protected with probability
// `protected_share` (a fixed pseudo-random pattern), decided the way TrialEngine::publish and the
// real-time shim decide: deliver() unless protected, then delay() when delivered.
Stream run_link(const LossConfig& loss, Path path, long messages, double protected_share, uint64_t seed) {
  ChannelConfig cc;
  cc.loss = loss;
  cc.protected_categories = {"collision_intent"};
  cc.decisions = path == Path::Sequenced ? DecisionSource::Sequenced : DecisionSource::Local;
  Channel ch(cc, 2, seed, 0);
  RealtimeDecider rt(cc, 2, 1, seed, 0);
  PyRandom rng(seed);
  std::mt19937_64 pattern(seed ^ 0x5eedULL);
  std::bernoulli_distribution prot(protected_share);
  Stream out;
  for (long k = 1; k <= messages; ++k) {
    const int cat = prot(pattern) ? kIntent : kState;
    const double t = 0.01 * double(k);
    const LinkEvent ev{0, 1, Cell{0, 0}, Cell{1, 0}, t, cat, uint32_t(k)};
    bool ok;
    if (path == Path::Realtime) {
      ok = rt.decide(0, uint32_t(k), cat, t).delivered;
    } else {
      ok = ch.is_protected(cat) || ch.deliver(ev, rng);
      if (ok) (void)ch.delay(ev, rng);
    }
    if (cat == kIntent)
      out.protected_dropped += !ok;
    else
      out.dropped.push_back(!ok);
  }
  return out;
}

// P(drop | previous unprotected dropped) and the mean loss-burst length of a drop sequence, each
// against its configured value within kSe standard errors of its sample size: the chain is Markov in
// the unprotected messages, so the successors of the drops are Bernoulli(p_stay) and the burst lengths
// i.i.d. geometric with mean 1 / (1 - p_stay).
void expect_bursts(const Stream& s, double p_stay, const std::string& what) {
  EXPECT_EQ(s.protected_dropped, 0) << what << ": a protected message was dropped";
  long after_drop = 0, drop_after_drop = 0, bursts = 0, burst_len = 0, run = 0;
  for (size_t i = 0; i < s.dropped.size(); ++i) {
    if (i > 0 && s.dropped[i - 1]) {
      ++after_drop;
      drop_after_drop += s.dropped[i];
    }
    if (s.dropped[i]) {
      ++run;
    } else if (run > 0) {
      ++bursts;
      burst_len += run;
      run = 0;
    }
  }
  ASSERT_GT(after_drop, 1000) << what << ": too few drops to measure";
  ASSERT_GT(bursts, 1000) << what;
  const double p_hat = double(drop_after_drop) / double(after_drop);
  const double se_p = std::sqrt(p_stay * (1 - p_stay) / double(after_drop));
  EXPECT_NEAR(p_hat, p_stay, kSe * se_p) << what << ": P(drop | previous drop) over " << after_drop << " drops";
  const double q = 1.0 - p_stay, mean = 1.0 / q, sd = std::sqrt((1 - q) / (q * q));
  const double got = double(burst_len) / double(bursts);
  EXPECT_NEAR(got, mean, kSe * sd / std::sqrt(double(bursts)))
      << what << ": mean burst length over " << bursts << " bursts";
  std::printf("%-50s P(drop|drop) %.4f (expected %.4f, 5 SE %.4f); mean burst %.3f (expected %.3f)\n", what.c_str(),
              p_hat, p_stay, kSe * se_p, got, mean);
}

constexpr long kMessages = 400000;

}  // namespace

TEST(NetemBursts, ReferenceFormKeepsPbbAmongUnprotectedMessagesInEverySource) {
  GilbertElliottLoss g;  // reference form: P(drop | drop) = p_bb, mean burst 1 / (1 - p_bb)
  g.p_gg = 0.90;
  g.p_bb = 0.70;
  for (double share : {0.0, 0.5, 0.8})
    for (Path p : {Path::Sequenced, Path::Local, Path::Realtime}) {
      const Stream s = run_link(g, p, kMessages, share, 11);
      expect_bursts(s, g.p_bb,
                    std::string("reference p_bb 0.7, ") + path_name(p) + ", protected share " + std::to_string(share));
    }
}

TEST(NetemBursts, NetemFormKeepsOneMinusRAmongUnprotectedMessagesInEverySource) {
  GilbertElliottLoss g;  // netem form, pure state loss: P(drop | drop) = 1 - r, mean burst 1 / r
  g.form = GeForm::Netem;
  g.p = 0.1;
  g.r = 0.25;
  g.one_minus_h = 1.0;
  g.one_minus_k = 0.0;
  for (double share : {0.0, 0.5, 0.8})
    for (Path p : {Path::Sequenced, Path::Local, Path::Realtime}) {
      const Stream s = run_link(g, p, kMessages, share, 12);
      expect_bursts(s, 1.0 - g.r,
                    std::string("netem r 0.25, ") + path_name(p) + ", protected share " + std::to_string(share));
    }
}
