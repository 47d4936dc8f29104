// Internal to the output of `mrtb analyze`: number formats and row look-ups shared by the CSV tables
// (csv_tables.cpp), the figures (figures.cpp) and report.md (report.cpp, report_sweep.cpp); output.cpp puts them
// together.
#pragma once

#include "mrtb/analysis/analysis.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

namespace mrtb::analysis::output {

inline std::string num(double x, const char* f = "%.10g") {
  if (!std::isfinite(x)) return "NA";
  char buf[64];
  std::snprintf(buf, sizeof buf, f, x);
  return buf;
}
inline std::string fx(double x, int prec) {
  if (!std::isfinite(x)) return "NA";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", prec, x);
  return buf;
}
inline std::string pct(double x, int prec = 2) {
  if (!std::isfinite(x)) return "NA";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%+.*f", prec, x);
  return buf;
}
inline std::string pct_ci(const Interval& i, int prec = 2) {
  return pct(i.est, prec) + " [" + pct(i.lo, prec) + ", " + pct(i.hi, prec) + "]";
}
inline std::string pct_range(const Interval& i, int prec = 2) {
  return "[" + pct(i.lo, prec) + ", " + pct(i.hi, prec) + "]";
}
inline std::string val_ci(const Interval& i, int prec) {
  return fx(i.est, prec) + " [" + fx(i.lo, prec) + ", " + fx(i.hi, prec) + "]";
}
inline const char* chan_name(int c) { return c == kIdeal ? "ideal" : "loss"; }
// The `channel` column: ideal/loss in the two-channel study, the channel label in a sweep.
inline std::string chan_col(const Dataset& d, int c) {
  return d.sweep() ? d.channel_labels[static_cast<std::size_t>(c)] : std::string(chan_name(c));
}
// The objective of a cross-fitting row: objective transfer rows are on J_max.
inline std::string cf_obj(const CrossfitRow& x) { return x.objective < 0 ? "J_max" : metric_name(x.objective); }

inline const ReferenceRow* find_ref_row(const Results& r, const std::string& set, const std::string& a, int ob, int c) {
  for (const auto& x : r.references)
    if (x.set == set && x.allocator == a && x.objective == ob && x.channel == c) return &x;
  return nullptr;
}
inline const CommTransferRow* find_ct_row(const Results& r, const std::string& set, const std::string& a, int ob,
                                          int c) {
  for (const auto& x : r.comm_transfer)
    if (x.set == set && x.allocator == a && x.objective == ob && x.channel == c) return &x;
  return nullptr;
}
inline std::string tied_list(const ReferenceRow& x, char sep = ';') {
  std::string tied;
  for (std::size_t i = 0; i < x.tied.size(); ++i) {
    if (i) tied += sep;
    tied += std::to_string(x.tied[i]);
  }
  return tied;
}
// R and its J_max consequence of the reference channel (no transfer row): zero.
inline const Interval kZero{0.0, 0.0, 0.0};

/// Writes `content` to `p`; throws std::runtime_error when it cannot.
void write_file(const std::filesystem::path& p, const std::string& content);

/// Writes the tidy CSV tables (docs/analysis.md "Output") into `dir`.
void write_tables(const std::filesystem::path& dir, const Dataset& d, const Results& r, const Options& opt);

/// Runs `gnuplot script` (the path `gnuplot`) with the working directory `dir`, its output appended to
/// dir/gnuplot.log; returns "" on success, else a message (gnuplot.cpp).
std::string run_gnuplot(const std::string& gnuplot, const std::filesystem::path& dir, const std::string& script);

/// Writes each figure's .dat and .gp into `dir` and draws it with opt.gnuplot when that is executable.
/// Returns the names of the figures drawn (png and svg present); adds a warning to `r` for each one not drawn.
std::vector<std::string> draw_figures(const std::filesystem::path& dir, const Dataset& d, Results& r,
                                      const Options& opt);

/// Clocks side by side: clocks_conditions.csv and clocks_findings.csv, and the report.md section (empty
/// without a real-time clock).
void write_clock_tables(const std::filesystem::path& dir, const Results& r);
std::string clocks_section(const Dataset& d, const Results& r, const Options& opt,
                           const std::vector<std::string>& figures);

/// Bound-free allocators (Dataset::baselines): baselines.csv and the report.md section; nothing
/// (no file, an empty section) without them.
void write_baseline_table(const std::filesystem::path& dir, const Dataset& d, const Results& r);
std::string baselines_section(const Dataset& d, const Results& r, const std::vector<std::string>& figures);

/// report.md of the two-channel study, and of a channel sweep (three or more channels); `figures` are
/// the names of the figures drawn.
std::string report(const Dataset& d, const Results& r, const Options& opt, const std::vector<std::string>& figures);
std::string report_sweep(const Dataset& d, const Results& r, const Options& opt,
                         const std::vector<std::string>& figures);

}  // namespace mrtb::analysis::output
