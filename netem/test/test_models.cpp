// netem: each model's empirical rates against its analytic rates, draw patterns, the local source's
// order independence, schedule edges, partitions and blackouts.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <stdexcept>
#include <string>
#include <variant>

#include "mrtb/netem/channel.hpp"

using namespace mrtb;
using namespace mrtb::netem;

namespace {

constexpr double kZ999 = 3.2905;  // two-sided 99.9% normal quantile

// |k - n p| within the 99.9% binomial (normal-approximation) interval, variance scaled by `inflate`.
void expect_rate(long k, long n, double p, double inflate = 1.0, const char* what = "") {
  const double sd = std::sqrt(double(n) * p * (1 - p) * inflate);
  EXPECT_LE(std::abs(double(k) - double(n) * p), kZ999 * sd + 1e-9)
      << what << ": " << k << "/" << n << " = " << double(k) / double(n) << " vs analytic " << p;
}

LinkEvent ev(int s, int r, uint32_t seq, double t = 0.0, Cell ps = {0, 0}, Cell pr = {3, 4}) {
  return LinkEvent{s, r, ps, pr, t, 0, seq};
}

struct Counts {
  long decisions = 0, lost = 0, bursts = 0, burst_len = 0;
};

// Many messages on a few links through a model with a given source; counts loss and loss-burst lengths.
Counts run_links(LossModel& m, int n_links, int per_link, bool local, uint64_t seed = 7) {
  PyRandom rng(seed);
  Counts c;
  std::vector<int> run(size_t(n_links), 0);
  for (int k = 1; k <= per_link; ++k)
    for (int l = 0; l < n_links; ++l) {
      const int s = l / 3, r = (l % 3 >= s) ? l % 3 + 1 : l % 3;  // 4 robots: 12 directed links
      LinkEvent e = ev(s, r, uint32_t(k));
      bool ok;
      if (local) {
        Draws d(link_key(seed, s, r), e.msg_seq, kDrawLoss);
        ok = m.deliver(e, d);
      } else {
        Draws d(rng);
        ok = m.deliver(e, d);
      }
      ++c.decisions;
      if (!ok) {
        ++c.lost;
        ++run[size_t(l)];
      } else if (run[size_t(l)] > 0) {
        ++c.bursts;
        c.burst_len += run[size_t(l)];
        run[size_t(l)] = 0;
      }
    }
  return c;
}

}  // namespace

TEST(NetemModels, BernoulliRateBothSources) {
  for (double p : {0.05, 0.25, 0.6}) {
    for (bool local : {false, true}) {
      auto m = make_loss_model(LossConfig{BernoulliLoss{p}}, 4);
      Counts c = run_links(*m, 12, 10000, local);
      ASSERT_EQ(c.decisions, 120000);
      expect_rate(c.lost, c.decisions, p, 1.0, local ? "bernoulli local" : "bernoulli sequenced");
    }
  }
}

TEST(NetemModels, BernoulliSequencedIsTheReferenceDrawPattern) {
  auto m = make_loss_model(LossConfig{BernoulliLoss{0.25}}, 4);
  PyRandom a(42), b(42);
  for (int i = 0; i < 5000; ++i) {
    Draws d(a);
    bool ok = m->deliver(ev(0, 1, uint32_t(i)), d);
    EXPECT_EQ(ok, b.random() >= 0.25);
  }
  EXPECT_EQ(a.draws(), b.draws());
}

TEST(NetemModels, IdealDrawsNothing) {
  auto m = make_loss_model(LossConfig{IdealLoss{}}, 4);
  PyRandom a(1);
  for (int i = 0; i < 100; ++i) {
    Draws d(a);
    EXPECT_TRUE(m->deliver(ev(0, 1, uint32_t(i)), d));
  }
  EXPECT_EQ(a.draws(), 0u);
}

