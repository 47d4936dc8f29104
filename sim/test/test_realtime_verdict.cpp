// The real-time verdict (docs/testbed.md "Real time: the verdict"): each criterion at its bound, just
// over it, and where it does not apply. (Suite TrialVerdict: the sanitizer preset leaves out test names
// matching "Realtime", which are the DDS real-time tests.)
#include <gtest/gtest.h>

#include <algorithm>

#include "mrtb/sim/trial.hpp"

using namespace mrtb;

namespace {
// A trial at scale 0.1 whose shortest step interval is 0.2 s (20 ms wall: timer bound 2 ms) and whose
// smallest emulated delay is 0.03 s (3 ms wall: latency bound 1.5 ms); 1000 samples delivered.
RealtimeFigures figures() {
  RealtimeFigures f;
  f.scale = 0.1;
  f.min_interval_s = 0.2;
  f.min_delay_s = 0.03;
  f.delivered_samples = 1000;
  f.lateness_ms_p99 = 0.5;
  f.latency_ms_p99 = 0.3;
  f.late_samples = 0;
  return f;
}
const RealtimeCheck& check(const RealtimeVerdict& v, const std::string& key) {
  for (auto& c : v.checks)
    if (key == c.key) return c;
  throw std::runtime_error("no check " + key);
}
}  // namespace

TEST(TrialVerdict, AQuietTrialHoldsWithTheBoundsStated) {
  const RealtimeVerdict v = realtime_verdict(figures());
  EXPECT_TRUE(v.held);
  EXPECT_STREQ(v.name(), "held");
  EXPECT_EQ(v.reason(), "");
  ASSERT_EQ(v.checks.size(), 3u);
  EXPECT_NEAR(check(v, "timer").bound, 2.0, 1e-12);     // 10 % of 20 ms
  EXPECT_NEAR(check(v, "late").bound, 1.0, 1e-12);      // 1 % of the delivered samples
  EXPECT_NEAR(check(v, "latency").bound, 1.5, 1e-12);   // 50 % of 3 ms
  EXPECT_STREQ(v.worst().key, "timer");                 // 0.5 / 2 is the largest ratio
}

TEST(TrialVerdict, TimerLatenessAtTheBoundHoldsAndJustOverMisses) {
  RealtimeFigures f = figures();
  f.lateness_ms_p99 = 2.0;
  EXPECT_TRUE(realtime_verdict(f).held);
  f.lateness_ms_p99 = 2.001;
  const RealtimeVerdict v = realtime_verdict(f);
  EXPECT_FALSE(v.held);
  EXPECT_STREQ(v.name(), "missed");
  EXPECT_FALSE(check(v, "timer").held());
  EXPECT_TRUE(check(v, "late").held());
  EXPECT_TRUE(check(v, "latency").held());
  EXPECT_EQ(v.reason(), "timer lateness p99 2.001 ms > bound 2 ms");
  // The same lateness holds at a ten times slower clock (the bound scales with the interval in wall time).
  f.scale = 1.0;
  EXPECT_TRUE(realtime_verdict(f).held);
}

TEST(TrialVerdict, LateSamplesAtOnePercentHoldAndOneMoreMisses) {
  RealtimeFigures f = figures();
  f.late_samples = 10;  // 10 of 1000 = 1 %
  EXPECT_TRUE(realtime_verdict(f).held);
  f.late_samples = 11;
  const RealtimeVerdict v = realtime_verdict(f);
  EXPECT_FALSE(v.held);
  EXPECT_NEAR(check(v, "late").value, 1.1, 1e-12);
  EXPECT_EQ(v.reason(), "late samples 1.1 % > bound 1 %");
  // Late samples with none delivered are all late; none of either is none late.
  f.delivered_samples = 0;
  f.late_samples = 3;
  EXPECT_FALSE(realtime_verdict(f).held);
  f.late_samples = 0;
  EXPECT_TRUE(realtime_verdict(f).held);
}

TEST(TrialVerdict, DdsLatencyAgainstHalfTheSmallestDelay) {
  RealtimeFigures f = figures();
  f.latency_ms_p99 = 1.5;
  EXPECT_TRUE(realtime_verdict(f).held);
  f.latency_ms_p99 = 1.51;
  const RealtimeVerdict v = realtime_verdict(f);
  EXPECT_FALSE(v.held);
  EXPECT_EQ(v.reason(), "DDS latency p99 1.51 ms > bound 1.5 ms");
}

