#pragma once
// The version strings of this build: recorded with every run, printed by every program's --version.
#include <string>

namespace mrtb {

std::string mrtb_version();     // the project version, "0.2.0"
std::string mrtb_git_commit();  // the commit built (read at build time)
// What `mrtb --version`, `mrtb-world --version` and `mrtb-agent --version` print (the ssh launcher
// compares it): "mrtb VERSION (COMMIT)".
std::string testbed_version_line();

}  // namespace mrtb
