// The `mrtb analyze RESULTS_DIR` subcommand.
#pragma once

#include <CLI/CLI.hpp>

#include "mrtb/analysis/error.hpp"  // struct AnalysisInputError : std::runtime_error

namespace mrtb::analysis {

/// Adds the `analyze` subcommand (options --out, --seed, --resamples, --reps, --folds,
/// --primary-set, --sensitivity-sets, --ideal-channel, --loss-channel, --no-figures, --gnuplot,
/// --quiet) and its callback, which runs run_analysis() and throws AnalysisInputError on bad input.
void add_analyze_command(CLI::App& app);

}  // namespace mrtb::analysis