TEST(TrialVerdict, WithoutAnEmulatedDelayTheLatencyBoundIsOffAndLateSamplesStillJudge) {
  RealtimeFigures f = figures();
  f.min_delay_s = 0;
  f.latency_ms_p99 = 50;  // no share of a zero delay to judge it against
  f.late_samples = 10;    // late past the tolerance: 1 %, at the bound
  RealtimeVerdict v = realtime_verdict(f);
  EXPECT_TRUE(v.held);
  EXPECT_TRUE(check(v, "late").applies);
  EXPECT_FALSE(check(v, "latency").applies);
  f.late_samples = 11;
  v = realtime_verdict(f);
  EXPECT_FALSE(v.held);
  EXPECT_EQ(v.reason(), "late samples 1.1 % > bound 1 %");
  f.late_samples = 0;
  f.lateness_ms_p99 = 2.5;
  v = realtime_verdict(f);
  EXPECT_FALSE(v.held);
  EXPECT_EQ(v.reason(), "timer lateness p99 2.5 ms > bound 2 ms");
}

// The late tolerance: the timer criterion's share of the shortest step interval, in wall ms at the scale.
TEST(TrialVerdict, LateToleranceIsTheTimerShareOfTheShortestInterval) {
  RealtimeFigures f = figures();  // 0.2 s shortest interval at scale 0.1: 20 ms wall
  EXPECT_NEAR(f.late_tolerance_ms(), 2.0, 1e-12);
  f.scale = 1.0;
  EXPECT_NEAR(f.late_tolerance_ms(), 20.0, 1e-12);
  EXPECT_EQ(RealtimeFigures::kLateToleranceFraction, RealtimeFigures::kKeepUpFraction);
}

// Delivery per link: every directed link listed in (s, r) order, late counted only past the tolerance
// (a sample exactly at it is on time), lateness quantiles in wall ms, achieved delay = emulated +
// the lateness when positive (a sample that came early is held until due).
TEST(TrialVerdict, LinkDeliveriesPerLinkWithTheTolerance) {
  const double scale = 0.5, tol_ms = 0.01 * scale * 1e3;  // 5 ms wall = 0.01 simulated s
  std::vector<DeliverySample> v;
  // Link 0 -> 1: 100 samples, delay 0.04, lateness -0.0205 .. +0.0785 simulated s in steps of 0.001.
  auto lat = [](int k) { return -0.0205 + 0.001 * k; };
  for (int k = 0; k < 100; ++k) v.push_back({0, 1, 0.04, lat(k)});
  // Link 2 -> 0: two samples, one exactly at the tolerance (on time), one just past it (late).
  v.push_back({2, 0, 0.0, 0.01});
  v.push_back({2, 0, 0.0, 0.0101});
  v.push_back({1, 1, 0.04, 5.0});  // not a link (sender = receiver): ignored
  v.push_back({3, 0, 0.04, 5.0});  // sender out of range: ignored
  const auto links = link_deliveries(v, 3, scale, tol_ms);
  ASSERT_EQ(links.size(), 6u);
  const std::vector<std::pair<int, int>> order{{0, 1}, {0, 2}, {1, 0}, {1, 2}, {2, 0}, {2, 1}};
  for (size_t k = 0; k < links.size(); ++k) {
    EXPECT_EQ(links[k].sender, order[k].first) << k;
    EXPECT_EQ(links[k].receiver, order[k].second) << k;
  }
  const LinkDelivery& a = links[0];
  EXPECT_EQ(a.samples, 100);
  // Late past 0.01 s: lateness > 0.01 for k >= 31: 69 samples.
  EXPECT_EQ(a.late, 69);
  EXPECT_NEAR(a.lateness_ms_p50, lat(50) * scale * 1e3, 1e-9);  // nearest rank of 99 * 0.5
  EXPECT_NEAR(a.lateness_ms_p99, lat(98) * scale * 1e3, 1e-9);
  EXPECT_NEAR(a.lateness_ms_max, lat(99) * scale * 1e3, 1e-9);
  EXPECT_NEAR(a.emulated_delay_s_mean, 0.04, 1e-12);
  // Achieved: 0.04 for the 21 samples with lateness < 0 (k = 0..20), 0.04 + lateness for the rest.
  double sum = 0;
  for (int k = 0; k < 100; ++k) sum += 0.04 + std::max(0.0, lat(k));
  EXPECT_NEAR(a.achieved_delay_s_mean, sum / 100, 1e-12);
  EXPECT_GT(a.achieved_delay_s_mean, 0.04);
  EXPECT_NEAR(a.achieved_delay_s_max, 0.04 + lat(99), 1e-12);
  const LinkDelivery& c = links[4];
  EXPECT_EQ(c.samples, 2);
  EXPECT_EQ(c.late, 1);
  EXPECT_NEAR(c.achieved_delay_s_max, 0.0101, 1e-12);
  for (size_t k : {1u, 2u, 3u, 5u}) {
    EXPECT_EQ(links[k].samples, 0) << k;
    EXPECT_EQ(links[k].late, 0) << k;
    EXPECT_EQ(links[k].lateness_ms_max, 0.0) << k;
  }
  // The worst link is the one with the largest lateness p99 among those that delivered.
  RealtimeFigures f;
  EXPECT_EQ(f.worst_link(), nullptr);
  f.links = links;
  ASSERT_NE(f.worst_link(), nullptr);
  EXPECT_EQ(f.worst_link()->sender, 0);
  EXPECT_EQ(f.worst_link()->receiver, 1);
  // No robots, no links; no samples, every link listed empty.
  EXPECT_TRUE(link_deliveries(v, 0, scale, tol_ms).empty());
  EXPECT_EQ(link_deliveries({}, 4, scale, tol_ms).size(), 12u);
}

