// The real-time verdict (docs/testbed.md "Real time: the verdict"): each criterion at its bound, just
// over it, and where it does not apply. (Suite TrialVerdict: the sanitizer preset leaves out test names
// matching "Realtime", which are the DDS real-time tests.)
#include <gtest/gtest.h>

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

TEST(TrialVerdict, WithoutAnEmulatedDelayOnlyTheTimerJudges) {
  RealtimeFigures f = figures();
  f.min_delay_s = 0;
  f.late_samples = 1000;  // every sample is late when the delay is 0 (DDS takes some time)
  f.latency_ms_p99 = 50;
  RealtimeVerdict v = realtime_verdict(f);
  EXPECT_TRUE(v.held);
  EXPECT_FALSE(check(v, "late").applies);
  EXPECT_FALSE(check(v, "latency").applies);
  f.lateness_ms_p99 = 2.5;
  v = realtime_verdict(f);
  EXPECT_FALSE(v.held);
  EXPECT_EQ(v.reason(), "timer lateness p99 2.5 ms > bound 2 ms");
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