TEST(NetemModels, GilbertElliottReferenceDrawPatternAndChain) {
  GilbertElliottLoss g;  // reference form, p_gg 0.75 p_bb 0.25 (study ge_075)
  g.p_gg = 0.75;
  g.p_bb = 0.25;
  auto m = make_loss_model(LossConfig{g}, 4);
  PyRandom a(3), b(3);
  // Replays the reference in Python terms on a private copy of the stream.
  std::map<int, int> state;
  for (int i = 0; i < 2000; ++i) {
    const int s = i % 4, r = (s + 1 + i / 4 % 3) % 4;
    const uint64_t before = a.draws();
    Draws d(a);
    bool ok = m->deliver(ev(s, r, uint32_t(i)), d);
    const int key = s * 4 + r;
    const bool first = !state.count(key);
    if (first) state[key] = b.random() < 0.90 ? 0 : 1;
    const bool good = state[key] == 0;
    if (good)
      state[key] = b.random() < 0.75 ? 0 : 1;
    else
      state[key] = b.random() < 0.25 ? 1 : 0;
    EXPECT_EQ(ok, good);
    EXPECT_EQ(a.draws() - before, first ? 4u : 2u) << "2 random() on a link's first message, then 1";
  }
  EXPECT_EQ(a.draws(), b.draws());
}

TEST(NetemModels, GilbertElliottReferenceStationaryLossAndBursts) {
  // Study case (i.i.d. after the first message) and a bursty case.
  for (auto [pgg, pbb] : {std::pair{0.75, 0.25}, std::pair{0.95, 0.8}}) {
    GilbertElliottLoss g;
    g.p_gg = pgg;
    g.p_bb = pbb;
    const double rho = pgg + pbb - 1.0;            // second eigenvalue of the chain
    const double inflate = (1 + rho) / (1 - rho);  // asymptotic variance factor of the state indicator
    for (bool local : {false, true}) {
      auto m = make_loss_model(LossConfig{g}, 4);
      Counts c = run_links(*m, 12, 20000, local);
      expect_rate(c.lost, c.decisions, g.stationary_loss(), inflate, local ? "GE ref local" : "GE ref sequenced");
      const double q = 1.0 - pbb, mean = 1.0 / q, sd = std::sqrt((1 - q) / (q * q));
      const double got = double(c.burst_len) / double(c.bursts);
      EXPECT_NEAR(got, mean, kZ999 * sd / std::sqrt(double(c.bursts))) << "mean bad burst";
    }
  }
}

TEST(NetemModels, GilbertElliottNetemStationaryLossAndBursts) {
  {  // pure state loss (1-h = 1, 1-k = 0): bad bursts are loss bursts, mean 1/r
    GilbertElliottLoss g;
    g.form = GeForm::Netem;
    g.p = 0.05;
    g.r = 0.3;
    EXPECT_NEAR(g.stationary_loss(), 0.05 / 0.35, 1e-15);
    EXPECT_NEAR(g.mean_bad_burst(), 1 / 0.3, 1e-12);
    const double rho = 1 - g.p - g.r, inflate = (1 + rho) / (1 - rho);
    for (bool local : {false, true}) {
      auto m = make_loss_model(LossConfig{g}, 4);
      Counts c = run_links(*m, 12, 20000, local);
      expect_rate(c.lost, c.decisions, g.stationary_loss(), inflate, local ? "GE netem local" : "GE netem sequenced");
      const double q = g.r, sd = std::sqrt((1 - q) / (q * q));
      EXPECT_NEAR(double(c.burst_len) / double(c.bursts), 1 / q, kZ999 * sd / std::sqrt(double(c.bursts)));
    }
  }
  {  // general: pi_G (1-k) + pi_B (1-h)
    GilbertElliottLoss g;
    g.form = GeForm::Netem;
    g.p = 0.0625;
    g.r = 0.25;
    g.one_minus_h = 0.9;
    g.one_minus_k = 0.01;
    const double pib = g.p / (g.p + g.r);
    EXPECT_NEAR(g.stationary_loss(), (1 - pib) * 0.01 + pib * 0.9, 1e-15);
    const double rho = 1 - g.p - g.r, inflate = (1 + rho) / (1 - rho);  // conservative bound
    for (bool local : {false, true}) {
      auto m = make_loss_model(LossConfig{g}, 4);
      Counts c = run_links(*m, 12, 20000, local);
      expect_rate(c.lost, c.decisions, g.stationary_loss(), inflate, "GE netem general");
    }
  }
}

