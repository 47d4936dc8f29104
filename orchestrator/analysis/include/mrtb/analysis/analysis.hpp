// Analysis of a horizon-study result set: data model, statistics and outputs.
// Definitions and procedures: docs/analysis.md.
#pragma once

#include "mrtb/analysis/error.hpp"
#include "mrtb/core/output_target.hpp"

#include <Eigen/Dense>

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <limits>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace mrtb::analysis {

struct Options {
  std::filesystem::path results_dir;  ///< folder holding system_performance.csv
  std::filesystem::path out_dir;      ///< empty: results_dir / "analysis"
  /// Replace an earlier analysis folder even when it holds files mrtb did not write (never anything else).
  bool force = false;
  std::uint64_t seed = 20261213;
  int resamples = 20000;
  int reps = 50;
  int folds = 10;
  /// The primary scenario set. When the user did not name it (`primary_set_named` false) and the
  /// table has no set of this name, the first set of the table is the primary one.
  std::string primary_set = "t10";
  bool primary_set_named = false;
  /// The order of the sensitivity sets after the primary one (sets present but not listed follow in
  /// table order). An absent listed set is skipped; with a warning only when the user named the list
  /// (`sensitivity_sets_named`): the study's names are defaults, not requirements.
  std::vector<std::string> sensitivity_sets = {"t5", "t20"};
  bool sensitivity_sets_named = false;
  std::string ideal_channel = "ideal";
  std::string loss_channel = "bernoulli_0.25";
  /// Channel sweep (docs/analysis.md, section 8): channel labels in increasing severity, each
  /// "LABEL" or "LABEL=SEVERITY" (numeric). The first is the reference (ideal) channel. Empty: the
  /// two channels ideal_channel, loss_channel. With exactly two channels the analysis is the
  /// two-channel study analysis (same outputs); with three or more, the sweep outputs are added.
  std::vector<std::string> channels;
  /// Channel sweep: the swept quantity and its unit (e.g. "loss probability p"), the figures' x axis
  /// and their panel titles; empty: "channel severity".
  std::string axis_label;
  /// Channel sweep: draw the severity axis logarithmically (every severity must be > 0).
  bool axis_log = false;
  /// Drop the scenarios missing from some condition (e.g. a failed run) from the whole set, with a
  /// warning, instead of failing on unpaired scenarios.
  bool drop_unpaired = false;
  /// Use the real-time trials that missed real time (`realtime` column = missed); by default they are
  /// left out like failed runs, and counted.
  bool keep_missed = false;
  /// Read only the rows of these allocators (labels); the others are skipped without a count or a
  /// warning. Empty: every allocator. The clocks' comparison reads each allocator on its own this way.
  std::vector<std::string> only_allocators;
  /// Compare the clocks side by side when the table holds a real-time clock's rows of the analysed
  /// channels (`LABEL@realtime_xS`, a campaign's clocks factor; docs/analysis.md section 9).
  bool clocks = true;
  /// Crossover threshold on R(a, o), percent.
  double crossover_threshold_pct = 5.0;
  bool figures = true;
  std::string gnuplot = "/usr/bin/gnuplot";
  bool quiet = false;  ///< no progress or warning lines on stderr (report.md keeps the warnings)
};

enum Metric : int { kJSum = 0, kJMax = 1, kGiniTargets = 2, kGiniSteps = 3 };
inline constexpr int kMetrics = 4;
/// Channel indices: 0 is the reference (ideal) channel; in the two-channel study 1 is the loss channel.
enum Channel : int { kIdeal = 0, kLoss = 1 };

const char* metric_name(int m);  // "J_sum", "J_max", "gini_targets", "gini_steps"

/// One scenario set as a dense scenario x condition matrix.
struct SetData {
  std::string name;
  std::vector<long long> ids;  ///< scenario ids, ascending; row i of y is scenario ids[i]
  Eigen::MatrixXd y;           ///< n x (allocators * channels * 4 metrics * |B|), see Dataset::col
  std::size_t n() const { return ids.size(); }
};

struct InputStats {
  std::size_t rows_total = 0;  ///< data rows in the file
  std::size_t rows_used = 0;
  std::map<std::string, std::size_t> excluded_status;  ///< status value -> rows dropped
  std::map<std::string, std::size_t> ignored_channel;  ///< channel label -> rows ignored
  std::size_t excluded_missed = 0;  ///< real-time rows whose trial missed real time (`realtime` = missed)
};

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// A bound-free allocator (a campaign level with `bundle: none`; its rows have bundle = none): its mean
/// objectives on one set's scenarios under one channel. A baseline, outside Q(B) and the references.
struct BaselineRow {
  std::string set, allocator;
  int channel = kIdeal;
  std::size_t n = 0;  ///< scenarios averaged (those of the set's matrix the baseline has)
  std::array<double, kMetrics> mean{kNaN, kNaN, kNaN, kNaN};  ///< by Metric
  /// Per scenario of the set (rows in SetData::ids order): the kMetrics values (0 where the baseline
  /// lacks the scenario) and, last, 1 where it has it, else 0. The bootstrap resamples these rows with
  /// the set's own count vectors, so a baseline's intervals are paired with every other statistic.
  Eigen::MatrixXd y;
};

struct Dataset {
  std::string source;                       ///< file name used in messages
  std::vector<std::string> allocators;      ///< report order (ACBBA, PI, HIPC first, then others)
  std::vector<int> bs;                      ///< tested B values, ascending (includes 1)
  std::string ideal_label, loss_label;      ///< channel_labels[0], channel_labels[1]
  std::vector<std::string> channel_labels;  ///< analysed channels in increasing severity
  std::vector<double> severity;             ///< declared severity per channel (strictly increasing)
  std::vector<SetData> sets;                ///< primary set first, then sensitivity sets
  std::vector<BaselineRow> baselines;       ///< bound-free allocators, by set, allocator and channel
  std::vector<std::string> warnings;
  InputStats stats;

  std::size_t nb() const { return bs.size(); }
  /// Channels analysed; a Dataset built by hand without channel_labels has the two study channels.
  int nch() const { return channel_labels.empty() ? 2 : static_cast<int>(channel_labels.size()); }
  /// Three or more channels: a channel sweep (section 8 of docs/analysis.md).
  bool sweep() const { return channel_labels.size() > 2; }
  /// Column of (allocator a, channel c, metric m, B index b) in SetData::y.
  std::size_t col(std::size_t a, int c, int m, std::size_t b) const {
    return ((a * static_cast<std::size_t>(nch()) + static_cast<std::size_t>(c)) * kMetrics +
            static_cast<std::size_t>(m)) *
               bs.size() +
           b;
  }
  std::size_t ncols() const { return allocators.size() * static_cast<std::size_t>(nch()) * kMetrics * bs.size(); }
};

/// Parses a system_performance table (see docs/analysis.md, "Input"). Throws AnalysisInputError.
Dataset parse_dataset(std::istream& in, const std::string& source, const Options& opt);
/// Reads opt.results_dir / "system_performance.csv".
Dataset load_dataset(const Options& opt);

struct Interval {
  double est = kNaN, lo = kNaN, hi = kNaN;
};

struct QRow {
  std::string set, allocator;
  int objective = kJSum, channel = kIdeal, b = 1;
  std::size_t n = 0;
  double mean = kNaN;
  Interval q;  ///< Q(B) in percent with its 95 % paired-bootstrap interval
};

struct GiniRow {
  std::string set, allocator;
  int measure = kGiniTargets, channel = kIdeal, b = 1;
  std::size_t n = 0;
  Interval mean;  ///< mean with its 95 % bootstrap interval
};

/// A baseline's means (by Metric) with their 95 % bootstrap intervals, from the set's shared resamples
/// (a resample's mean is over the scenarios the baseline has among those drawn).
struct BaselineStatRow {
  std::string set, allocator;
  int channel = kIdeal;
  std::size_t n = 0;
  std::array<Interval, kMetrics> mean;
};

/// A baseline against one allocator of the B matrix under the same channel and objective:
/// D = 100 (mean of the baseline / mean of the allocator at its reference B - 1), percent, with the
/// reference B held at its full-sample value (as for T and R). Only for a baseline with every scenario.
struct BaselineComparisonRow {
  std::string set, baseline, allocator;
  int objective = kJSum, channel = kIdeal;
  int b_ref = 0;
  double mean_baseline = kNaN, mean_at_ref = kNaN;
  Interval d;
};

struct ReferenceRow {
  std::string set, allocator;
  int objective = kJSum, channel = kIdeal;
  int b_ref = 0;
  double mean_at_ref = kNaN;
  std::vector<int> tied;    ///< other B with exactly the same mean (lost the tie)
  double stability = kNaN;  ///< fraction of bootstrap resamples selecting the same B
  bool primary = true;      ///< this is the primary set
  int primary_b_ref = 0;    ///< reference of the primary set (sensitivity rows)
  bool moved = false;       ///< b_ref != primary_b_ref (sensitivity rows)
};

struct ObjectiveTransferRow {
  std::string set, allocator;
  bool excl_b1 = false;
  int b_jsum = 0, b_jmax = 0;  ///< B_ref(a, J_sum, ideal), B_ref(a, J_max, ideal)
  double jmax_at_jsum_ref = kNaN, jmax_at_jmax_ref = kNaN;
  Interval t;  ///< T in percent
};

struct CommTransferRow {
  std::string set, allocator;
  int objective = kJSum;
  int channel = kLoss;  ///< the lossy channel (>= 1); B_ideal is the reference channel's
  int b_ideal = 0, b_loss = 0;
  double loss_at_b_ideal = kNaN, loss_at_b_loss = kNaN;  ///< mean under loss of the objective
  Interval r;                                            ///< R(a, o) in percent; references held at full-sample values
  Interval r_reselected;  ///< the same estimate; interval with both references re-selected in every resample
  double jmax_at_b_ideal = kNaN, jmax_at_b_loss = kNaN;  ///< mean J_max under loss
  Interval jmax_consequence;                             ///< percent
};

struct CrossfitRow {
  std::string set, allocator;
  std::string analysis;  ///< "communication", "objective", "objective_excl_B1"
  int objective = -1;    ///< communication: the objective; objective transfer: -1
  int channel = kLoss;   ///< communication: the lossy channel; objective transfer: kIdeal
  int reps = 0, folds = 0;
  /// (first, second) -> count over reps*folds selections; communication: (B_ideal, B_loss),
  /// objective: (B_ref J_sum, B_ref J_max).
  std::map<std::pair<int, int>, int> selections;
  std::vector<double> rep_penalty;           ///< per repetition: mean of the held-out values, percent
  double mean = kNaN, lo = kNaN, hi = kNaN;  ///< of rep_penalty (2.5 / 97.5 percentiles)
  double full_sample = kNaN;                 ///< the full-sample statistic, for comparison
};

/// Channel sweep: the lowest severity at which a selection event happens, per (set, allocator,
/// objective), with its bootstrap distribution (references re-selected in every resample).
struct CrossoverRow {
  std::string set, allocator;
  int objective = kJSum;
  std::string kind;                 ///< "reference_moves" or "R_above_threshold"
  double threshold_pct = kNaN;      ///< R_above_threshold: the threshold
  int channel = -1;                 ///< full sample: first channel where it happens; -1 = not reached
  double level = kNaN;              ///< its severity (NaN = not reached)
  double lo = kNaN, hi = kNaN;      ///< 2.5 / 97.5 % quantiles (type 1) of the resampled level; NaN = not reached
  double reached_share = kNaN;      ///< share of resamples in which it happens at some tested level
  std::vector<double> level_share;  ///< per channel: share of resamples whose first level is that channel
};

/// Clocks side by side (docs/analysis.md section 9): one (set, allocator, objective, channel, B) of
/// a real-time clock against virtual time on the same scenarios.
struct ClockRow {
  std::string set, allocator;
  int objective = kJSum, channel = kIdeal, b = 1;  ///< channel: index into the virtual channels
  std::size_t n = 0;
  double mean_virtual = kNaN, mean_realtime = kNaN;
  Interval diff;                         ///< mean real time - mean virtual time, steps
  Interval q_virtual, q_realtime, q_diff;  ///< Q(B) per clock and Q_realtime - Q_virtual, percent
};

/// One finding compared across the clocks, with its verdict line.
struct ClockFinding {
  std::string set, allocator;
  std::string kind;     ///< "mean_difference", "reference", "reference_moves", "communication_transfer",
                        ///< "jmax_consequence", "objective_transfer", "crossfit"
  int objective = kJSum;
  int channel = kIdeal;  ///< index into the virtual channels
  double virtual_value = kNaN, realtime_value = kNaN;  ///< B_ref, or the transfer cost in percent
  Interval diff;              ///< transfer costs: real time - virtual time with its interval
  double agreement = kNaN;    ///< references: share of resamples in which both clocks select the same B
  std::string verdict;
};

/// Cross-fitting per clock (docs/analysis.md section 9): section 4's out-of-fold penalty of one row
/// computed in each clock on the same folds; intervals are the 2.5 / 97.5 percentiles over the
/// repetitions (the spread over fold splits, not a sampling interval).
struct ClockCrossfitRow {
  std::string set, allocator;
  std::string analysis;  ///< "communication", "objective" or "objective_excl_B1" (section 4's rows)
  int objective = kJSum;  ///< communication: the objective; objective transfer: J_max
  int channel = kIdeal;   ///< communication: the lossy channel (index into the virtual channels)
  int reps = 0, folds = 0;
  Interval virtual_penalty, realtime_penalty, diff;  ///< percent; diff = real time - virtual per repetition
};

/// The comparison of one real-time clock (e.g. "realtime_x0.1") with virtual time.
struct ClockComparison {
  std::string clock;                         ///< the label suffix after '@'
  std::vector<std::string> channels;         ///< the virtual channel labels (real time: LABEL@clock)
  struct Scenarios {
    std::string set, allocator;
    std::size_t n = 0;
  };
  std::vector<Scenarios> scenarios;          ///< per allocator and set: scenarios compared (each allocator pairs its own)
  std::size_t missed_excluded = 0;           ///< real-time trials left out (missed real time)
  std::vector<std::string> notes;            ///< scenarios dropped for pairing, skipped sets
  std::vector<ClockRow> rows;
  std::vector<ClockFinding> findings;
  std::vector<ClockCrossfitRow> crossfit;    ///< primary set only
};

struct Results {
  std::vector<QRow> q;
  std::vector<GiniRow> gini;
  std::vector<ReferenceRow> references;
  std::vector<ObjectiveTransferRow> objective_transfer;
  std::vector<CommTransferRow> comm_transfer;
  std::vector<CrossfitRow> crossfit;
  std::vector<CrossoverRow> crossover;  ///< channel sweep only (primary set)
  std::vector<BaselineStatRow> baselines;              ///< bound-free allocators (Dataset::baselines order)
  std::vector<BaselineComparisonRow> baseline_vs;      ///< each baseline against each allocator
  std::vector<ClockComparison> clocks;  ///< clocks side by side (a table with real-time clocks)
  std::vector<std::string> warnings;    ///< dataset warnings plus analysis warnings
  double analysis_seconds = 0.0;
};

/// All statistics (no I/O). Resamples: one count matrix per scenario set, shared by every
/// statistic of that set (and hence of each (a, o, c)).
Results analyze(const Dataset& data, const Options& opt);

/// Clocks side by side: for every real-time clock S whose rows hold every analysed channel (labels
/// `LABEL@S` among the rows `data` ignored), the same scenarios under both clocks (missed real-time
/// trials left out unless opt.keep_missed; scenarios missing from a condition of either clock dropped)
/// compared per condition with paired-bootstrap intervals. Appends to res.clocks (and res.warnings).
void compare_clocks(const Dataset& data, const Options& opt, Results& res);

/// The output folder (docs/analysis.md "Output"): opt.out_dir, else results_dir/analysis; absent, an
/// empty folder or an earlier analysis folder (its .mrtb-folder marker says kind=analysis), one holding
/// files mrtb did not write only with opt.force; never the results folder nor a folder holding it.
mrtb::OutputTarget analysis_target(const Options& opt);

/// Writes CSVs, report.md and figures into a staging folder beside the target (analysis_target), then
/// renames it into place. Returns the output folder. Adds warnings (e.g. gnuplot missing) to `res`.
std::filesystem::path write_outputs(const Dataset& data, Results& res, const Options& opt);

/// load_dataset + analyze + write_outputs.
Results run_analysis(const Options& opt);

}  // namespace mrtb::analysis