TEST(TrialVerdict, EveryFailedCriterionIsNamedAndTheWorstIsTheLargestRatio) {
  RealtimeFigures f = figures();
  f.lateness_ms_p99 = 4;  // 2x
  f.late_samples = 50;    // 5x
  f.latency_ms_p99 = 3;   // 2x
  const RealtimeVerdict v = realtime_verdict(f);
  EXPECT_FALSE(v.held);
  EXPECT_EQ(v.reason(),
            "timer lateness p99 4 ms > bound 2 ms; late samples 5 % > bound 1 %; DDS latency p99 3 ms > bound 1.5 ms");
  EXPECT_STREQ(v.worst().key, "late");
  // The reason reads back (how a campaign counts its trials from the tables).
  const auto m = parse_realtime_reason(v.reason());
  ASSERT_EQ(m.size(), 3u);
  EXPECT_EQ(m[0].name, "timer lateness p99");
  EXPECT_EQ(m[0].value, 4);
  EXPECT_EQ(m[0].bound, 2);
  EXPECT_EQ(m[1].name, "late samples");
  EXPECT_EQ(m[1].value, 5);
  EXPECT_EQ(m[2].name, "DDS latency p99");
  EXPECT_EQ(m[2].bound, 1.5);
  EXPECT_TRUE(parse_realtime_reason("").empty());
  EXPECT_TRUE(parse_realtime_reason("no numbers here").empty());
}

TEST(TrialVerdict, SmallestEmulatedDelayPerModel) {
  netem::DelayConfig d;
  d.kind = netem::DelayKind::Uniform;
  d.mean_s = 0.04;
  d.jitter_s = 0.01;
  EXPECT_NEAR(smallest_emulated_delay(d), 0.03, 1e-15);
  d.jitter_s = 0.05;
  EXPECT_EQ(smallest_emulated_delay(d), 0.0);  // floored at 0
  d.kind = netem::DelayKind::Fixed;
  EXPECT_EQ(smallest_emulated_delay(d), 0.04);
  d.kind = netem::DelayKind::Normal;
  EXPECT_EQ(smallest_emulated_delay(d), 0.0);  // any small delay can be drawn
  d.jitter_s = 0;
  EXPECT_EQ(smallest_emulated_delay(d), 0.04);
}

TEST(TrialVerdict, PolicyFailTurnsOnlyAMissedOkTrialIntoAnError) {
  TrialOutcome o;
  EXPECT_FALSE(fail_missed_realtime(o));  // virtual time: no figures
  o.realtime = figures();
  EXPECT_FALSE(fail_missed_realtime(o));  // held
  EXPECT_EQ(o.status, TrialStatus::Completed);
  o.realtime->lateness_ms_p99 = 3;
  EXPECT_TRUE(fail_missed_realtime(o));
  EXPECT_EQ(o.status, TrialStatus::Error);
  EXPECT_EQ(o.error, "realtime missed (testbed.realtime_policy: fail): timer lateness p99 3 ms > bound 2 ms");
  TrialOutcome cap;
  cap.status = TrialStatus::EventCap;
  cap.realtime = o.realtime;
  EXPECT_FALSE(fail_missed_realtime(cap));  // a trial that failed already keeps its own status
  EXPECT_EQ(cap.status, TrialStatus::EventCap);
  RealtimePolicy p = RealtimePolicy::Record;
  EXPECT_EQ(parse_realtime_policy("retry", p), "");
  EXPECT_EQ(p, RealtimePolicy::Retry);
  EXPECT_NE(parse_realtime_policy("sometimes", p), "");
}

TEST(TrialVerdict, SummaryCountsTrialsAndNamesTheWorstMiss) {
  RealtimeSummary s;
  s.add("trial 0", "", "");  // virtual time: not counted
  s.add("trial 1", "held", "");
  s.add("trial 2", "missed", "timer lateness p99 4 ms > bound 2 ms");
  s.add("trial 3", "missed", "timer lateness p99 3 ms > bound 2 ms; late samples 9 % > bound 1 %");
  EXPECT_EQ(s.trials, 3);
  EXPECT_EQ(s.held, 1);
  EXPECT_EQ(s.line("record"),
            "realtime: 1 of 3 trials held (policy record); missed on: timer lateness p99 2, late samples 1; worst: "
            "trial 3: late samples 9 % > bound 1 %");
}
