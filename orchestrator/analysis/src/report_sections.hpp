// Internal to report.md of `mrtb analyze`: the parts the two-channel report (report.cpp) and the
// channel-sweep report (report_sweep.cpp) share.
#pragma once

#include "output_internal.hpp"

#include <ostream>
#include <string>

namespace mrtb::analysis::output {

/// "# <what> of campaign `NAME`\n\n" from the results' manifest, or "# <fallback>\n\n" without one.
std::string title(const Options& opt, const std::string& what, const std::string& fallback);
/// The settings rows from the primary set to the tested B values; the last row is left open.
void set_rows(std::ostream& o, const Dataset& d);
/// The settings rows from the input counts to the cross-fitting size.
void input_rows(std::ostream& o, const Dataset& d, const Options& opt);
/// "## Warnings" with a bullet per warning, or "None.".
void warnings_section(std::ostream& o, const Results& r);

}  // namespace mrtb::analysis::output
