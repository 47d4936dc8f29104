// Error type of `mrtb analyze`.
#pragma once

#include <stdexcept>

namespace mrtb::analysis {

/// Bad or incomplete input (missing file/column/condition/baseline, unpaired scenario ids, ...).
/// The message is self-contained (names the file and what is missing); map it to exit status 2.
struct AnalysisInputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace mrtb::analysis