TEST(NetemModels, GilbertElliottLocalIsTheChainOnCounterDrawsSteppingPerDecision) {
  // The local source's pattern, replicated by hand: per link, S from draw (0, 1) (netem form: GOOD);
  // per decided message n: fate from S (netem form: and draw (n, 0)), then S steps on draw (n, 2).
  // Seqs not decided on the link (protected messages) take no step.
  for (GeForm form : {GeForm::Reference, GeForm::Netem}) {
    GilbertElliottLoss g;
    g.form = form;
    g.p_gg = 0.8;
    g.p_bb = 0.6;
    g.initial_good = 0.5;
    g.p = 0.2;
    g.r = 0.4;
    g.one_minus_h = 0.8;
    g.one_minus_k = 0.1;
    auto m = make_loss_model(LossConfig{g}, 4);
    std::map<int, int> state;
    std::mt19937 skip(5);
    for (uint32_t seq = 1; seq <= 3000; ++seq) {
      if (skip() % 3 == 0) continue;  // a message this link does not decide
      for (int s = 0; s < 4; ++s)
        for (int r = 0; r < 4; ++r) {
          if (r == s) continue;
          const uint64_t key = link_key(99, s, r);
          Draws d(key, seq, kDrawLoss);
          const bool ok = m->deliver(ev(s, r, seq), d);
          const int li = s * 4 + r;
          if (!state.count(li))
            state[li] = form == GeForm::Reference ? (counter_u01(key, 0, kDrawGeInit) < 0.5 ? 0 : 1) : 0;
          const int entry = state[li];
          const double u = counter_u01(key, seq, kDrawGeTransition);
          bool want;
          if (form == GeForm::Reference) {
            want = entry == 0;
            state[li] = entry == 0 ? (u < 0.8 ? 0 : 1) : (u < 0.6 ? 1 : 0);
          } else {
            want = !(counter_u01(key, seq, kDrawLoss) < (entry == 0 ? 0.1 : 0.8));
            state[li] = entry == 0 ? (u < 0.2 ? 1 : 0) : (u < 0.4 ? 0 : 1);
          }
          ASSERT_EQ(ok, want) << "link " << s << "->" << r << " seq " << seq;
        }
    }
    // A link's decisions come in seq order: an earlier (or the same) seq is refused, naming the link.
    Draws d(link_key(99, 1, 2), 7, kDrawLoss);
    try {
      m->deliver(ev(1, 2, 7), d);
      ADD_FAILURE() << "an out-of-order decision was accepted";
    } catch (const std::logic_error& e) {
      EXPECT_NE(std::string(e.what()).find("link 1 -> 2 decides msg_seq 7 after msg_seq"), std::string::npos)
          << e.what();
    }
  }
}

TEST(NetemModels, GilbertElliottNetemDrawPattern) {
  GilbertElliottLoss g;
  g.form = GeForm::Netem;
  g.p = 0.2;
  g.r = 0.4;
  g.one_minus_h = 0.8;
  g.one_minus_k = 0.1;
  auto m = make_loss_model(LossConfig{g}, 4);
  PyRandom a(11), b(11);
  int st = 0;
  for (int i = 0; i < 3000; ++i) {
    Draws d(a);
    bool ok = m->deliver(ev(1, 2, uint32_t(i)), d);
    // sch_netem.c loss_gilb_ell: transition draw, then loss draw at the entry state's rate.
    const int entry = st;
    if (entry == 0) {
      if (b.random() < 0.2) st = 1;
    } else {
      if (b.random() < 0.4) st = 0;
    }
    const bool lost = b.random() < (entry == 0 ? 0.1 : 0.8);
    EXPECT_EQ(ok, !lost);
  }
  EXPECT_EQ(a.draws(), b.draws());
}

