#include "mrtb/description/version.hpp"

#include "mrtb_git.h"  // MRTB_GIT_COMMIT, written at build time

namespace mrtb {

std::string mrtb_version() { return MRTB_VERSION; }
std::string mrtb_git_commit() { return MRTB_GIT_COMMIT; }
std::string testbed_version_line() { return "mrtb " + mrtb_version() + " (" + mrtb_git_commit() + ")"; }

}  // namespace mrtb
