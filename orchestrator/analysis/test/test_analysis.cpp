// Tests of `mrtb analyze` on synthetic tables with known answers.
#include "mrtb/analysis/analysis.hpp"
#include "mrtb/analysis/cli.hpp"
#include "mrtb/analysis/stats.hpp"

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
using ::testing::HasSubstr;
using ::testing::Not;

namespace {

const std::vector<int> kB = {1, 2, 3, 5, 8, 12};
const std::vector<std::string> kAlgs = {"ACBBA", "PI", "HIPC"};

struct Value {
  long long jsum, jmax;
};
using ValueFn = std::function<Value(const std::string& set, const std::string& alg, int b, bool loss, int id)>;
using SkipFn = std::function<bool(const std::string& set, const std::string& alg, int b, bool loss, int id)>;

// A system_performance table: extra unknown columns (one quoted, with ',' and ';'), a status column.
std::string make_csv(const std::vector<std::pair<std::string, int>>& sets, const ValueFn& f, const SkipFn& skip = {},
                     const std::vector<int>& bs = kB, const std::vector<std::string>& algs = kAlgs) {
  std::ostringstream o;
  o << "scenario_set,algorithm,bundle_length,channel,comm_level,trial_id,total_team_steps,max_robot_steps,"
       "messages_sent_by_topic,workload_gini_targets_found,workload_gini_steps,status\n";
  for (const auto& [set, n] : sets)
    for (const auto& a : algs)
      for (int b : bs)
        for (bool loss : {false, true})
          for (int id = 0; id < n; ++id) {
            if (skip && skip(set, a, b, loss, id)) continue;
            const Value v = f(set, a, b, loss, id);
            o << set << ',' << a << ',' << b << ',' << (loss ? "bernoulli_0.25" : "ideal") << ','
              << (loss ? "0.25" : "1.0") << ',' << id << ',' << v.jsum << ',' << v.jmax << ','
              << "\"alloc:3;pos:7, quoted\"" << ',' << 0.01 * ((id + b) % 7) << ',' << 0.02 * ((id * 3 + b) % 5)
              << ",ok\n";
          }
  return o.str();
}

Options fast_options() {
  Options o;
  o.resamples = 400;
  o.reps = 5;
  o.folds = 10;
  o.quiet = true;
  o.figures = false;
  return o;
}

Dataset parse(const std::string& csv, const Options& opt) {
  std::istringstream in(csv);
  return parse_dataset(in, "system_performance.csv", opt);
}

std::string error_of(const std::string& csv, const Options& opt = fast_options()) {
  try {
    parse(csv, opt);
  } catch (const AnalysisInputError& e) {
    return e.what();
  }
  return "<no error>";
}

// Ideal J_sum decreasing in B (reference 12); under loss the lowest mean is at B = 2.
const double kIdealMean[] = {100, 90, 85, 80, 75, 70};
const double kLossMean[] = {120, 100, 105, 110, 115, 130};
Value designed(const std::string&, const std::string&, int b, bool loss, int id) {
  const std::size_t bi = static_cast<std::size_t>(std::find(kB.begin(), kB.end(), b) - kB.begin());
  // Multiplicative scenario effect (5 + noise), mean 5 over each block of 5 ids: every ratio of two
  // conditions' means is the same on any subset of scenarios (exact held-out values in cross-fitting).
  const long long scen = 5 + id % 5 - 2;
  const long long base = static_cast<long long>(loss ? kLossMean[bi] : kIdealMean[bi]);
  return {base * scen, (base / 4) * scen};
}

const ReferenceRow& ref(const Results& r, const std::string& set, const std::string& a, int o, int c) {
  for (const auto& x : r.references)
    if (x.set == set && x.allocator == a && x.objective == o && x.channel == c) return x;
  throw std::runtime_error("no reference row");
}

struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() /
           ("mrtb_analysis_test_" + std::to_string(getpid()) + "_" + std::to_string(counter()++));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  static int& counter() {
    static int c = 0;
    return c;
  }
};

std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

}  // namespace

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

