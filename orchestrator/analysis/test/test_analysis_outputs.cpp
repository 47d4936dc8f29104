// mrtb analyze end to end: the output folder, figures, the command line, the stored study data and
// channel sweeps.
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
#include <map>
#include <functional>
#include <random>
#include <set>
#include <sstream>

namespace fs = std::filesystem;
using namespace mrtb::analysis;
using namespace analysis_test;
using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;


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

namespace {

// Three channels; J_sum as kSweepMean rows 0, 1, 3; J_max the same at every B (ties go to B = 1 in
// every channel, so every R(a, J_max) is exactly 0).
std::string flat_jmax_sweep_csv(int n) {
  std::ostringstream o;
  o << "scenario_set,algorithm,bundle_length,channel,trial_id,total_team_steps,max_robot_steps,"
       "workload_gini_targets_found,workload_gini_steps\n";
  const int rows[3] = {0, 1, 3};
  for (const auto& a : kAlgs)
    for (std::size_t bi = 0; bi < kB.size(); ++bi)
      for (int c = 0; c < 3; ++c)
        for (int id = 0; id < n; ++id) {
          const long long scen = 5 + id % 5 - 2;
          o << "t10," << a << ',' << kB[bi] << ',' << kSweepLabel[c] << ',' << id << ','
            << static_cast<long long>(kSweepMean[rows[c]][bi]) * scen << ',' << 20 * scen << ",0.1,0.2\n";
        }
  return o.str();
}

// The figure scripts of a sweep analysis of `csv` (figures written, gnuplot not run).
std::map<std::string, std::string> sweep_scripts(const std::string& csv, Options opt) {
  TempDir tmp;
  {
    std::ofstream f(tmp.path / "system_performance.csv");
    f << csv;
  }
  opt.results_dir = tmp.path;
  opt.out_dir = tmp.path / "out";
  opt.figures = true;
  opt.gnuplot = "/nonexistent/gnuplot";
  run_analysis(opt);
  std::map<std::string, std::string> gp;
  for (const char* f : {"fig_sweep_references", "fig_sweep_cost", "fig_sweep_q_curves"})
    gp[f] = slurp(opt.out_dir / (std::string(f) + ".gp"));
  return gp;
}

std::size_t count_of(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

}  // namespace

// The sweep figures name the swept quantity, draw the references as points, leave out the panel that
// equals R(a, J_max) by definition, and say "no shift" on a panel that is 0 everywhere.
TEST(AnalysisSweep, FiguresNameTheAxisAndLeaveNoRedundantOrEmptyPanel) {
  Options opt = sweep_options(3);
  opt.axis_label = "loss probability p";
  auto gp = sweep_scripts(flat_jmax_sweep_csv(20), opt);
  const std::string& cost = gp["fig_sweep_cost"];
  EXPECT_THAT(cost, HasSubstr("set xlabel \"loss probability p\""));
  EXPECT_EQ(count_of(cost, "  plot "), 3u) << cost;
  EXPECT_THAT(cost, HasSubstr("set title \"J_max consequence of the J_sum references\""));
  EXPECT_THAT(cost, Not(HasSubstr("J_max consequence of the J_max references")));
  // R(a, J_max) and the J_max consequence are 0 everywhere (J_max is flat in B); R(a, J_sum) is not.
  EXPECT_EQ(count_of(cost, "no shift"), 2u) << cost;
  EXPECT_LT(cost.find("no shift"), cost.find("set title \"R(a, J_max)\"") + 200);
  EXPECT_GT(cost.find("no shift"), cost.find("set title \"R(a, J_sum)\""));
  EXPECT_THAT(cost, Not(HasSubstr("logscale x")));
  EXPECT_THAT(gp["fig_sweep_references"], HasSubstr("with points pt 7 ps variable"));
  EXPECT_THAT(gp["fig_sweep_references"], Not(HasSubstr("linespoints")));
  EXPECT_THAT(gp["fig_sweep_references"], HasSubstr("set ylabel \"reference B (log scale)\""));
  EXPECT_THAT(gp["fig_sweep_q_curves"], HasSubstr("set title \"J_sum, lossy_a\""));
  EXPECT_THAT(gp["fig_sweep_q_curves"], HasSubstr("set xlabel \"B (log scale)\""));
  // One legend per figure, at the bottom of the page, not on a panel's data.
  for (auto& [name, text] : gp) {
    EXPECT_EQ(count_of(text, "set key at screen 0.5, screen 0.01 center bottom"), 1u) << name;
    EXPECT_THAT(text, Not(HasSubstr("set key top left"))) << name;
  }

  // Without a label the axis says what it is; with --axis-log it is logarithmic and says so.
  Options plain = sweep_options(3);
  EXPECT_THAT(sweep_scripts(flat_jmax_sweep_csv(20), plain)["fig_sweep_cost"], HasSubstr("set xlabel \"channel severity\""));
  Options lg = sweep_options(3);
  lg.channels = {"clean=0.05", "lossy_a=0.5", "lossy_b=2"};
  lg.axis_label = "mean delivery delay (s)";
  lg.axis_log = true;
  const std::string csv = flat_jmax_sweep_csv(20);
  std::string relabelled = csv;  // the third channel of the design is lossy_b here
  for (auto p = relabelled.find(",lossy_c,"); p != std::string::npos; p = relabelled.find(",lossy_c,", p))
    relabelled.replace(p, 9, ",lossy_b,");
  const std::string cost_log = sweep_scripts(relabelled, lg)["fig_sweep_cost"];
  EXPECT_THAT(cost_log, HasSubstr("set logscale x"));
  EXPECT_THAT(cost_log, HasSubstr("set xlabel \"mean delivery delay (s) (log scale)\""));
}

TEST(AnalysisSweep, AxisOptionsAreRefusedWhereTheyCannotApply) {
  Options o = sweep_options(3);
  o.axis_log = true;  // the reference channel has severity 0
  EXPECT_THAT(error_of(flat_jmax_sweep_csv(10), o), HasSubstr("--axis-log: channel 'clean' has severity 0"));
  Options two = fast_options();
  two.axis_label = "loss probability p";
  EXPECT_THAT(error_of(make_csv({{"t10", 10}}, designed), two),
              HasSubstr("--axis-label: applies to a channel sweep (three or more --channels)"));
}

// The study figures name a channel by its role, and its label only when that adds something; every bar
// of the references figure carries its value, so a zero bar is not mistaken for a missing one.
TEST(AnalysisEndToEnd, StudyFiguresLabelChannelsAndBars) {
  TempDir tmp;
  {
    std::ofstream f(tmp.path / "system_performance.csv");
    f << make_csv({{"t10", 20}}, designed);
  }
  Options opt = fast_options();
  opt.results_dir = tmp.path;
  opt.gnuplot = "/nonexistent/gnuplot";
  opt.figures = true;
  run_analysis(opt);
  const std::string q = slurp(tmp.path / "analysis" / "fig_q_curves.gp");
  EXPECT_THAT(q, HasSubstr("title \"ideal\""));
  EXPECT_THAT(q, HasSubstr("title \"loss (bernoulli_0.25)\""));
  EXPECT_THAT(q, Not(HasSubstr("ideal (ideal)")));
  EXPECT_THAT(q, HasSubstr("bundle length B (log scale)"));
  const std::string refs = slurp(tmp.path / "analysis" / "fig_references.gp");
  EXPECT_EQ(count_of(refs, "with labels"), 2u) << refs;
  EXPECT_THAT(refs, HasSubstr("sprintf(\"%.1f\", $5)"));
  EXPECT_THAT(refs, HasSubstr("sprintf(\"%.1f\", $8)"));
}

// --- allocator specs: labels and bound-free baselines -----------------------------------------------------

// A campaign table with allocator specs: rows keyed by allocator_label (two labels of one algorithm),
// and a bound-free level (bundle = none, at a B the others were not run at) reported as a baseline only.
TEST(AnalysisBaselines, LabelsKeyTheRowsAndBoundFreeRowsAreBaselines) {
  std::ostringstream o;
  o << "scenario_set,algorithm,bundle_length,channel,trial_id,total_team_steps,max_robot_steps,"
       "workload_gini_targets_found,workload_gini_steps,status,allocator_label,bundle\n";
  for (const char* label : {"g30", "g90"})
    for (int b : {1, 2, 3})
      for (const char* ch : {"ideal", "bernoulli_0.25"})
        for (int id = 0; id < 6; ++id)
          o << "t10,GREEDY," << b << ',' << ch << ',' << id << ',' << 100 + 10 * b + id + (label[1] == '9') << ','
            << 30 + id << ",0.1,0.2,ok," << label << ",bound\n";
  for (const char* ch : {"ideal", "bernoulli_0.25"})
    for (int id = 0; id < 6; ++id)  // J_sum 200 + id (mean 202.5), J_max 50 under ideal, 60 under loss
      o << "t10,NEAREST,7," << ch << ',' << id << ',' << 200 + id << ',' << (ch[0] == 'i' ? 50 : 60) << ",0.25,"
        << 0.5 << ",ok,near,none\n";
  TempDir tmp;
  std::ofstream(tmp.path / "system_performance.csv") << o.str();
  Options opt = fast_options();
  opt.results_dir = tmp.path;
  opt.gnuplot = "/nonexistent/gnuplot";
  opt.figures = true;
  const Dataset d = load_dataset(opt);
  EXPECT_EQ(d.allocators, (std::vector<std::string>{"g30", "g90"}));
  EXPECT_EQ(d.bs, (std::vector<int>{1, 2, 3})) << "a bound-free level's B is not a tested B";
  EXPECT_EQ(d.stats.rows_used, 2u * 3 * 2 * 6 + 2 * 6);
  ASSERT_EQ(d.baselines.size(), 2u);
  EXPECT_EQ(d.baselines[0].allocator, "near");
  EXPECT_EQ(d.baselines[0].channel, kIdeal);
  EXPECT_EQ(d.baselines[0].n, 6u);
  EXPECT_DOUBLE_EQ(d.baselines[0].mean[kJSum], 202.5);
  EXPECT_DOUBLE_EQ(d.baselines[0].mean[kJMax], 50.0);
  EXPECT_DOUBLE_EQ(d.baselines[1].mean[kJMax], 60.0);
  EXPECT_DOUBLE_EQ(d.baselines[1].mean[kGiniSteps], 0.5);
  run_analysis(opt);
  const fs::path out = tmp.path / "analysis";
  const std::string base = slurp(out / "baselines.csv");
  EXPECT_THAT(base, StartsWith("set,allocator,channel,channel_label,n,J_sum,J_max,gini_targets,gini_steps,J_sum_lo,"
                               "J_sum_hi,J_max_lo,J_max_hi,gini_targets_lo,gini_targets_hi,gini_steps_lo,"
                               "gini_steps_hi\n"
                               "t10,near,ideal,ideal,6,202.5,50,0.25,0.5,"));
  // a constant metric's interval is the constant; J_sum's lies within the scenarios' range around the mean
  EXPECT_THAT(base, HasSubstr(",50,50,0.25,0.25,0.5,0.5\n"));
  EXPECT_THAT(base, HasSubstr(",60,60,0.25,0.25,0.5,0.5\n"));
  const Results res = analyze(d, opt);
  ASSERT_EQ(res.baselines.size(), 2u);
  const Interval& js = res.baselines[0].mean[kJSum];
  EXPECT_DOUBLE_EQ(js.est, 202.5);
  EXPECT_GE(js.lo, 200.0);
  EXPECT_LT(js.lo, 202.5);
  EXPECT_GT(js.hi, 202.5);
  EXPECT_LE(js.hi, 205.0);
  // Against g30 at its reference (B = 1: J_sum 110 + id, J_max 30 + id): paired, the J_sum ratio
  // (200 + m) / (110 + m) of one resample's mean id offset m in [0, 5] stays within [90/115, 90/110];
  // unpaired it would range over [200/115, 205/110].
  const BaselineComparisonRow* vs = nullptr;
  for (const auto& x : res.baseline_vs)
    if (x.baseline == "near" && x.allocator == "g30" && x.objective == kJSum && x.channel == kIdeal) vs = &x;
  ASSERT_NE(vs, nullptr);
  EXPECT_EQ(vs->b_ref, 1);
  EXPECT_DOUBLE_EQ(vs->mean_at_ref, 112.5);
  EXPECT_DOUBLE_EQ(vs->d.est, 80.0);
  EXPECT_GE(vs->d.lo, 100.0 * 90 / 115 - 1e-9);
  EXPECT_LE(vs->d.hi, 100.0 * 90 / 110 + 1e-9);
  EXPECT_LT(vs->d.lo, vs->d.hi);
  EXPECT_EQ(res.baseline_vs.size(), 2u * 2 * 2);  // baseline rows (one per channel) x allocators x objectives
  EXPECT_THAT(slurp(out / "baseline_comparison.csv"),
              HasSubstr("t10,near,g30,J_sum,ideal,ideal,1,202.5,112.5,80,"));
  const std::string report = slurp(out / "report.md");
  EXPECT_THAT(report, HasSubstr("## Baselines: bound-free allocators"));
  EXPECT_THAT(report, HasSubstr("| t10 | near | ideal | 6 | 202.50 ["));
  EXPECT_THAT(report, HasSubstr(" | 50.00 [50.00, 50.00] | 0.2500 [0.2500, 0.2500] | 0.5000 [0.5000, 0.5000] |"));
  EXPECT_THAT(report, HasSubstr("| t10 | near | g30 | J_sum | ideal | 1 | 202.50 | 112.50 | +80.00 ["));
  // its figure's data (gnuplot is absent here: the script and data are written, nothing drawn): one block
  // per objective and channel, a row per baseline and allocator, labelled at integer x
  const std::string dat = slurp(out / "fig_baselines.dat");
  EXPECT_THAT(dat, HasSubstr("# J_sum, ideal\n0 80 "));
  EXPECT_THAT(dat, HasSubstr(" \"near vs g90\"\n"));
  EXPECT_THAT(slurp(out / "fig_baselines.gp"), HasSubstr("set xtics (\"near vs g30\" 0, \"near vs g90\" 1)"));
  EXPECT_THAT(slurp(out / "q_values.csv"), Not(HasSubstr("near")));
  EXPECT_THAT(slurp(out / "references.csv"), Not(HasSubstr("near")));
  EXPECT_THAT(slurp(out / "fig_q_curves.dat"), Not(HasSubstr("near")));
  EXPECT_THAT(slurp(out / "q_values.csv"), HasSubstr("t10,g90,J_sum,ideal,ideal,3,"));
}

// A table without bound-free rows writes no baselines file and no section (the study's outputs).
TEST(AnalysisBaselines, NoneWithoutBoundFreeRows) {
  TempDir tmp;
  std::ofstream(tmp.path / "system_performance.csv") << make_csv({{"t10", 12}}, designed);
  Options opt = fast_options();
  opt.results_dir = tmp.path;
  run_analysis(opt);
  EXPECT_FALSE(fs::exists(tmp.path / "analysis" / "baselines.csv"));
  EXPECT_FALSE(fs::exists(tmp.path / "analysis" / "fig_baselines.gp"));
  EXPECT_THAT(slurp(tmp.path / "analysis" / "report.md"), Not(HasSubstr("Baselines")));
}
