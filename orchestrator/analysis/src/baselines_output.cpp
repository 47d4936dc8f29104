// The bound-free allocators of `mrtb analyze` (docs/analysis.md "Baselines"): baselines.csv and the
// report.md section, both only when the table holds bound-free rows (bundle = none).
#include <sstream>

#include "output_internal.hpp"

namespace mrtb::analysis::output {

void write_baseline_table(const std::filesystem::path& dir, const Dataset& d) {
  if (d.baselines.empty()) return;
  std::ostringstream o;
  o << "set,allocator,channel,channel_label,n,J_sum,J_max,gini_targets,gini_steps\n";
  for (const auto& b : d.baselines)
    o << b.set << ',' << b.allocator << ',' << chan_col(d, b.channel) << ','
      << d.channel_labels[static_cast<std::size_t>(b.channel)] << ',' << b.n << ',' << num(b.mean[kJSum]) << ','
      << num(b.mean[kJMax]) << ',' << num(b.mean[kGiniTargets]) << ',' << num(b.mean[kGiniSteps]) << '\n';
  write_file(dir / "baselines.csv", o.str());
}

std::string baselines_section(const Dataset& d) {
  if (d.baselines.empty()) return "";
  std::ostringstream o;
  o << "\n## Baselines: bound-free allocators\n\n"
    << "Allocators run without a bundle bound (a campaign level with `bundle: none`): one run per scenario and "
       "channel, so they have no Q(B) curve and no reference B. Their means over each set's scenarios, beside "
       "the allocators above:\n\n"
    << "| set | allocator | channel | n | J_sum | J_max | gini_targets | gini_steps |\n"
    << "|---|---|---|---:|---:|---:|---:|---:|\n";
  for (const auto& b : d.baselines)
    o << "| " << b.set << " | " << b.allocator << " | " << d.channel_labels[static_cast<std::size_t>(b.channel)]
      << " | " << b.n << " | " << fx(b.mean[kJSum], 2) << " | " << fx(b.mean[kJMax], 2) << " | "
      << fx(b.mean[kGiniTargets], 4) << " | " << fx(b.mean[kGiniSteps], 4) << " |\n";
  o << "\nThe same means: `baselines.csv`.\n";
  return o.str();
}

}  // namespace mrtb::analysis::output