TEST(NetemModels, RayleighRateAndReferenceFormula) {
  RayleighLoss rl;  // appendix B defaults, sensitivity -65 dBm
  auto m = make_loss_model(LossConfig{rl}, 4);
  // Distances 1, 5, 10 cells; delivery prob exp(-10^(-margin/10)).
  for (Cell pr : {Cell{1, 0}, Cell{3, 4}, Cell{6, 8}}) {
    const double d = std::hypot(double(pr.x), double(pr.y));
    const double p_del = rl.delivery_probability(d);
    for (bool local : {false, true}) {
      PyRandom a(5), b(5);
      long lost = 0;
      const long n = 100000;
      for (long i = 0; i < n; ++i) {
        LinkEvent e = ev(0, 1, uint32_t(i + 1), 0.0, Cell{0, 0}, pr);
        bool ok;
        if (local) {
          Draws dr(link_key(5, 0, 1), e.msg_seq, kDrawLoss);
          ok = m->deliver(e, dr);
        } else {
          Draws dr(a);
          ok = m->deliver(e, dr);
          // the reference, spelled out (model.md §7.3)
          const double dm = std::max(1.0, std::max(1e-6, d) * 1.0);
          const double PL = 40 + 30 * std::log10(dm);
          const double gain = std::max(1e-12, b.expovariate(1.0));
          const double fade = -10 * std::log10(gain);
          ASSERT_EQ(ok, 30 - PL - fade >= -65.0);
        }
        lost += !ok;
      }
      expect_rate(lost, n, 1 - p_del, 1.0, "rayleigh");
      if (!local) {
        EXPECT_EQ(a.draws(), 2u * uint64_t(n)) << "one expovariate(1) per decision";
      }
    }
  }
}

TEST(NetemModels, LinkMatrixPerLinkRates) {
  LinkMatrixLoss lm;
  lm.default_p = 0.1;
  lm.links = {{0, 3, 0.6}, {1, 2, 0.0}, {2, 1, 1.0}};
  auto m = make_loss_model(LossConfig{lm}, 4);
  PyRandom a(9);
  std::map<std::pair<int, int>, long> lost;
  const long n = 100000;
  for (long i = 0; i < n; ++i)
    for (auto [s, r] : {std::pair{0, 3}, std::pair{3, 0}, std::pair{1, 2}, std::pair{2, 1}}) {
      Draws d(a);
      lost[{s, r}] += !m->deliver(ev(s, r, uint32_t(i)), d);
    }
  expect_rate(lost[{0, 3}], n, 0.6, 1.0, "0->3");
  expect_rate(lost[{3, 0}], n, 0.1, 1.0, "3->0 (default)");
  EXPECT_EQ(lost[std::make_pair(1, 2)], 0);
  EXPECT_EQ(lost[std::make_pair(2, 1)], n);
}

namespace {
// Keeps the order's interleaving of links but puts each link's events in increasing seq order.
void in_seq_order_per_link(std::vector<LinkEvent>& order) {
  std::map<std::pair<int, int>, std::vector<uint32_t>> seqs;
  for (auto& e : order) seqs[{e.sender, e.receiver}].push_back(e.msg_seq);
  for (auto& [k, v] : seqs) std::sort(v.begin(), v.end());
  std::map<std::pair<int, int>, size_t> next;
  for (auto& e : order) e.msg_seq = seqs[{e.sender, e.receiver}][next[{e.sender, e.receiver}]++];
}
}  // namespace

