#include "mrtb/analysis/cli.hpp"

#include "mrtb/analysis/analysis.hpp"

#include <memory>

namespace mrtb::analysis {

void add_analyze_command(CLI::App& app) {
  auto opt = std::make_shared<Options>();
  auto results_dir = std::make_shared<std::string>();
  auto out_dir = std::make_shared<std::string>();
  auto no_figures = std::make_shared<bool>(false);
  auto* sub = app.add_subcommand(
      "analyze",
      "Analyse a horizon-study result set (RESULTS_DIR/system_performance.csv): Q(B) with paired-bootstrap "
      "intervals, lowest-mean references, objective and communication transfer, cross-fitting, workload Gini, "
      "sensitivity sets; writes CSVs, report.md and figures");
  sub->add_option("RESULTS_DIR", *results_dir, "folder holding system_performance.csv")->required();
  sub->add_option("--out", *out_dir,
                  "output folder (default RESULTS_DIR/analysis): absent, empty or an earlier analysis folder, "
                  "replaced atomically");
  sub->add_flag("--force", opt->force,
                "replace an earlier analysis folder even if it holds files mrtb did not write (never anything else)");
  sub->add_option("--seed", opt->seed, "analysis seed of every resampling stream")->capture_default_str();
  sub->add_option("--resamples", opt->resamples, "bootstrap resamples of scenario ids")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_option("--reps", opt->reps, "cross-fitting repetitions")->capture_default_str()->check(CLI::PositiveNumber);
  sub->add_option("--folds", opt->folds, "cross-fitting folds")->capture_default_str()->check(CLI::Range(2, 1000000));
  sub->add_option("--primary-set", opt->primary_set, "primary scenario set (default: t10 if present, else the first set of the table)")->capture_default_str();
  sub->add_option("--sensitivity-sets", opt->sensitivity_sets,
                  "order of the sensitivity scenario sets (naming them warns about absent ones)")
      ->delimiter(',')
      ->capture_default_str();
  sub->add_option("--ideal-channel", opt->ideal_channel, "channel label of the ideal channel")->capture_default_str();
  sub->add_option("--loss-channel", opt->loss_channel, "channel label of the lossy channel")->capture_default_str();
  sub->add_option("--channels", opt->channels,
                  "channel sweep: LABEL[=SEVERITY],... in increasing severity, the reference channel first "
                  "(overrides --ideal-channel/--loss-channel; two channels = the two-channel study analysis)")
      ->delimiter(',');
  sub->add_option("--axis-label", opt->axis_label,
                  "channel sweep: the swept quantity and its unit, for the figures' x axis and panel titles "
                  "(e.g. 'loss probability p'; default: channel severity)");
  sub->add_flag("--axis-log", opt->axis_log, "channel sweep: a logarithmic severity axis (every severity > 0)");
  sub->add_option("--crossover-threshold", opt->crossover_threshold_pct,
                  "channel sweep: R threshold (percent) of the second crossover")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  sub->add_flag("--drop-unpaired", opt->drop_unpaired,
                "drop scenarios missing from some condition (e.g. failed runs) from their whole set, with a warning");
  sub->add_flag("--keep-missed", opt->keep_missed,
                "use the real-time trials that missed real time (by default they are left out, and counted)");
  auto no_clocks = std::make_shared<bool>(false);
  sub->add_flag("--no-clocks", *no_clocks,
                "do not compare a real-time clock's rows (LABEL@realtime_xS) with virtual time side by side");
  sub->add_flag("--no-figures", *no_figures, "do not write or draw the figures");
  sub->add_option("--gnuplot", opt->gnuplot, "gnuplot executable")->capture_default_str();
  sub->add_flag("--quiet", opt->quiet, "no progress messages");
  sub->callback([opt, results_dir, out_dir, no_figures, no_clocks, sub]() {
    if (sub->count("--out") && out_dir->empty())
      throw mrtb::InputError("--out: analysis folder '': the path is empty (give a folder)");
    Options o = *opt;
    o.primary_set_named = sub->count("--primary-set") > 0;
    o.sensitivity_sets_named = sub->count("--sensitivity-sets") > 0;
    o.results_dir = *results_dir;
    o.out_dir = *out_dir;
    o.figures = !*no_figures;
    o.clocks = !*no_clocks;
    run_analysis(o);
  });
}

}  // namespace mrtb::analysis