// --- end to end -----------------------------------------------------------------------------------------

TEST(AnalysisEndToEnd, TheReportIsTitledFromTheCampaign) {
  TempDir tmp;
  std::ofstream(tmp.path / "system_performance.csv") << make_csv({{"t10", 12}}, designed);
  Options opt = fast_options();
  opt.results_dir = tmp.path;
  run_analysis(opt);
  EXPECT_EQ(slurp(tmp.path / "analysis" / "report.md").rfind("# Horizon-study analysis\n", 0), 0u)
      << "a bare table (no manifest) keeps the generic title";
  std::ofstream(tmp.path / "manifest.yaml") << "campaign: my-study\ncomplete: true\n";
  run_analysis(opt);
  EXPECT_EQ(slurp(tmp.path / "analysis" / "report.md").rfind("# Bundle-length analysis of campaign `my-study`\n", 0),
            0u)
      << slurp(tmp.path / "analysis" / "report.md").substr(0, 200);
}

TEST(AnalysisEndToEnd, WritesOutputsAtomicallyAndDeterministically) {
  TempDir tmp;
  {
    std::ofstream f(tmp.path / "system_performance.csv");
    f << make_csv({{"t10", 30}, {"t5", 10}}, designed);
  }
  Options opt = fast_options();
  opt.results_dir = tmp.path;
  opt.gnuplot = "/nonexistent/gnuplot";
  opt.figures = true;
  run_analysis(opt);
  const fs::path out = tmp.path / "analysis";
  for (const char* f :
       {"report.md", "q_values.csv", "references.csv", "objective_transfer.csv", "communication_transfer.csv",
        "crossfit_summary.csv", "crossfit_selections.csv", "crossfit_penalties.csv", "workload_gini.csv",
        "run_info.csv", "fig_q_curves.gp", "fig_q_curves.dat", "fig_references.gp", "fig_references.dat"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  EXPECT_FALSE(fs::exists(out / "fig_q_curves.png"));
  const std::string rep = slurp(out / "report.md");
  EXPECT_THAT(rep, HasSubstr("gnuplot not found"));
  EXPECT_THAT(rep, Not(HasSubstr("is absent")));
  EXPECT_THAT(rep, HasSubstr("| sensitivity sets analysed | t5"));
  EXPECT_THAT(rep, HasSubstr("## 4. Communication transfer"));
  const std::string q1 = slurp(out / "q_values.csv"), c1 = slurp(out / "crossfit_penalties.csv"),
                    g1 = slurp(out / "workload_gini.csv");
  // second run replaces the folder, same numbers; no temporary folders left behind
  run_analysis(opt);
  EXPECT_EQ(q1, slurp(out / "q_values.csv"));
  EXPECT_EQ(c1, slurp(out / "crossfit_penalties.csv"));
  EXPECT_TRUE(g1 == slurp(out / "workload_gini.csv"));
  for (const auto& e : fs::directory_iterator(tmp.path))
    EXPECT_TRUE(e.path().filename() == "analysis" || e.path().filename() == "system_performance.csv") << e.path();
  // the designed data is degenerate (every resample gives the estimate): another seed keeps q_values
  opt.seed = 1;
  opt.out_dir = tmp.path / "other";
  run_analysis(opt);
  EXPECT_TRUE(q1 == slurp(tmp.path / "other" / "q_values.csv"));
  EXPECT_FALSE(g1 == slurp(tmp.path / "other" / "workload_gini.csv"));
}

// Bootstrap intervals depend on the seed when the data vary between scenarios: another seed gives
// other intervals, the same seed the same ones.
TEST(AnalysisEndToEnd, AnotherSeedGivesOtherIntervals) {
  TempDir tmp;
  auto noisy = [](const std::string& set, const std::string& a, int b, bool loss, int id) {
    Value v = designed(set, a, b, loss, id);
    const long long wobble = (id * 7919 + b * 104729 + (loss ? 31 : 0)) % 23;  // deterministic, uneven
    return Value{v.jsum + wobble * 3, v.jmax + wobble};
  };
  {
    std::ofstream f(tmp.path / "system_performance.csv");
    f << make_csv({{"t10", 30}}, noisy);
  }
  Options opt = fast_options();
  opt.results_dir = tmp.path;
  opt.gnuplot = "/nonexistent/gnuplot";
  auto q_of = [&](uint64_t seed, const char* dir) {
    opt.seed = seed;
    opt.out_dir = tmp.path / dir;
    run_analysis(opt);
    return slurp(tmp.path / dir / "q_values.csv");
  };
  const std::string a = q_of(0, "a"), again = q_of(0, "again"), other = q_of(1, "other");
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(a, again);
  EXPECT_NE(a, other);
}

TEST(AnalysisEndToEnd, DrawsFiguresWithGnuplot) {
  ASSERT_EQ(access("/usr/bin/gnuplot", X_OK), 0)
      << "no /usr/bin/gnuplot (scripts/install-deps.sh installs gnuplot-nox)";
  TempDir tmp;
  {
    std::ofstream f(tmp.path / "system_performance.csv");
    f << make_csv({{"t10", 20}}, designed);
  }
  Options opt = fast_options();
  opt.results_dir = tmp.path;
  opt.out_dir = tmp.path / "out";
  opt.figures = true;
  const Results r = run_analysis(opt);
  for (const char* f : {"fig_q_curves.png", "fig_q_curves.svg", "fig_references.png", "fig_references.svg"}) {
    EXPECT_TRUE(fs::exists(opt.out_dir / f)) << f;
    if (fs::exists(opt.out_dir / f)) {
      EXPECT_GT(fs::file_size(opt.out_dir / f), 1000u) << f;
    }
  }
  for (const auto& w : r.warnings) EXPECT_THAT(w, ::testing::Not(HasSubstr("figure"))) << w;
}

TEST(AnalysisCli, ParsesOptionsAndThrowsOnBadInput) {
  TempDir tmp;
  {
    std::ofstream f(tmp.path / "system_performance.csv");
    f << make_csv({{"t10", 12}}, designed);
  }
  {
    CLI::App app("mrtb");
    add_analyze_command(app);
    const std::string out = (tmp.path / "cli_out").string();
    app.parse("analyze " + tmp.path.string() + " --out " + out +
                  " --resamples 100 --reps 2 --folds 4 --seed 7 --no-figures --quiet",
              false);
    EXPECT_TRUE(fs::exists(fs::path(out) / "report.md"));
    EXPECT_FALSE(fs::exists(fs::path(out) / "fig_q_curves.gp"));
    EXPECT_THAT(slurp(fs::path(out) / "run_info.csv"), HasSubstr("folds,4"));
  }
  {
    CLI::App app("mrtb");
    add_analyze_command(app);
    EXPECT_THROW(app.parse("analyze " + (tmp.path / "nope").string() + " --quiet", false), AnalysisInputError);
  }
  {
    CLI::App app("mrtb");
    add_analyze_command(app);
    EXPECT_THROW(app.parse("analyze " + tmp.path.string() + " --loss-channel ge_075 --quiet", false),
                 AnalysisInputError);
  }
}

// --- the shared study data (oracle): the stored per-trial rows reproduce the section 14.1 means -------

TEST(AnalysisOracle, StoredStudyRowsGiveTheStudyMeansAndReferences) {
  const fs::path src = fs::path(MRTB_SOURCE_DIR) / "data" / "reference" / "reference_horizon_trials.csv";
  ASSERT_TRUE(fs::exists(src)) << "no " << src;
  // Convert the reference runner's table (comm_model column, no scenario_set) to system_performance.
  std::ifstream in(src);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  {
    std::stringstream ss(line);
    std::string f;
    while (std::getline(ss, f, ',')) header.push_back(f);
  }
  auto idx = [&](const std::string& name) {
    return static_cast<std::size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  const std::size_t ia = idx("algorithm"), ib = idx("bundle_length"), im = idx("comm_model"), it = idx("trial_id"),
                    is = idx("total_team_steps"), ix = idx("max_robot_steps");
  std::ostringstream o;
  o << "scenario_set,algorithm,bundle_length,channel,trial_id,total_team_steps,max_robot_steps,"
       "workload_gini_targets_found,workload_gini_steps\n";
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string x;
    while (std::getline(ss, x, ',')) f.push_back(x);
    o << "t10," << f[ia] << ',' << f[ib] << ',' << (f[im] == "ideal" ? "ideal" : "bernoulli_0.25") << ',' << f[it]
      << ',' << f[is] << ',' << f[ix] << ",0,0\n";
  }
  Options opt = fast_options();
  opt.resamples = 200;
  opt.reps = 2;
  const Dataset d = parse(o.str(), opt);
  ASSERT_EQ(d.sets[0].n(), 300u);
  const Results r = analyze(d, opt);
  struct Expect {
    const char* alg;
    int b, channel;
    double jsum, jmax;
  };
  const Expect table[] = {{"ACBBA", 1, kIdeal, 81.06, 23.49}, {"ACBBA", 12, kLoss, 108.33, 33.07},
                          {"PI", 5, kIdeal, 63.03, 33.35},    {"PI", 2, kLoss, 102.70, 29.51},
                          {"HIPC", 12, kIdeal, 52.49, 38.12}, {"HIPC", 8, kLoss, 62.58, 35.07}};
  for (const auto& e : table)
    for (const auto& q : r.q)
      if (q.allocator == e.alg && q.b == e.b && q.channel == e.channel) {
        EXPECT_NEAR(q.mean, q.objective == kJSum ? e.jsum : e.jmax, 0.0051) << e.alg << " B=" << e.b;
      }
  EXPECT_EQ(ref(r, "t10", "ACBBA", kJSum, kIdeal).b_ref, 12);
  EXPECT_EQ(ref(r, "t10", "ACBBA", kJSum, kLoss).b_ref, 2);
  EXPECT_EQ(ref(r, "t10", "PI", kJSum, kLoss).b_ref, 2);
  EXPECT_EQ(ref(r, "t10", "HIPC", kJSum, kLoss).b_ref, 12);
}

// --- channel sweeps ----------------------------------------------------------------------------------

namespace {

// Four channels of increasing severity; J_sum = J_max = base(c, B) x scenario effect (+ noise).
// Lowest means: c0 B = 12, c1 B = 12 (R = 0), c2 B = 5 (R = 100 (81/79 - 1) = 2.5 %), c3 B = 2
// (R = 100 (110/70 - 1) = 57 %): the reference moves at severity 0.2, R exceeds 5 % at 0.3.
const double kSweepMean[4][6] = {
    {100, 90, 85, 80, 75, 70}, {100, 90, 85, 80, 75, 72}, {100, 85, 80, 79, 80, 81}, {100, 70, 75, 85, 95, 110}};
const char* kSweepLabel[4] = {"clean", "lossy_a", "lossy_b", "lossy_c"};

std::string sweep_csv(int n, bool noise, int channels = 4) {
  std::ostringstream o;
  o << "scenario_set,algorithm,bundle_length,channel,trial_id,total_team_steps,max_robot_steps,"
       "workload_gini_targets_found,workload_gini_steps\n";
  std::mt19937 gen(5);
  for (const auto& a : kAlgs)
    for (std::size_t bi = 0; bi < kB.size(); ++bi)
      for (int c = 0; c < channels; ++c)
        for (int id = 0; id < n; ++id) {
          const long long scen = 5 + id % 5 - 2;
          long long v = static_cast<long long>(kSweepMean[c][bi]) * scen;
          if (noise) v += static_cast<long long>(gen() % 5) - 2;
          o << "t10," << a << ',' << kB[bi] << ',' << kSweepLabel[c] << ',' << id << ',' << v << ',' << v
            << ",0.1,0.2\n";
        }
  return o.str();
}

Options sweep_options(int channels = 4) {
  Options o = fast_options();
  o.channels.clear();
  const char* sev[] = {"0", "0.1", "0.2", "0.3"};
  for (int c = 0; c < channels; ++c) o.channels.push_back(std::string(kSweepLabel[c]) + "=" + sev[c]);
  return o;
}

const CrossoverRow& crossover(const Results& r, const std::string& a, int o, const std::string& kind) {
  for (const auto& x : r.crossover)
    if (x.allocator == a && x.objective == o && x.kind == kind) return x;
  throw std::runtime_error("no crossover row");
}

}  // namespace

TEST(AnalysisSweep, DesignedCrossoverIsRecovered) {
  for (bool noise : {false, true}) {
    SCOPED_TRACE(noise ? "with noise" : "exact");
    const Options opt = sweep_options();
    const Dataset d = parse(sweep_csv(100, noise), opt);
    ASSERT_EQ(d.nch(), 4);
    ASSERT_TRUE(d.sweep());
    const Results r = analyze(d, opt);
    for (const auto& a : kAlgs)
      for (int o : {kJSum, kJMax}) {
        EXPECT_EQ(ref(r, "t10", a, o, 0).b_ref, 12);
        EXPECT_EQ(ref(r, "t10", a, o, 1).b_ref, 12);
        EXPECT_EQ(ref(r, "t10", a, o, 2).b_ref, 5);
        EXPECT_EQ(ref(r, "t10", a, o, 3).b_ref, 2);
        const auto& mv = crossover(r, a, o, "reference_moves");
        EXPECT_EQ(mv.channel, 2);
        EXPECT_DOUBLE_EQ(mv.level, 0.2);
        EXPECT_LE(mv.lo, 0.2);
        EXPECT_GE(mv.hi, 0.2);
        const auto& rt = crossover(r, a, o, "R_above_threshold");
        EXPECT_EQ(rt.channel, 3);
        EXPECT_DOUBLE_EQ(rt.level, 0.3);
        EXPECT_DOUBLE_EQ(rt.threshold_pct, 5.0);
        if (!noise) {  // multiplicative scenario effect: every resample selects the same references
          EXPECT_DOUBLE_EQ(mv.lo, 0.2);
          EXPECT_DOUBLE_EQ(mv.hi, 0.2);
          EXPECT_DOUBLE_EQ(mv.reached_share, 1.0);
          EXPECT_DOUBLE_EQ(mv.level_share[2], 1.0);
          EXPECT_DOUBLE_EQ(rt.lo, 0.3);
          EXPECT_DOUBLE_EQ(rt.hi, 0.3);
        }
      }
    // R per lossy channel, with the reference channel's B = 12
    for (const auto& t : r.comm_transfer) {
      EXPECT_EQ(t.b_ideal, 12);
      if (noise) continue;
      const double expect = t.channel == 1   ? 0.0
                            : t.channel == 2 ? 100.0 * (81.0 / 79.0 - 1.0)
                                             : 100.0 * (110.0 / 70.0 - 1.0);
      EXPECT_NEAR(t.r.est, expect, 1e-9) << t.channel;
    }
    EXPECT_EQ(r.comm_transfer.size(), kAlgs.size() * 2 * 3);
    // cross-fitting: one communication row per (objective, lossy channel) and allocator
    std::size_t comm = 0;
    for (const auto& x : r.crossfit) comm += x.analysis == "communication";
    EXPECT_EQ(comm, kAlgs.size() * 2 * 3);
  }
  // Without the most severe channel the 5 % threshold is never crossed.
  const Options opt3 = sweep_options(3);
  const Results r3 = analyze(parse(sweep_csv(40, false, 3), opt3), opt3);
  const auto& rt = crossover(r3, "PI", kJSum, "R_above_threshold");
  EXPECT_EQ(rt.channel, -1);
  EXPECT_TRUE(std::isnan(rt.level));
  EXPECT_TRUE(std::isnan(rt.lo));
  EXPECT_DOUBLE_EQ(rt.reached_share, 0.0);
  // A higher threshold moves the second crossover away; a lower one (2 %) brings it to 0.2.
  Options low = sweep_options();
  low.crossover_threshold_pct = 2.0;
  const Results rl = analyze(parse(sweep_csv(40, false), low), low);
  EXPECT_DOUBLE_EQ(crossover(rl, "HIPC", kJMax, "R_above_threshold").level, 0.2);
}

TEST(AnalysisSweep, ChannelListIsValidated) {
  Options o = sweep_options();
  o.channels = {"clean=0", "lossy_a"};
  EXPECT_THAT(error_of(sweep_csv(10, false), o), HasSubstr("declare a severity for every channel"));
  o.channels = {"clean=0", "lossy_a=0.2", "lossy_b=0.1"};
  EXPECT_THAT(error_of(sweep_csv(10, false), o), HasSubstr("severities must increase"));
  o.channels = {"clean=0", "lossy_a=x"};
  EXPECT_THAT(error_of(sweep_csv(10, false), o), HasSubstr("is not a number"));
  o.channels = {"clean", "clean"};
  EXPECT_THAT(error_of(sweep_csv(10, false), o), HasSubstr("listed twice"));
  o.channels = {"clean", "lossy_a", "nowhere"};
  EXPECT_THAT(error_of(sweep_csv(10, false), o), HasSubstr("no usable rows with channel 'nowhere'"));
  // severity defaults to the position
  o.channels = {"clean", "lossy_a", "lossy_b"};
  const Dataset d = parse(sweep_csv(10, false), o);
  EXPECT_EQ(d.severity, (std::vector<double>{0, 1, 2}));
  bool ignored = false;  // lossy_c rows are ignored with a warning
  for (const auto& w : d.warnings) ignored = ignored || w.find("channel 'lossy_c'") != std::string::npos;
  EXPECT_TRUE(ignored);
}

TEST(AnalysisSweep, WritesSweepFilesAndFigures) {
  ASSERT_EQ(access("/usr/bin/gnuplot", X_OK), 0) << "no /usr/bin/gnuplot";
  TempDir tmp;
  {
    std::ofstream f(tmp.path / "system_performance.csv");
    f << sweep_csv(30, true);
  }
  Options opt = sweep_options();
  opt.results_dir = tmp.path;
  opt.out_dir = tmp.path / "out";
  opt.figures = true;
  const Results r = run_analysis(opt);
  for (const char* f : {"channel_sweep.csv", "crossover.csv", "report.md", "q_values.csv", "references.csv",
                        "fig_sweep_references.png", "fig_sweep_cost.png", "fig_sweep_q_curves.png",
                        "fig_sweep_references.svg", "fig_sweep_cost.svg", "fig_sweep_q_curves.svg"})
    EXPECT_TRUE(fs::exists(opt.out_dir / f)) << f;
  for (const auto& w : r.warnings) EXPECT_THAT(w, ::testing::Not(HasSubstr("figure"))) << w;
  const std::string rep = slurp(opt.out_dir / "report.md");
  EXPECT_THAT(rep, HasSubstr("## 2. Crossover"));
  EXPECT_THAT(rep, HasSubstr("| ACBBA | J_sum | reference_moves | 0.2 (`lossy_b`) |"));
  const std::string sw = slurp(opt.out_dir / "channel_sweep.csv");
  EXPECT_THAT(sw, HasSubstr("t10,PI,J_sum,lossy_c,0.3,2,"));
  EXPECT_THAT(slurp(opt.out_dir / "crossover.csv"), HasSubstr("t10,HIPC,J_max,R_above_threshold,5,lossy_c,0.3,"));
  EXPECT_THAT(slurp(opt.out_dir / "communication_transfer.csv"), HasSubstr("set,allocator,objective,channel,B_ideal"));
}

// The two-channel outputs equal, byte for byte, those of the build before channel sweeps existed
// (orchestrator/analysis/test/data/two_channel/expected, written by that build's `mrtb analyze . --out expected
// --resamples 300 --reps 3 --folds 4 --gnuplot /nonexistent/gnuplot`; analysis_seconds masked).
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
