// Error type of `mrtb analyze`.
#pragma once

#include "mrtb/core/errors.hpp"

namespace mrtb::analysis {

/// Bad or incomplete input (missing file/column/condition/baseline, unpaired scenario ids, ...).
/// The message is self-contained (names the file and what is missing). An InputError, so `mrtb`
/// reports it like every other bad input (exit status 2).
struct AnalysisInputError : mrtb::InputError {
  using mrtb::InputError::InputError;
};

}  // namespace mrtb::analysis
