// Output of the clocks side by side (docs/analysis.md section 9): clocks_conditions.csv,
// clocks_findings.csv, clocks_crossfit.csv and the report.md section.
#include "output_internal.hpp"

#include <algorithm>
#include <sstream>

namespace mrtb::analysis::output {

namespace {

std::string ci_cols(const Interval& i) { return num(i.est) + "," + num(i.lo) + "," + num(i.hi); }

}  // namespace

void write_clock_tables(const std::filesystem::path& dir, const Results& r) {
  std::ostringstream c;
  c << "set,clock,allocator,objective,channel,B,n,mean_virtual,mean_realtime,diff,diff_lo,diff_hi,Q_virtual,"
       "Q_virtual_lo,Q_virtual_hi,Q_realtime,Q_realtime_lo,Q_realtime_hi,Q_diff,Q_diff_lo,Q_diff_hi\n";
  std::ostringstream f;
  f << "set,clock,allocator,finding,objective,channel,virtual,realtime,diff,diff_lo,diff_hi,agreement,verdict\n";
  for (const auto& cmp : r.clocks) {
    for (const auto& x : cmp.rows)
      c << x.set << "," << cmp.clock << "," << x.allocator << "," << metric_name(x.objective) << ","
        << cmp.channels[static_cast<std::size_t>(x.channel)] << "," << x.b << "," << x.n << "," << num(x.mean_virtual)
        << "," << num(x.mean_realtime) << "," << ci_cols(x.diff) << "," << ci_cols(x.q_virtual) << ","
        << ci_cols(x.q_realtime) << "," << ci_cols(x.q_diff) << "\n";
    for (const auto& x : cmp.findings)
      f << x.set << "," << cmp.clock << "," << x.allocator << "," << x.kind << "," << metric_name(x.objective) << ","
        << cmp.channels[static_cast<std::size_t>(x.channel)] << "," << num(x.virtual_value) << ","
        << num(x.realtime_value) << "," << ci_cols(x.diff) << "," << num(x.agreement) << ",\"" << x.verdict
        << "\"\n";
  }
  std::ostringstream x;
  x << "set,clock,allocator,analysis,objective,channel,reps,folds,penalty_virtual,penalty_virtual_lo,"
       "penalty_virtual_hi,penalty_realtime,penalty_realtime_lo,penalty_realtime_hi,diff,diff_lo,diff_hi\n";
  for (const auto& cmp : r.clocks)
    for (const auto& y : cmp.crossfit)
      x << y.set << "," << cmp.clock << "," << y.allocator << "," << y.analysis << "," << metric_name(y.objective)
        << "," << cmp.channels[static_cast<std::size_t>(y.channel)] << "," << y.reps << "," << y.folds << ","
        << ci_cols(y.virtual_penalty) << "," << ci_cols(y.realtime_penalty) << "," << ci_cols(y.diff) << "\n";
  write_file(dir / "clocks_conditions.csv", c.str());
  write_file(dir / "clocks_findings.csv", f.str());
  write_file(dir / "clocks_crossfit.csv", x.str());
}

std::string clocks_section(const Dataset& d, const Results& r, const Options& opt,
                           const std::vector<std::string>& figures) {
  std::ostringstream o;
  const std::string& P = d.sets.front().name;
  for (std::size_t k = 0; k < r.clocks.size(); ++k) {
    const ClockComparison& cmp = r.clocks[k];
    const std::string fig = k ? "fig_clocks_q_curves_" + cmp.clock : "fig_clocks_q_curves";
    o << "\n## 9. Clocks side by side: virtual time and real time (`" << cmp.clock << "`), set " << P << "\n\n"
      << "The same scenarios under both clocks (channel labels `LABEL` and `LABEL@" << cmp.clock
      << "`), paired per scenario: each allocator on the scenarios it has under every condition of both clocks, "
         "with one set of "
      << opt.resamples
      << " bootstrap resamples of those scenario ids serving both clocks, so every difference is a paired one. "
      << "Differences are real time minus virtual time; each clock's references are its own lowest means, held "
         "fixed in the transfer costs.\n\n";
    for (const auto& x : cmp.scenarios)
      o << "* scenario set " << x.set << ", " << x.allocator << ": " << x.n << " scenarios compared\n";
    o << "* real-time trials that missed real time: " << cmp.missed_excluded
      << (opt.keep_missed ? " (none left out: --keep-missed)" : " left out (--keep-missed keeps them)") << "\n";
    for (const auto& n : cmp.notes) o << "* " << n << "\n";
    o << "\n### Verdicts\n\n";
    for (const auto& f : cmp.findings)
      if (f.set == P && f.kind != "mean_difference" && f.kind != "crossfit") o << "* " << f.verdict << "\n";
    for (const auto& f : cmp.findings)
      if (f.set == P && f.kind == "mean_difference") o << "* " << f.verdict << "\n";
    if (!cmp.crossfit.empty()) {
      const ClockCrossfitRow& c0 = cmp.crossfit.front();
      o << "\n### Cross-fitting per clock\n\n"
        << "Section 4's out-of-fold penalties in each clock on the same " << c0.reps << " x " << c0.folds
        << "-fold splits of the scenarios compared (references chosen on the training folds of that clock); "
           "intervals are the 2.5 / 97.5 percentiles over the repetitions, i.e. the spread over fold splits, not "
           "a sampling interval.\n\n"
        << "| allocator | analysis | objective | channel | virtual | real time | real - virtual |\n"
           "|---|---|---|---|---|---|---|\n";
      for (const auto& y : cmp.crossfit)
        o << "| " << y.allocator << " | " << y.analysis << " | " << metric_name(y.objective) << " | "
          << cmp.channels[static_cast<std::size_t>(y.channel)] << " | " << pct_ci(y.virtual_penalty) << " | "
          << pct_ci(y.realtime_penalty) << " | " << pct_ci(y.diff) << " |\n";
    }
    o << "\n### Means and Q(B) per clock\n\n"
      << "| allocator | objective | channel | B | virtual | real time | real - virtual [95% CI] | Q virtual | Q real "
         "time | Q real - virtual [95% CI] |\n|---|---|---|---:|---:|---:|---|---|---|---|\n";
    for (const auto& x : cmp.rows) {
      if (x.set != P) continue;
      const bool base = x.b == d.bs.front();
      o << "| " << x.allocator << " | " << metric_name(x.objective) << " | "
        << cmp.channels[static_cast<std::size_t>(x.channel)] << " | " << x.b << " | " << fx(x.mean_virtual, 2) << " | "
        << fx(x.mean_realtime, 2) << " | " << pct_ci(x.diff) << " | "
        << (base ? std::string("(baseline)") : pct_ci(x.q_virtual)) << " | "
        << (base ? std::string("(baseline)") : pct_ci(x.q_realtime)) << " | "
        << (base ? std::string("(baseline)") : pct_ci(x.q_diff)) << " |\n";
    }
    if (std::find(figures.begin(), figures.end(), fig) != figures.end())
      o << "\nQ(B) of both clocks (rows allocators, columns objectives; colour = channel, solid virtual, dashed "
           "real time, 95% intervals):\n\n![Q(B) per clock](" << fig << ".png)\n";
    o << "\nEvery set's rows: `clocks_conditions.csv`; the findings with their values and verdicts: "
         "`clocks_findings.csv`; the cross-fitting per clock with every interval: `clocks_crossfit.csv`.\n";
  }
  return o.str();
}

}  // namespace mrtb::analysis::output
