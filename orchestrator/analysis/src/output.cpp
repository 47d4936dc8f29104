// Output of `mrtb analyze`: the analysis folder, written atomically (a staging folder renamed into
// place) with the figures (figures.cpp), the CSV tables (csv_tables.cpp) and report.md (report.cpp,
// report_sweep.cpp).
#include "output_internal.hpp"

#include <fstream>
#include <iomanip>
#include <iostream>

namespace mrtb::analysis {

namespace fs = std::filesystem;

void output::write_file(const fs::path& p, const std::string& content) {
  std::ofstream f(p, std::ios::binary);
  f << content;
  f.close();
  if (!f) throw std::runtime_error("cannot write " + p.string());
}

mrtb::OutputTarget analysis_target(const Options& opt) {
  mrtb::OutputTarget t;
  t.option = opt.out_dir.empty() ? "" : "--out";
  t.what = "analysis folder";
  t.path = (opt.out_dir.empty() ? opt.results_dir / "analysis" : opt.out_dir).string();
  t.force = opt.force;
  t.inputs = {opt.results_dir.string()};
  t.earlier = [](const fs::path& f, bool force) {
    std::error_code ec;
    if (!mrtb::read_folder_marker(f) && fs::is_regular_file(fs::symlink_status(f / "report.md", ec)) &&
        fs::is_regular_file(fs::symlink_status(f / "run_info.csv", ec)))
      return mrtb::older_mrtb_folder("an analysis folder", "a report.md and a run_info.csv");
    return mrtb::earlier_marked_folder(f, force, "analysis", "analysis folder", nullptr);
  };
  return t;
}

fs::path write_outputs(const Dataset& d, Results& r, const Options& opt) {
  mrtb::StagedFolder folder(analysis_target(opt), "analysis");
  const fs::path tmp = folder.staging();
  const std::vector<std::string> drawn =
      opt.figures ? output::draw_figures(tmp, d, r, opt) : std::vector<std::string>{};
  // the clocks' and the baselines' figures go into their own sections
  std::vector<std::string> figures, clock_figures, baseline_figures;
  for (const auto& f : drawn)
    (f.rfind("fig_clocks_", 0) == 0 ? clock_figures : f == "fig_baselines" ? baseline_figures : figures).push_back(f);
  for (const auto& w : r.warnings)
    if (!opt.quiet) std::cerr << "warning: mrtb analyze: " << w << "\n";
  output::write_tables(tmp, d, r, opt);
  if (!r.clocks.empty()) output::write_clock_tables(tmp, r);
  output::write_baseline_table(tmp, d, r);
  output::write_file(tmp / "report.md",
                     (d.sweep() ? output::report_sweep(d, r, opt, figures) : output::report(d, r, opt, figures)) +
                         output::baselines_section(d, r, baseline_figures) + output::clocks_section(d, r, opt, clock_figures));
  folder.commit();
  return folder.path();
}

Results run_analysis(const Options& opt) {
  mrtb::check_writable(analysis_target(opt));  // before the analysis runs
  const Dataset d = load_dataset(opt);
  Results r = analyze(d, opt);
  compare_clocks(d, opt, r);
  const fs::path out = write_outputs(d, r, opt);
  if (!opt.quiet)  // plain lines like every other command's (no logger timestamps)
    std::cerr << "mrtb analyze: " << d.stats.rows_used << " rows, " << d.sets.size() << " scenario set(s), analysis "
              << std::fixed << std::setprecision(2) << r.analysis_seconds << " s; wrote " << out.string() << "\n";
  return r;
}

}  // namespace mrtb::analysis