TEST(NetemModels, LocalSourceIsOrderIndependentAndSeeded) {
  GilbertElliottLoss ge;
  ge.p_gg = 0.9;
  ge.p_bb = 0.6;
  RayleighLoss ry;
  ry.sensitivity_dbm = -50.66;
  const std::vector<LossConfig> models{BernoulliLoss{0.3}, ge, ry, LinkMatrixLoss{0.2, {{0, 1, 0.7}}}};
  std::vector<LinkEvent> evs;
  for (uint32_t seq = 1; seq <= 300; ++seq)
    for (int s = 0; s < 4; ++s)
      for (int r = 0; r < 4; ++r)
        if (r != s) evs.push_back(ev(s, r, seq, 0.1 * seq, Cell{s, 0}, Cell{r * 4, 3}));
  for (auto& mc : models) {
    ChannelConfig cc;
    cc.loss = mc;
    cc.decisions = DecisionSource::Local;
    auto fates = [&](const std::vector<LinkEvent>& order, uint64_t seed) {
      Channel ch(cc, 4, seed);
      PyRandom rng(seed);
      std::map<std::tuple<int, int, uint32_t>, std::pair<bool, double>> out;
      for (auto& e : order) {
        bool ok = ch.deliver(e, rng);
        out[{e.sender, e.receiver, e.msg_seq}] = {ok, ok ? ch.delay(e, rng) : -1.0};
      }
      EXPECT_EQ(rng.draws(), 0u) << "local decisions never touch the trial stream";
      return out;
    };
    auto base = fates(evs, 123);
    auto again = fates(evs, 123);
    EXPECT_EQ(base, again) << model_name(mc) << ": same seed, same decisions";
    auto shuffled = evs;
    std::mt19937 g(1);
    std::shuffle(shuffled.begin(), shuffled.end(), g);
    auto reversed = evs;
    std::reverse(reversed.begin(), reversed.end());
    if (std::holds_alternative<GilbertElliottLoss>(mc)) {
      // The chain steps once per decided message of a link: each link's decisions in seq order, the
      // links interleaved in any order (every receiver decides on its own).
      in_seq_order_per_link(shuffled);
      in_seq_order_per_link(reversed);
    }
    EXPECT_EQ(base, fates(shuffled, 123)) << model_name(mc) << ": any arrival order";
    EXPECT_EQ(base, fates(reversed, 123)) << model_name(mc) << ": reverse order";
    // A different seed changes the pattern (the stream is keyed by the seed).
    auto other = fates(evs, 124);
    long diff = 0;
    for (auto& [k, v] : base) diff += other[k].first != v.first;
    EXPECT_GT(diff, 0) << model_name(mc);
  }
}

TEST(NetemModels, SequencedSameSeedSameDecisions) {
  ChannelConfig cc;
  GilbertElliottLoss g;
  g.p_gg = 0.8;
  cc.loss = g;
  auto fates = [&] {
    Channel ch(cc, 4, 77);
    PyRandom rng(77);
    std::vector<int> out;
    for (uint32_t seq = 1; seq < 2000; ++seq)
      for (int r = 1; r < 4; ++r) out.push_back(ch.deliver(ev(0, r, seq), rng));
    return out;
  };
  EXPECT_EQ(fates(), fates());
}

