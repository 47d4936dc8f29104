// Tests of `mrtb analyze` on synthetic tables with known answers.
#include "mrtb/analysis/analysis.hpp"
#include "mrtb/analysis/cli.hpp"
#include "mrtb/analysis/stats.hpp"

#include "analysis_test_support.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <set>
#include <sstream>

namespace fs = std::filesystem;
using namespace mrtb::analysis;
using namespace analysis_test;
using ::testing::HasSubstr;
using ::testing::Not;


// --- primitives -------------------------------------------------------------------------------------

TEST(AnalysisStats, UniformBelowIsInRangeAndDeterministic) {
  Rng a(42), b(42);
  std::vector<int> hist(7, 0);
  for (int i = 0; i < 70000; ++i) {
    const auto x = a.below(7);
    ASSERT_EQ(x, b.below(7));
    ASSERT_LT(x, 7u);
    ++hist[x];
  }
  for (int h : hist) EXPECT_NEAR(h, 10000, 500);
  EXPECT_EQ(a.below(1), 0u);
}

TEST(AnalysisStats, SeedDerivationSeparatesStreams) {
  EXPECT_NE(derive_seed(1, "bootstrap/t10"), derive_seed(1, "bootstrap/t5"));
  EXPECT_NE(derive_seed(1, "bootstrap/t10"), derive_seed(2, "bootstrap/t10"));
  EXPECT_EQ(derive_seed(7, "x"), derive_seed(7, "x"));
}

TEST(AnalysisStats, BootstrapCountsSumToNAndChunkingIsInvariant) {
  Rng r1(5), r2(5);
  const Eigen::MatrixXd all = bootstrap_counts(r1, 30, 10);
  Eigen::MatrixXd parts(10, 30);
  parts.topRows(4) = bootstrap_counts(r2, 30, 4);
  parts.bottomRows(6) = bootstrap_counts(r2, 30, 6);
  EXPECT_EQ(all, parts);
  for (int i = 0; i < 10; ++i) EXPECT_DOUBLE_EQ(all.row(i).sum(), 30.0);
}

