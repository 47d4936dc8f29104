// Clocks side by side: a designed table of a campaign with a clocks factor (virtual rows `LABEL`,
// real-time rows `LABEL@realtime_x0.1` with their `realtime` verdict) compared per scenario.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <unistd.h>

#include "analysis_test_support.hpp"

using namespace analysis_test;

namespace {

const std::vector<int> kClockB = {1, 3, 12};
const double kIdealCurve[] = {100, 90, 80};  // reference 12
const double kLossCurve[] = {120, 100, 110};  // reference 3: moves from 12 to 3 under loss
const double kPiRealLoss[] = {110, 105, 100};  // PI in real time: reference 12 under loss too

// J_sum of a row; ACBBA in real time is virtual + 5 steps on every scenario, PI's loss curve changes.
long long jsum(const std::string& alg, std::size_t bi, bool loss, bool realtime, int id) {
  const double e = 1.0 + 0.1 * (id % 5);
  const double* curve = loss ? (realtime && alg == "PI" ? kPiRealLoss : kLossCurve) : kIdealCurve;
  return std::llround(curve[bi] * e) + (realtime && alg == "ACBBA" ? 5 : 0);
}

// The table: virtual rows (clock virtual, no verdict), then real-time rows (verdict held, one missed).
std::string clock_csv(int n, bool with_realtime = true, bool one_missed = true) {
  std::ostringstream o;
  o << "scenario_set,algorithm,bundle_length,channel,trial_id,total_team_steps,max_robot_steps,"
       "workload_gini_targets_found,workload_gini_steps,status,clock,realtime\n";
  for (bool rt : {false, true}) {
    if (rt && !with_realtime) continue;
    for (const std::string a : {"ACBBA", "PI"})
      for (std::size_t bi = 0; bi < kClockB.size(); ++bi)
        for (bool loss : {false, true})
          for (int id = 0; id < n; ++id) {
            const long long js = jsum(a, bi, loss, rt, id);
            const bool missed = one_missed && rt && a == "ACBBA" && bi == 1 && !loss && id == 7;
            o << "t10," << a << ',' << kClockB[bi] << ',' << (loss ? "bernoulli_0.25" : "ideal")
              << (rt ? "@realtime_x0.1" : "") << ',' << id << ',' << js << ',' << js / 4 << ",0.1,0.2,ok,"
              << (rt ? "realtime," : "virtual,") << (rt ? (missed ? "missed" : "held") : "") << "\n";
          }
  }
  return o.str();
}

struct Tmp {
  fs::path p;
  Tmp() {
    // A new private folder under TMPDIR (mkdtemp: never one another user planted).
    std::string t = (fs::temp_directory_path() / "mrtb-clocks-test-XXXXXX").string();
    p = ::mkdtemp(t.data());
  }
  ~Tmp() {
    std::error_code ec;
    fs::remove_all(p, ec);
  }
};

Options clock_options(const fs::path& dir) {
  Options o = fast_options();
  o.results_dir = dir;
  o.folds = 4;
  return o;
}

Results analysed(const fs::path& dir, const std::string& csv, const Options& o) {
  std::ofstream(dir / "system_performance.csv") << csv;
  const Dataset d = load_dataset(o);
  Results r = analyze(d, o);
  compare_clocks(d, o, r);
  return r;
}

const ClockFinding* find(const ClockComparison& c, const std::string& a, const std::string& kind, int o, int ch) {
  for (const auto& f : c.findings)
    if (f.allocator == a && f.kind == kind && f.objective == o && f.channel == ch) return &f;
  return nullptr;
}

bool same_value(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

const ClockRow* row(const ClockComparison& c, const std::string& a, int o, int ch, int b) {
  for (const auto& x : c.rows)
    if (x.allocator == a && x.objective == o && x.channel == ch && x.b == b) return &x;
  return nullptr;
}

}  // namespace

TEST(AnalysisClocks, BothClocksSideBySideWithVerdicts) {
  Tmp t;
  const Results r = analysed(t.p, clock_csv(20), clock_options(t.p));
  ASSERT_EQ(r.clocks.size(), 1u);
  const ClockComparison& c = r.clocks[0];
  EXPECT_EQ(c.clock, "realtime_x0.1");
  // The missed trial (ACBBA's) is left out and counted; its scenario leaves ACBBA's comparison
  // (pairing), not PI's: each allocator is compared on its own scenarios.
  EXPECT_EQ(c.missed_excluded, 1u);
  ASSERT_EQ(c.scenarios.size(), 2u);
  EXPECT_EQ(c.scenarios[0].allocator, "ACBBA");
  EXPECT_EQ(c.scenarios[0].n, 19u);
  EXPECT_EQ(c.scenarios[1].allocator, "PI");
  EXPECT_EQ(c.scenarios[1].n, 20u);
  ASSERT_EQ(c.notes.size(), 1u);
  EXPECT_EQ(c.notes[0].rfind("ACBBA: ", 0), 0u) << c.notes[0];
  EXPECT_NE(c.notes[0].find("ids 7"), std::string::npos) << c.notes[0];
  // PI's figures are those of the table without the missed ACBBA row (the same 20 scenarios).
  const Results all = analysed(t.p, clock_csv(20, true, false), clock_options(t.p));
  auto pi_findings = [](const ClockComparison& cc) {
    std::vector<const ClockFinding*> v;
    for (const auto& f : cc.findings)
      if (f.allocator == "PI") v.push_back(&f);
    return v;
  };
  const auto p1 = pi_findings(c), p2 = pi_findings(all.clocks[0]);
  ASSERT_EQ(p1.size(), p2.size());
  ASSERT_FALSE(p1.empty());
  for (std::size_t i = 0; i < p1.size(); ++i) {
    EXPECT_EQ(p1[i]->verdict, p2[i]->verdict);
    EXPECT_TRUE(same_value(p1[i]->diff.lo, p2[i]->diff.lo) && same_value(p1[i]->diff.hi, p2[i]->diff.hi) &&
                same_value(p1[i]->agreement, p2[i]->agreement))
        << p1[i]->verdict;
  }
  // ACBBA: real time = virtual + 5 on every scenario, so the paired difference is 5 in every resample.
  const ClockRow* x = row(c, "ACBBA", kJSum, kIdeal, 3);
  ASSERT_NE(x, nullptr);
  EXPECT_DOUBLE_EQ(x->diff.est, 5.0);
  EXPECT_DOUBLE_EQ(x->diff.lo, 5.0);
  EXPECT_DOUBLE_EQ(x->diff.hi, 5.0);
  EXPECT_DOUBLE_EQ(x->mean_realtime - x->mean_virtual, 5.0);
  // PI: the same virtual rows as ACBBA, real time identical under ideal: difference 0, Q equal.
  const ClockRow* p = row(c, "PI", kJSum, kIdeal, 12);
  ASSERT_NE(p, nullptr);
  EXPECT_DOUBLE_EQ(p->diff.est, 0.0);
  EXPECT_NEAR(p->q_virtual.est, -20.0, 1e-9);
  EXPECT_NEAR(p->q_realtime.est, -20.0, 1e-9);
  EXPECT_NEAR(p->q_diff.est, 0.0, 1e-9);
  // Verdicts.
  const ClockFinding* ma = find(c, "ACBBA", "reference_moves", kJSum, kLoss);
  ASSERT_NE(ma, nullptr);
  EXPECT_EQ(ma->verdict, "ACBBA J_sum: B_ref moves from 12 to 3 under bernoulli_0.25 in both clocks");
  const ClockFinding* mp = find(c, "PI", "reference_moves", kJSum, kLoss);
  ASSERT_NE(mp, nullptr);
  EXPECT_EQ(mp->verdict, "PI J_sum: B_ref moves from 12 to 3 under bernoulli_0.25 only in virtual time (real time: 12 "
                         "under both)");
  const ClockFinding* rp = find(c, "PI", "reference", kJSum, kLoss);
  ASSERT_NE(rp, nullptr);
  EXPECT_EQ(rp->virtual_value, 3);
  EXPECT_EQ(rp->realtime_value, 12);
  const ClockFinding* md = find(c, "ACBBA", "mean_difference", kJSum, kIdeal);
  ASSERT_NE(md, nullptr);
  EXPECT_NE(md->verdict.find("excludes 0 at B = 1 (+5.00), 3 (+5.00), 12 (+5.00)"), std::string::npos) << md->verdict;
  const ClockFinding* mdp = find(c, "PI", "mean_difference", kJSum, kIdeal);
  ASSERT_NE(mdp, nullptr);
  EXPECT_NE(mdp->verdict.find("includes 0 at every B"), std::string::npos) << mdp->verdict;
  // Transfer cost under loss: PI keeps the ideal reference 12 in real time at no cost (R = 0), while
  // virtual time pays 100 (110/100 - 1) = 10 %.
  const ClockFinding* tp = find(c, "PI", "communication_transfer", kJSum, kLoss);
  ASSERT_NE(tp, nullptr);
  EXPECT_NEAR(tp->virtual_value, 10.0, 1e-9);
  EXPECT_NEAR(tp->realtime_value, 0.0, 1e-9);
  EXPECT_NEAR(tp->diff.est, -10.0, 1e-9);
  EXPECT_NE(tp->verdict.find("the clocks differ"), std::string::npos) << tp->verdict;
}

TEST(AnalysisClocks, KeepMissedKeepsTheTrialAndTheMainAnalysisIsTheVirtualHalf) {
  Tmp t;
  Options o = clock_options(t.p);
  o.keep_missed = true;
  const Results keep = analysed(t.p, clock_csv(20), o);
  ASSERT_EQ(keep.clocks.size(), 1u);
  EXPECT_EQ(keep.clocks[0].missed_excluded, 0u);
  EXPECT_EQ(keep.clocks[0].scenarios[0].n, 20u);
  EXPECT_TRUE(keep.clocks[0].notes.empty());
  // The main analysis of a table with both clocks is the analysis of its virtual rows alone.
  const Results both = analysed(t.p, clock_csv(20), clock_options(t.p));
  const Results virt = analysed(t.p, clock_csv(20, false), clock_options(t.p));
  EXPECT_TRUE(virt.clocks.empty());
  ASSERT_EQ(both.q.size(), virt.q.size());
  for (std::size_t i = 0; i < both.q.size(); ++i) {
    EXPECT_EQ(both.q[i].mean, virt.q[i].mean);
    EXPECT_EQ(both.q[i].q.lo, virt.q[i].q.lo);
  }
  // --no-clocks: no comparison.
  Options off = clock_options(t.p);
  off.clocks = false;
  EXPECT_TRUE(analysed(t.p, clock_csv(20), off).clocks.empty());
}

TEST(AnalysisClocks, AnalysingTheRealTimeHalfLeavesMissedTrialsOut) {
  Tmp t;
  std::ofstream(t.p / "system_performance.csv") << clock_csv(20);
  Options o = clock_options(t.p);
  o.ideal_channel = "ideal@realtime_x0.1";
  o.loss_channel = "bernoulli_0.25@realtime_x0.1";
  try {
    load_dataset(o);
    FAIL() << "a missed trial left a scenario unpaired";
  } catch (const AnalysisInputError& e) {
    EXPECT_NE(std::string(e.what()).find("scenario id 7 absent from allocator ACBBA, B = 3, channel "
                                         "ideal@realtime_x0.1 (its trial missed real time)"),
              std::string::npos)
        << e.what();
  }
  o.keep_missed = true;
  EXPECT_EQ(load_dataset(o).sets[0].n(), 20u);
}

TEST(AnalysisClocks, OutputsHoldTheCrossClockTablesTheSectionAndTheFigure) {
  Tmp t;
  std::ofstream(t.p / "system_performance.csv") << clock_csv(20);
  Options o = clock_options(t.p);
  o.figures = access("/usr/bin/gnuplot", X_OK) == 0;
  run_analysis(o);
  const fs::path out = t.p / "analysis";
  std::ifstream cc(out / "clocks_conditions.csv");
  std::string head;
  std::getline(cc, head);
  EXPECT_EQ(head.rfind("set,clock,allocator,objective,channel,B,n,mean_virtual,mean_realtime,diff,", 0), 0u) << head;
  std::size_t lines = 0;
  for (std::string l; std::getline(cc, l);) ++lines;
  EXPECT_EQ(lines, 2u * 2 * 2 * 3);  // allocators x objectives x channels x B
  std::ifstream rep(out / "report.md");
  const std::string report((std::istreambuf_iterator<char>(rep)), std::istreambuf_iterator<char>());
  EXPECT_NE(report.find("## 9. Clocks side by side: virtual time and real time (`realtime_x0.1`)"), std::string::npos);
  EXPECT_NE(report.find("* ACBBA J_sum: B_ref moves from 12 to 3 under bernoulli_0.25 in both clocks"),
            std::string::npos);
  EXPECT_NE(report.find("real-time trials that missed real time: 1 left out"), std::string::npos);
  EXPECT_TRUE(fs::exists(out / "clocks_findings.csv"));
  std::ifstream cx(out / "clocks_crossfit.csv");
  std::getline(cx, head);
  EXPECT_EQ(head, "set,clock,allocator,analysis,objective,channel,reps,folds,penalty_virtual,penalty_virtual_lo,"
                  "penalty_virtual_hi,penalty_realtime,penalty_realtime_lo,penalty_realtime_hi,diff,diff_lo,diff_hi");
  lines = 0;
  for (std::string l; std::getline(cx, l);) ++lines;
  EXPECT_EQ(lines, 2u * 4);  // allocators x (J_sum, J_max under loss, T, T excluding B = 1)
  EXPECT_NE(report.find("### Cross-fitting per clock"), std::string::npos);
  EXPECT_NE(report.find("* ACBBA: J_max consequence of the J_sum references under bernoulli_0.25 = "),
            std::string::npos);
  if (o.figures) {
    // The figure is shown in the clocks' section, not among the study figures.
    EXPECT_NE(report.find("![Q(B) per clock](fig_clocks_q_curves.png)"), std::string::npos);
    EXPECT_EQ(report.find("![references](fig_references.png)"), report.rfind("![references](fig_references.png)"));
    EXPECT_TRUE(fs::exists(out / "fig_clocks_q_curves.png"));
    EXPECT_TRUE(fs::exists(out / "fig_clocks_q_curves.svg"));
  }
}

// The J_max consequence and the cross-fitting of each clock are those of the main analysis of that
// clock's rows alone: the same means, and the same folds (section 4's stream) on the same scenarios.
TEST(AnalysisClocks, JmaxConsequenceAndCrossFittingPerClockAreEachClocksOwnAnalysis) {
  Tmp t;
  Options o = clock_options(t.p);
  o.keep_missed = true;  // every scenario under both clocks: the halves and the comparison hold the same 20
  const Results both = analysed(t.p, clock_csv(20), o);
  ASSERT_EQ(both.clocks.size(), 1u);
  const ClockComparison& c = both.clocks[0];
  Options rt = o;
  rt.ideal_channel = "ideal@realtime_x0.1";
  rt.loss_channel = "bernoulli_0.25@realtime_x0.1";
  const Results real = analyze(load_dataset(rt), rt);
  auto comm = [](const Results& r, const std::string& a, int obj) -> const CommTransferRow* {
    for (const auto& x : r.comm_transfer)
      if (x.allocator == a && x.objective == obj && x.channel == kLoss) return &x;
    return nullptr;
  };
  auto cf = [](const Results& r, const std::string& a, const std::string& an, int obj) -> const CrossfitRow* {
    for (const auto& x : r.crossfit)
      if (x.allocator == a && x.analysis == an && (an != "communication" || x.objective == obj)) return &x;
    return nullptr;
  };
  for (const std::string a : {"ACBBA", "PI"}) {
    const ClockFinding* j = find(c, a, "jmax_consequence", kJSum, kLoss);
    ASSERT_NE(j, nullptr) << a;
    ASSERT_NE(comm(both, a, kJSum), nullptr);
    ASSERT_NE(comm(real, a, kJSum), nullptr);
    EXPECT_DOUBLE_EQ(j->virtual_value, comm(both, a, kJSum)->jmax_consequence.est) << a;
    EXPECT_DOUBLE_EQ(j->realtime_value, comm(real, a, kJSum)->jmax_consequence.est) << a;
    EXPECT_NE(j->verdict.find(a + ": J_max consequence of the J_sum references under bernoulli_0.25 = "),
              std::string::npos)
        << j->verdict;
    EXPECT_EQ(find(c, a, "jmax_consequence", kJMax, kLoss), nullptr);  // J_max's own: R itself
  }
  // PI keeps B = 12 in real time under loss (R = 0, J_max consequence 0); virtual time moves to 3.
  EXPECT_DOUBLE_EQ(find(c, "PI", "jmax_consequence", kJSum, kLoss)->realtime_value, 0.0);
  EXPECT_GT(find(c, "PI", "jmax_consequence", kJSum, kLoss)->virtual_value, 0.0);

  // Cross-fitting: per allocator J_sum and J_max under the lossy channel, T and T excluding B = 1.
  ASSERT_EQ(c.crossfit.size(), 2u * 4);
  for (const auto& y : c.crossfit) {
    const int obj = y.analysis == "communication" ? y.objective : -1;
    const CrossfitRow* v = cf(both, y.allocator, y.analysis, obj);
    const CrossfitRow* r = cf(real, y.allocator, y.analysis, obj);
    ASSERT_NE(v, nullptr);
    ASSERT_NE(r, nullptr);
    EXPECT_EQ(y.reps, 5);
    EXPECT_EQ(y.folds, 4);
    EXPECT_DOUBLE_EQ(y.virtual_penalty.est, v->mean) << y.allocator << " " << y.analysis;
    EXPECT_DOUBLE_EQ(y.virtual_penalty.lo, v->lo);
    EXPECT_DOUBLE_EQ(y.virtual_penalty.hi, v->hi);
    EXPECT_DOUBLE_EQ(y.realtime_penalty.est, r->mean) << y.allocator << " " << y.analysis;
    EXPECT_DOUBLE_EQ(y.realtime_penalty.lo, r->lo);
    EXPECT_DOUBLE_EQ(y.realtime_penalty.hi, r->hi);
    EXPECT_NEAR(y.diff.est, r->mean - v->mean, 1e-9);
    EXPECT_LE(y.diff.lo, y.diff.est);
    EXPECT_GE(y.diff.hi, y.diff.est);
  }
  // PI's real-time loss curve is lowest at B = 12 in every scenario, as its ideal curve: the held-out R is 0.
  bool seen = false;
  for (const auto& y : c.crossfit)
    if (y.allocator == "PI" && y.analysis == "communication" && y.objective == kJSum) {
      seen = true;
      EXPECT_DOUBLE_EQ(y.realtime_penalty.est, 0.0);
      EXPECT_GT(y.virtual_penalty.est, 0.0);
    }
  EXPECT_TRUE(seen);
  // Too few scenarios for the folds: said, and the rest of the comparison stands.
  Options few = clock_options(t.p);
  few.folds = 30;
  const Results r30 = analysed(t.p, clock_csv(20), few);
  ASSERT_EQ(r30.clocks.size(), 1u);
  EXPECT_TRUE(r30.clocks[0].crossfit.empty());
  bool said = false;
  for (const auto& n : r30.clocks[0].notes) said = said || n.find("cross-fitting per clock skipped") != std::string::npos;
  EXPECT_TRUE(said);
  EXPECT_NE(find(r30.clocks[0], "ACBBA", "jmax_consequence", kJSum, kLoss), nullptr);
}