namespace {
Channel schedule_channel(std::vector<ScheduleEvent> events, LossConfig base = IdealLoss{}) {
  ScheduleLoss s;
  s.base = std::make_shared<BaseLossConfig>(to_base(base));
  s.events = std::move(events);
  ChannelConfig cc;
  cc.loss = s;
  return Channel(cc, 4, 0);
}
bool fate(Channel& ch, int s, int r, double t) {
  PyRandom rng(0);
  return ch.deliver(ev(s, r, 1, t), rng);
}
ScheduleEvent partition(double at, std::vector<int> robots) {
  ScheduleEvent e;
  e.kind = ScheduleEvent::Kind::Partition;
  e.at = at;
  e.robots = std::move(robots);
  return e;
}
ScheduleEvent blackout(double at, int robot, double until) {
  ScheduleEvent e;
  e.kind = ScheduleEvent::Kind::Blackout;
  e.at = at;
  e.robot = robot;
  e.until = until;
  return e;
}
ScheduleEvent heal(double at) {
  ScheduleEvent e;
  e.kind = ScheduleEvent::Kind::Heal;
  e.at = at;
  return e;
}
ScheduleEvent set_link(double at, int f, int t, double p, bool both = false) {
  ScheduleEvent e;
  e.kind = ScheduleEvent::Kind::SetLink;
  e.at = at;
  e.from = f;
  e.to = t;
  e.p = p;
  e.both = both;
  return e;
}
}  // namespace

TEST(NetemSchedule, ChangeAppliesAtItsTimeExactly) {
  // Message times are the wake times (e.g. 1.6 s steps); a change at t applies to a message published at t.
  const double t = 1.6 * 3;
  auto ch = schedule_channel({set_link(t, 0, 1, 1.0), heal(2 * t)});
  EXPECT_TRUE(fate(ch, 0, 1, std::nextafter(t, 0.0)));
  EXPECT_FALSE(fate(ch, 0, 1, t)) << "changes apply at t >= change time";
  EXPECT_FALSE(fate(ch, 0, 1, std::nextafter(2 * t, 0.0)));
  EXPECT_TRUE(fate(ch, 0, 1, 2 * t)) << "heal applies at its time too";
  EXPECT_TRUE(fate(ch, 1, 0, t)) << "set_link without both names one direction";
}

TEST(NetemSchedule, PartitionCutsExactlyTheNamedLinks) {
  auto ch = schedule_channel({partition(10.0, {0, 1}), heal(20.0)});
  for (int s = 0; s < 4; ++s)
    for (int r = 0; r < 4; ++r) {
      if (s == r) continue;
      const bool crosses = (s < 2) != (r < 2);
      EXPECT_TRUE(fate(ch, s, r, 9.99)) << s << "->" << r << " before";
      EXPECT_EQ(fate(ch, s, r, 10.0), !crosses) << s << "->" << r << " during";
      EXPECT_EQ(fate(ch, s, r, 19.99), !crosses) << s << "->" << r << " during";
      EXPECT_TRUE(fate(ch, s, r, 20.0)) << s << "->" << r << " healed";
    }
}

TEST(NetemSchedule, BlackoutCutsExactlyOneRobotForItsInterval) {
  auto ch = schedule_channel({blackout(5.0, 2, 8.0)});
  for (int s = 0; s < 4; ++s)
    for (int r = 0; r < 4; ++r) {
      if (s == r) continue;
      const bool touches = s == 2 || r == 2;
      EXPECT_TRUE(fate(ch, s, r, 4.999));
      EXPECT_EQ(fate(ch, s, r, 5.0), !touches);
      EXPECT_EQ(fate(ch, s, r, 7.999), !touches);
      EXPECT_TRUE(fate(ch, s, r, 8.0)) << "the blackout ends at until (exclusive)";
    }
}

TEST(NetemSchedule, OverlappingChangesAndHeal) {
  auto ch = schedule_channel({partition(1.0, {3}), blackout(2.0, 0, 4.0), set_link(3.0, 1, 2, 1.0, true), heal(5.0)});
  EXPECT_FALSE(fate(ch, 3, 1, 1.5));
  EXPECT_TRUE(fate(ch, 0, 1, 1.5));
  EXPECT_FALSE(fate(ch, 0, 1, 2.5));
  EXPECT_FALSE(fate(ch, 3, 1, 2.5)) << "partition still on during the blackout";
  EXPECT_TRUE(fate(ch, 1, 2, 2.5));
  EXPECT_FALSE(fate(ch, 2, 1, 3.5));
  EXPECT_TRUE(fate(ch, 0, 1, 4.0)) << "blackout over";
  EXPECT_FALSE(fate(ch, 1, 3, 4.5));
  for (int s = 0; s < 4; ++s)
    for (int r = 0; r < 4; ++r)
      if (s != r) {
        EXPECT_TRUE(fate(ch, s, r, 5.0));
      }
}