TEST(AnalysisStats, PercentileType7) {
  EXPECT_DOUBLE_EQ(percentile({1, 2, 3, 4, 5}, 0.5), 3.0);
  EXPECT_DOUBLE_EQ(percentile({1, 2, 3, 4}, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(percentile({10, 0}, 0.25), 2.5);
  EXPECT_DOUBLE_EQ(percentile({1, NAN, 3}, 1.0), 3.0);
  EXPECT_TRUE(std::isnan(percentile({}, 0.5)));
}

TEST(AnalysisStats, TieRuleGoesToSmallerB) {
  Eigen::VectorXd m(5);
  m << 3.0, 2.0, 2.0, 5.0, 2.0;
  EXPECT_EQ(argmin_first(m, {1, 1, 1, 1, 1}), 1);
  EXPECT_EQ(argmin_first(m, {1, 0, 1, 1, 1}), 2);
  EXPECT_EQ(argmin_first(m, {1, 0, 0, 1, 0}), 0);
  EXPECT_EQ(argmin_first(m, {0, 0, 0, 0, 0}), -1);
}

TEST(AnalysisStats, FoldsPartitionTheScenariosIntoNearEqualParts) {
  for (std::size_t n : {300u, 303u, 25u, 10u}) {
    const auto folds = make_folds(n, 10, derive_seed(20261213, "crossfit/t10/1"));
    ASSERT_EQ(folds.size(), 10u);
    std::vector<int> seen(n, 0);
    std::size_t mn = n, mx = 0;
    for (const auto& f : folds) {
      mn = std::min(mn, f.size());
      mx = std::max(mx, f.size());
      for (auto i : f) ++seen[i];
    }
    EXPECT_LE(mx - mn, 1u);
    for (int s : seen) EXPECT_EQ(s, 1);  // each scenario in exactly one held-out fold
    // training part of fold k = the union of the other folds: disjoint from fold k
    for (std::size_t k = 0; k < folds.size(); ++k) {
      std::set<std::size_t> held(folds[k].begin(), folds[k].end());
      for (std::size_t j = 0; j < folds.size(); ++j)
        if (j != k) {
          for (auto i : folds[j]) EXPECT_FALSE(held.count(i));
        }
    }
  }
  EXPECT_EQ(make_folds(300, 10, 1), make_folds(300, 10, 1));
  EXPECT_NE(make_folds(300, 10, 1), make_folds(300, 10, 2));
  EXPECT_THROW(make_folds(5, 10, 1), std::invalid_argument);
}

// --- known answers -----------------------------------------------------------------------------------

TEST(AnalysisKnown, LossReferenceMovesFrom12To2) {
  const Options opt = fast_options();
  const Dataset d = parse(make_csv({{"t10", 50}}, designed), opt);
  const Results r = analyze(d, opt);
  for (const auto& a : kAlgs) {
    EXPECT_EQ(ref(r, "t10", a, kJSum, kIdeal).b_ref, 12);
    EXPECT_EQ(ref(r, "t10", a, kJSum, kLoss).b_ref, 2);
    EXPECT_DOUBLE_EQ(ref(r, "t10", a, kJSum, kIdeal).mean_at_ref, 5 * 70.0);
    EXPECT_DOUBLE_EQ(ref(r, "t10", a, kJSum, kLoss).mean_at_ref, 5 * 100.0);
  }
  int seen = 0;
  for (const auto& t : r.comm_transfer) {
    if (t.objective != kJSum) continue;
    ++seen;
    EXPECT_EQ(t.b_ideal, 12);
    EXPECT_EQ(t.b_loss, 2);
    EXPECT_NEAR(t.r.est, 30.0, 1e-12);  // 100 (130/100 - 1)
    EXPECT_LE(t.r.lo, t.r.est);
    EXPECT_GE(t.r.hi, t.r.est);
    EXPECT_GT(t.r.lo, 25.0);
    // J_max under loss: 130/4 = 32 vs 100/4 = 25 (integer division in the design)
    EXPECT_NEAR(t.jmax_consequence.est, 100.0 * (32.0 / 25.0 - 1.0), 1e-12);
  }
  EXPECT_EQ(seen, 3);
  // Q(B): ideal J_sum at B = 12 is 100 (70/100 - 1) = -30; B = 1 is 0 with a [0, 0] interval.
  for (const auto& q : r.q) {
    if (q.objective != kJSum || q.channel != kIdeal) continue;
    if (q.b == 12) {
      EXPECT_NEAR(q.q.est, -30.0, 1e-12);
    }
    if (q.b == 1) {
      EXPECT_EQ(q.q.est, 0.0);
      EXPECT_EQ(q.q.lo, 0.0);
      EXPECT_EQ(q.q.hi, 0.0);
    }
  }
  // Cross-fitting: every fold selects (12, 2) and evaluates a held-out R of exactly 30 %.
  int cf = 0;
  for (const auto& x : r.crossfit) {
    if (x.analysis != "communication" || x.objective != kJSum) continue;
    ++cf;
    ASSERT_EQ(x.selections.size(), 1u);
    EXPECT_EQ(x.selections.begin()->first, std::make_pair(12, 2));
    EXPECT_EQ(x.selections.begin()->second, opt.reps * opt.folds);
    EXPECT_EQ(x.rep_penalty.size(), static_cast<std::size_t>(opt.reps));
    EXPECT_NEAR(x.mean, 30.0, 1e-9);
  }
  EXPECT_EQ(cf, 3);
}

TEST(AnalysisKnown, ExactTiesGoToTheSmallerB) {
  // Ideal J_sum: equal means at B = 3 and B = 8 (the lowest); loss: all equal -> B = 1.
  auto f = [](const std::string&, const std::string&, int b, bool loss, int id) -> Value {
    const long long noise = id % 3 - 1;
    if (loss) return {90 + noise, 30};
    const long long m = (b == 3 || b == 8) ? 60 : 80 + b;
    return {m + noise, 30 - (b == 5 ? 1 : 0)};
  };
  const Options opt = fast_options();
  const Results r = analyze(parse(make_csv({{"t10", 30}}, f), opt), opt);
  const auto& ri = ref(r, "t10", "PI", kJSum, kIdeal);
  EXPECT_EQ(ri.b_ref, 3);
  EXPECT_EQ(ri.tied, std::vector<int>{8});
  EXPECT_EQ(ref(r, "t10", "PI", kJSum, kLoss).b_ref, 1);
  EXPECT_EQ(ref(r, "t10", "PI", kJMax, kLoss).b_ref, 1);
  EXPECT_EQ(ref(r, "t10", "PI", kJMax, kIdeal).b_ref, 5);
  // The tie rule also holds inside every bootstrap resample and every training part (ties persist).
  EXPECT_DOUBLE_EQ(ri.stability, 1.0);
  for (const auto& x : r.crossfit)
    if (x.analysis == "communication" && x.objective == kJSum) {
      EXPECT_EQ(x.selections.begin()->first, std::make_pair(3, 1));
    }
  // Objective transfer excluding B = 1 chooses over B != 1: J_sum ref 3, J_max ref 5.
  for (const auto& t : r.objective_transfer)
    if (t.allocator == "PI" && t.excl_b1) {
      EXPECT_EQ(t.b_jsum, 3);
      EXPECT_EQ(t.b_jmax, 5);
      EXPECT_NEAR(t.t.est, 100.0 * (30.0 / 29.0 - 1.0), 1e-12);
    }
}

// R's second interval re-selects both references in every resample. With a clear design the choice never
// changes, so it equals the fixed-reference interval; with two B close under loss the choice flips between
// resamples: the fixed-reference interval crosses 0 while the re-selected one stays >= 0 and is wider above.
TEST(AnalysisKnown, ReselectedRIntervalCarriesTheChoiceOfTheReference) {
  const Options opt = fast_options();
  const Results clear = analyze(parse(make_csv({{"t10", 50}}, designed), opt), opt);
  for (const auto& t : clear.comm_transfer) {
    if (t.objective != kJSum) continue;
    EXPECT_EQ(t.r_reselected.est, t.r.est);
    EXPECT_NEAR(t.r_reselected.lo, t.r.lo, 1e-9);
    EXPECT_NEAR(t.r_reselected.hi, t.r.hi, 1e-9);
  }
  // Loss: B = 2 and B = 3 within noise of each other (means 100 and 100.5), ideal reference B = 12.
  auto close = [](const std::string&, const std::string&, int b, bool loss, int id) -> Value {
    const long long noise = (id * 7919) % 11 - 5;
    const long long m = loss ? (b == 2 ? 200 : b == 3 ? 201 : 260) : (b == 12 ? 140 : 200);
    return {m + noise, 50};
  };
  const Results r = analyze(parse(make_csv({{"t10", 40}}, close), opt), opt);
  int seen = 0;
  for (const auto& t : r.comm_transfer) {
    if (t.objective != kJSum) continue;
    ++seen;
    EXPECT_EQ(t.r_reselected.est, t.r.est);
    EXPECT_GE(t.r_reselected.lo, 0.0) << t.allocator;
    EXPECT_GE(t.r_reselected.hi, t.r_reselected.lo) << t.allocator;
  }
  EXPECT_EQ(seen, 3);
  // The same 40 scenarios with B_ideal = 2 against B_loss in {2, 3}: the fixed reference gives R = 0 with a
  // [0, 0] interval when both choices coincide, the re-selected one a positive upper end.
  auto tie = [](const std::string&, const std::string&, int b, bool loss, int id) -> Value {
    const long long noise = (id * 7919) % 11 - 5;
    const long long m = loss ? (b == 2 ? 200 : b == 3 ? 201 : 260) : (b == 2 ? 140 : 200);
    return {m + (b == 3 ? -noise : noise), 50};
  };
  const Results rt = analyze(parse(make_csv({{"t10", 40}}, tie), opt), opt);
  for (const auto& t : rt.comm_transfer) {
    if (t.objective != kJSum) continue;
    EXPECT_EQ(t.b_ideal, 2);
    EXPECT_EQ(t.b_loss, 2);
    EXPECT_EQ(t.r.lo, 0.0);
    EXPECT_EQ(t.r.hi, 0.0);
    EXPECT_EQ(t.r_reselected.lo, 0.0);
    EXPECT_GT(t.r_reselected.hi, 0.0) << t.allocator;
  }
}

TEST(AnalysisKnown, BootstrapIntervalCoversTheTrueRatioAbout95Percent) {
  // y1 ~ N(100, 15), y2 = 0.9 y1 + N(0, 6): true mean ratio 0.9, Q = -10 %.
  const std::size_t n = 80;
  const int datasets = 300;
  Options opt = fast_options();
  opt.resamples = 999;
  opt.reps = 1;
  opt.folds = 2;
  std::mt19937_64 gen(12345);
  std::normal_distribution<double> z(0.0, 1.0);  // data generation only; the analysis does not use it
  int covered = 0;
  for (int k = 0; k < datasets; ++k) {
    Dataset d;
    d.source = "synthetic";
    d.allocators = {"X"};
    d.bs = {1, 2};
    d.ideal_label = "ideal";
    d.loss_label = "loss";
    SetData s;
    s.name = "t10";
    for (std::size_t i = 0; i < n; ++i) s.ids.push_back(static_cast<long long>(i));
    s.y = Eigen::MatrixXd::Ones(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(d.ncols()));
    for (std::size_t i = 0; i < n; ++i) {
      const double y1 = 100.0 + 15.0 * z(gen);
      const double y2 = 0.9 * y1 + 6.0 * z(gen);
      s.y(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(d.col(0, kIdeal, kJSum, 0))) = y1;
      s.y(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(d.col(0, kIdeal, kJSum, 1))) = y2;
    }
    d.sets.push_back(std::move(s));
    opt.seed = 1000 + static_cast<std::uint64_t>(k);
    const Results r = analyze(d, opt);
    for (const auto& q : r.q)
      if (q.objective == kJSum && q.channel == kIdeal && q.b == 2) covered += (q.q.lo <= -10.0 && -10.0 <= q.q.hi);
  }
  const double coverage = static_cast<double>(covered) / datasets;
  EXPECT_GT(coverage, 0.90) << coverage;
  EXPECT_LT(coverage, 0.985) << coverage;
}

TEST(AnalysisKnown, LeaveOneOutCrossfitIsComputedOnceAndSaidSo) {
  // 10 scenarios in 10 folds: every repetition would be the same leave-one-out split.
  Options opt = fast_options();
  opt.reps = 50;
  const Dataset d = parse(make_csv({{"t10", 10}}, designed), opt);
  const Results r = analyze(d, opt);
  ASSERT_FALSE(r.crossfit.empty());
  for (const auto& x : r.crossfit) {
    EXPECT_EQ(x.reps, 1);
    EXPECT_EQ(x.rep_penalty.size(), 1u);
  }
  std::string all;
  for (const auto& w : r.warnings) all += w + "\n";
  EXPECT_THAT(all, HasSubstr("10 scenarios in as many folds is leave-one-out"));
  EXPECT_THAT(all, HasSubstr("computed once (1 repetition, not 50)"));
  // 11 scenarios: repetitions differ, all 50 run, no such warning
  const Results r11 = analyze(parse(make_csv({{"t10", 11}}, designed), opt), opt);
  EXPECT_EQ(r11.crossfit.front().reps, 50);
  EXPECT_EQ(r11.crossfit.front().rep_penalty.size(), 50u);
  for (const auto& w : r11.warnings) EXPECT_THAT(w, Not(HasSubstr("leave-one-out")));
}

TEST(AnalysisKnown, CrossfitUsesWholeScenariosPerFold) {
  // Recompute repetition 1 of the communication cross-fitting by hand from make_folds and compare.
  auto f = [](const std::string&, const std::string& a, int b, bool loss, int id) -> Value {
    std::mt19937_64 g(static_cast<std::uint64_t>(id * 1000 + b * 10 + loss) + a.size());
    const long long noise = static_cast<long long>(g() % 21) - 10;
    return {(loss ? 90 + 2 * b : 100 - b) + noise + (id % 7) * 3, 25 + b + noise / 4};
  };
  Options opt = fast_options();
  opt.reps = 2;
  const Dataset d = parse(make_csv({{"t10", 47}}, f), opt);
  const Results r = analyze(d, opt);
  const SetData& s = d.sets[0];
  const auto folds = make_folds(s.n(), opt.folds, derive_seed(opt.seed, "crossfit/t10/1"));
  const std::size_t a = 1;  // PI
  const int o = kJSum;
  double sum = 0.0;
  for (std::size_t k = 0; k < folds.size(); ++k) {
    std::set<std::size_t> held(folds[k].begin(), folds[k].end());
    auto mean_over = [&](bool training, int c, std::size_t b) {
      double t = 0.0;
      int cnt = 0;
      for (std::size_t i = 0; i < s.n(); ++i)
        if (held.count(i) != static_cast<std::size_t>(training)) {
          t += s.y(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(d.col(a, c, o, b)));
          ++cnt;
        }
      return t / cnt;
    };
    std::size_t bi = 0, bl = 0;
    for (std::size_t b = 1; b < d.nb(); ++b) {
      if (mean_over(true, kIdeal, b) < mean_over(true, kIdeal, bi)) bi = b;
      if (mean_over(true, kLoss, b) < mean_over(true, kLoss, bl)) bl = b;
    }
    sum += 100.0 * (mean_over(false, kLoss, bi) / mean_over(false, kLoss, bl) - 1.0);
  }
  for (const auto& x : r.crossfit)
    if (x.allocator == "PI" && x.analysis == "communication" && x.objective == o) {
      EXPECT_NEAR(x.rep_penalty[0], sum / 10.0, 1e-9);
      int total = 0;
      for (const auto& [_, c] : x.selections) total += c;
      EXPECT_EQ(total, opt.reps * opt.folds);
    }
}

TEST(AnalysisKnown, SensitivitySetReferenceMovement) {
  auto f = [](const std::string& set, const std::string& a, int b, bool loss, int id) -> Value {
    Value v = designed(set, a, b, loss, id);
    if (set == "t5" && !loss && b == 3) v.jsum -= 200;  // t5: ideal J_sum reference moves to 3
    return v;
  };
  const Options opt = fast_options();
  const Dataset d = parse(make_csv({{"t10", 40}, {"t5", 25}, {"t20", 25}}, f), opt);
  ASSERT_EQ(d.sets.size(), 3u);
  EXPECT_EQ(d.sets[1].name, "t5");
  EXPECT_EQ(d.sets[2].name, "t20");
  const Results r = analyze(d, opt);
  const auto& m = ref(r, "t5", "HIPC", kJSum, kIdeal);
  EXPECT_EQ(m.b_ref, 3);
  EXPECT_EQ(m.primary_b_ref, 12);
  EXPECT_TRUE(m.moved);
  EXPECT_FALSE(ref(r, "t20", "HIPC", kJSum, kIdeal).moved);
  EXPECT_FALSE(ref(r, "t5", "HIPC", kJSum, kLoss).moved);
}

// --- bad input -----------------------------------------------------------------------------------------

TEST(AnalysisInput, MissingColumn) {
  std::string csv = make_csv({{"t10", 5}}, designed);
  const auto pos = csv.find("max_robot_steps");
  csv.replace(pos, std::string("max_robot_steps").size(), "max_steps");
  EXPECT_THAT(error_of(csv), HasSubstr("missing required column(s): max_robot_steps"));
}

TEST(AnalysisInput, MissingConditionNamesSetAllocatorBAndChannel) {
  const std::string csv = make_csv({{"t10", 5}}, designed, [](auto&, const std::string& a, int b, bool loss, int) {
    return a == "PI" && b == 8 && loss;
  });
  const std::string e = error_of(csv);
  EXPECT_THAT(e, HasSubstr("scenario set 't10'"));
  EXPECT_THAT(e, HasSubstr("allocator PI, B = 8, channel bernoulli_0.25"));
}

TEST(AnalysisInput, UnpairedScenarioIsNamed) {
  const std::string csv = make_csv({{"t10", 10}}, designed, [](auto&, const std::string& a, int b, bool loss, int id) {
    return a == "HIPC" && b == 3 && !loss && id == 7;
  });
  const std::string e = error_of(csv);
  EXPECT_THAT(e, HasSubstr("scenario id 7"));
  EXPECT_THAT(e, HasSubstr("allocator HIPC, B = 3, channel ideal"));
}

TEST(AnalysisInput, MissingBaseline) {
  const std::string csv = make_csv({{"t10", 5}}, designed, {}, {2, 3, 5});
  EXPECT_THAT(error_of(csv), HasSubstr("missing the B = 1 baseline"));
}

TEST(AnalysisInput, MissingPrimarySetAndChannel) {
  Options opt = fast_options();
  opt.primary_set = "t99";
  opt.primary_set_named = true;
  EXPECT_THAT(error_of(make_csv({{"t10", 5}}, designed), opt), HasSubstr("primary scenario set 't99' is absent"));
  opt = fast_options();
  opt.loss_channel = "ge_075";
  EXPECT_THAT(error_of(make_csv({{"t10", 5}}, designed), opt), HasSubstr("no usable rows with channel 'ge_075'"));
}

TEST(AnalysisInput, BadNumberDuplicateRowAndRaggedRow) {
  std::string csv = make_csv({{"t10", 5}}, designed);
  std::string bad = csv;
  bad.replace(bad.find(",ok\n") - 4, 1, "x");  // corrupt a Gini value of the first data row
  EXPECT_THAT(error_of(bad), HasSubstr("line 2"));
  const auto first_row_end = csv.find('\n', csv.find('\n') + 1);
  const std::string first_row = csv.substr(csv.find('\n') + 1, first_row_end - csv.find('\n'));
  EXPECT_THAT(error_of(csv + first_row), HasSubstr("duplicate row"));
  EXPECT_THAT(error_of(csv + "t10,PI,1\n"), HasSubstr("fields, header has"));
}

TEST(AnalysisInput, StatusOtherChannelsAndAbsentSensitivitySetAreWarnings) {
  std::string csv = make_csv({{"t10", 12}, {"t5", 10}}, designed);
  // rows of another channel are ignored with a warning
  csv += "t10,PI,1,ge_075,0.75,0,1,1,x,0,0,ok\n";
  Options opt = fast_options();
  opt.sensitivity_sets_named = true;  // as `--sensitivity-sets t5,t20`
  const Dataset d = parse(csv, opt);
  std::string all;
  for (const auto& w : d.warnings) all += w + "\n";
  EXPECT_THAT(all, HasSubstr("channel 'ge_075'"));
  EXPECT_THAT(all, HasSubstr("sensitivity scenario set 't20' is absent"));
  EXPECT_EQ(d.sets.size(), 2u);
  // the study's default names are not requirements: no warning about a set the user did not ask for
  for (const auto& w : parse(csv, fast_options()).warnings) EXPECT_THAT(w, Not(HasSubstr("is absent"))) << w;
  // a failed run: excluded by status, then its scenario is unpaired -> error that says why
  std::string failed = make_csv({{"t10", 6}}, designed);
  const auto p = failed.find(",ok\n");
  failed.replace(p, 4, ",timeout\n");
  const std::string e = error_of(failed);
  EXPECT_THAT(e, HasSubstr("scenario id 0"));
  EXPECT_THAT(e, HasSubstr("excluded by status"));
}

TEST(AnalysisInput, AnySetNameAnalysesWithTheFirstSetAsPrimary) {
  // A campaign whose scenario sets are not the study's t10/t5/t20: the first set is the primary one.
  const Dataset d = parse(make_csv({{"g", 6}, {"h", 5}}, designed), fast_options());
  ASSERT_EQ(d.sets.size(), 2u);
  EXPECT_EQ(d.sets[0].name, "g");
  EXPECT_EQ(d.sets[1].name, "h");
  EXPECT_TRUE(d.warnings.empty());
}

TEST(AnalysisInput, QuotedFieldsAndCrlf) {
  std::string csv = make_csv({{"t10", 5}}, designed);
  std::string crlf;
  for (char c : csv) {
    if (c == '\n') crlf += '\r';
    crlf += c;
  }
  const Options opt = fast_options();
  const Dataset d = parse(crlf, opt);
  EXPECT_EQ(d.stats.rows_used, 3u * 6u * 2u * 5u);
  EXPECT_EQ(d.sets[0].n(), 5u);
}

// The two-channel outputs equal, byte for byte, the stored ones (orchestrator/analysis/test/data/two_channel/
// expected): written first by the build before channel sweeps existed, so the sweep code cannot change the
// study's outputs; rewritten only when an output changes on purpose (the re-selected R interval, the
// figures' legends and value labels), by `mrtb analyze . --out expected --resamples 300 --reps 3 --folds 4
// --gnuplot /nonexistent/gnuplot --sensitivity-sets t5,t20` in that folder, with the diff read line by
// line (analysis_seconds masked).
TEST(AnalysisSweep, TwoChannelOutputsAreByteIdenticalToThePreSweepBuild) {
  const fs::path dir = fs::path(MRTB_SOURCE_DIR) / "orchestrator/analysis/test/data/two_channel";
  TempDir tmp;
  Options opt = fast_options();
  opt.resamples = 300;
  opt.reps = 3;
  opt.folds = 4;
  opt.figures = true;
  opt.gnuplot = "/nonexistent/gnuplot";
  opt.results_dir = ".";
  opt.out_dir = tmp.path / "out";
  // That build warned about absent study sets unasked; today that takes `--sensitivity-sets t5,t20`.
  opt.sensitivity_sets_named = true;
  for (const bool explicit_channels : {false, true}) {
    SCOPED_TRACE(explicit_channels ? "--channels ideal,bernoulli_0.25" : "default channels");
    if (explicit_channels) opt.channels = {"ideal", "bernoulli_0.25"};
    std::ifstream in(dir / "system_performance.csv");
    const Dataset d = parse_dataset(in, "./system_performance.csv", opt);
    Results r = analyze(d, opt);
    write_outputs(d, r, opt);
    std::set<std::string> want, got;
    for (const auto& e : fs::directory_iterator(dir / "expected")) want.insert(e.path().filename().string());
    for (const auto& e : fs::directory_iterator(opt.out_dir)) got.insert(e.path().filename().string());
    EXPECT_EQ(got.erase(mrtb::kFolderMarkerFile), 1u);  // the analysis folder's own marker
    EXPECT_EQ(want, got);
    for (const auto& f : want) {
      std::string a = slurp(dir / "expected" / f), b = slurp(opt.out_dir / f);
      if (f == "run_info.csv") {
        const auto p = b.find("analysis_seconds,");
        ASSERT_NE(p, std::string::npos);
        b = b.substr(0, p) + "analysis_seconds,IGNORED" + b.substr(b.find('\n', p));
      }
      EXPECT_TRUE(a == b) << f << " differs from the pre-sweep build's output";
    }
  }
}

TEST(AnalysisInput, DropUnpairedRemovesTheScenarioFromEveryCondition) {
  Options opt = fast_options();
  const auto skip = [](const std::string&, const std::string& a, int b, bool loss, int id) {
    return a == "PI" && b == 3 && loss && id == 7;  // e.g. a run that failed
  };
  const std::string csv = make_csv({{"t10", 20}}, designed, skip);
  EXPECT_THAT(error_of(csv, opt), HasSubstr("unpaired scenarios"));
  opt.drop_unpaired = true;
  const Dataset d = parse(csv, opt);
  ASSERT_EQ(d.sets[0].n(), 19u);
  EXPECT_EQ(std::count(d.sets[0].ids.begin(), d.sets[0].ids.end(), 7LL), 0);
  bool warned = false;
  for (const auto& w : d.warnings) warned = warned || w.find("dropped 1 scenario(s)") != std::string::npos;
  EXPECT_TRUE(warned);
}
