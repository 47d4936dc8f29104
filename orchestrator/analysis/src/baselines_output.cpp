// The bound-free allocators of `mrtb analyze` (docs/analysis.md "Baselines"): baselines.csv,
// baseline_comparison.csv and the report.md section, only when the table holds bound-free rows
// (bundle = none).
#include <algorithm>
#include <sstream>

#include "output_internal.hpp"

namespace mrtb::analysis::output {

void write_baseline_table(const std::filesystem::path& dir, const Dataset& d, const Results& r) {
  if (r.baselines.empty()) return;
  std::ostringstream o;
  o << "set,allocator,channel,channel_label,n,J_sum,J_max,gini_targets,gini_steps,J_sum_lo,J_sum_hi,J_max_lo,"
       "J_max_hi,gini_targets_lo,gini_targets_hi,gini_steps_lo,gini_steps_hi\n";
  for (const auto& b : r.baselines) {
    o << b.set << ',' << b.allocator << ',' << chan_col(d, b.channel) << ','
      << d.channel_labels[static_cast<std::size_t>(b.channel)] << ',' << b.n;
    for (const auto& m : b.mean) o << ',' << num(m.est);
    for (const auto& m : b.mean) o << ',' << num(m.lo) << ',' << num(m.hi);
    o << '\n';
  }
  write_file(dir / "baselines.csv", o.str());
  std::ostringstream c;
  c << "set,baseline,allocator,objective,channel,channel_label,B_ref,mean_baseline,mean_at_ref,D_pct,D_lo,D_hi\n";
  for (const auto& x : r.baseline_vs)
    c << x.set << ',' << x.baseline << ',' << x.allocator << ',' << metric_name(x.objective) << ','
      << chan_col(d, x.channel) << ',' << d.channel_labels[static_cast<std::size_t>(x.channel)] << ',' << x.b_ref << ','
      << num(x.mean_baseline) << ',' << num(x.mean_at_ref) << ',' << num(x.d.est) << ',' << num(x.d.lo) << ','
      << num(x.d.hi) << '\n';
  write_file(dir / "baseline_comparison.csv", c.str());
}

std::string baselines_section(const Dataset& d, const Results& r, const std::vector<std::string>& figures) {
  if (r.baselines.empty()) return "";
  std::ostringstream o;
  o << "\n## Baselines: bound-free allocators\n\n"
    << "Allocators run without a bundle bound (a campaign level with `bundle: none`): one run per scenario and "
       "channel, so they have no Q(B) curve and no reference B. Their means over each set's scenarios, with 95% "
       "paired-bootstrap intervals (the set's resamples, shared with every statistic above):\n\n"
    << "| set | allocator | channel | n | J_sum [95% CI] | J_max [95% CI] | gini_targets [95% CI] | gini_steps [95% "
       "CI] |\n"
    << "|---|---|---|---:|---|---|---|---|\n";
  for (const auto& b : r.baselines)
    o << "| " << b.set << " | " << b.allocator << " | " << d.channel_labels[static_cast<std::size_t>(b.channel)]
      << " | " << b.n << " | " << val_ci(b.mean[kJSum], 2) << " | " << val_ci(b.mean[kJMax], 2) << " | "
      << val_ci(b.mean[kGiniTargets], 4) << " | " << val_ci(b.mean[kGiniSteps], 4) << " |\n";
  if (!r.baseline_vs.empty()) {
    o << "\nEach baseline against each allocator at that allocator's reference B under the same channel: D = 100 "
         "(mean of the baseline / mean at B_ref - 1), percent (positive: the baseline is worse), 95% paired-bootstrap "
         "interval with B_ref held at its full-sample value. Baselines missing a scenario of the set are left "
         "out.\n\n"
      << "| set | baseline | allocator | objective | channel | B_ref | baseline mean | mean at B_ref | D % [95% CI] |\n"
      << "|---|---|---|---|---|---:|---:|---:|---|\n";
    for (const auto& x : r.baseline_vs)
      o << "| " << x.set << " | " << x.baseline << " | " << x.allocator << " | " << metric_name(x.objective) << " | "
        << d.channel_labels[static_cast<std::size_t>(x.channel)] << " | " << x.b_ref << " | " << fx(x.mean_baseline, 2)
        << " | " << fx(x.mean_at_ref, 2) << " | " << pct_ci(x.d) << " |\n";
    if (std::find(figures.begin(), figures.end(), "fig_baselines") != figures.end())
      o << "\nD of the primary set with its intervals (one panel per objective, one colour per channel):\n\n"
        << "![baselines](fig_baselines.png)\n";
  }
  o << "\nThe same values: `baselines.csv`, `baseline_comparison.csv`.\n";
  return o.str();
}

}  // namespace mrtb::analysis::output