TEST(NetemSchedule, CutLinksDrawNothingAndOthersUseTheBase) {
  auto ch = schedule_channel({partition(1.0, {0})}, BernoulliLoss{0.25});
  PyRandom a(4), b(4);
  for (int i = 0; i < 1000; ++i) {
    EXPECT_FALSE(ch.deliver(ev(0, 1, uint32_t(i), 2.0), a));
    EXPECT_EQ(ch.deliver(ev(1, 2, uint32_t(i), 2.0), a), b.random() >= 0.25);
  }
  EXPECT_EQ(a.draws(), b.draws());
}

TEST(NetemSchedule, BadScheduleIsRejectedByTheModel) {
  EXPECT_THROW(schedule_channel({heal(5.0), heal(4.0)}), std::invalid_argument);
  EXPECT_THROW(schedule_channel({partition(1.0, {7})}), std::invalid_argument);
  EXPECT_THROW(schedule_channel({blackout(3.0, 1, 3.0)}), std::invalid_argument);
}

TEST(NetemDelay, ReferenceJitterAndDrawPattern) {
  ChannelConfig cc;  // 0.04 s +- 0.01 s uniform
  Channel ch(cc, 4, 0);
  PyRandom a(8), b(8);
  for (int i = 0; i < 1000; ++i) {
    double d = ch.delay(ev(0, 1, uint32_t(i)), a);
    EXPECT_EQ(d, std::max(0.0, 0.04 + b.uniform(-0.01, 0.01)));
  }
  EXPECT_EQ(a.draws(), b.draws());
  cc.delay = DelayConfig{DelayKind::Fixed, 0.2, 0.0};
  Channel fixed(cc, 4, 0);
  EXPECT_EQ(fixed.delay(ev(0, 1, 1), a), 0.2);
  cc.delay = DelayConfig{DelayKind::Normal, 0.5, 0.1};
  Channel normal(cc, 4, 0);
  double sum = 0;
  for (int i = 0; i < 100000; ++i) sum += normal.delay(ev(0, 1, uint32_t(i)), a);
  EXPECT_NEAR(sum / 100000, 0.5, kZ999 * 0.1 / std::sqrt(100000.0));
}

TEST(NetemChannel, TracingDoesNotChangeSequencedDraws) {
  ChannelConfig plain;
  plain.loss = BernoulliLoss{0.25};
  ChannelConfig traced = plain;
  traced.trace = true;
  Channel a(plain, 4, 1), b(traced, 4, 1);
  PyRandom ra(1), rb(1);
  for (uint32_t seq = 1; seq < 500; ++seq)
    for (int r = 1; r < 4; ++r) {
      auto e = ev(0, r, seq, seq * 0.5);
      e.category = seq % 5 == 0 ? 1 : 0;  // collision_intent is protected
      const bool prot = a.is_protected(e.category);
      bool da = prot || a.deliver(e, ra), db = prot || b.deliver(e, rb);
      ASSERT_EQ(da, db);
      if (da) {
        ASSERT_EQ(a.delay(e, ra), b.delay(e, rb));
      }
    }
  EXPECT_EQ(ra.draws(), rb.draws());
  long drops = 0, prots = 0;
  for (auto& t : b.trace()) {
    drops += !t.delivered;
    prots += t.is_protected;
    EXPECT_EQ(t.stream_draws, t.is_protected ? 2u : (t.delivered ? 4u : 2u));
  }
  EXPECT_EQ(b.trace().size(), 499u * 3u);
  EXPECT_GT(drops, 0);
  EXPECT_EQ(prots, 99 * 3);
}
