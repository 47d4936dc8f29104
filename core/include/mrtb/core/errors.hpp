#pragma once
#include <stdexcept>
#include <string>

namespace mrtb {
// Bad user input (config, scenario file, campaign file): a one-line message naming the file, the
// line or key, and the reason. The command-line tool maps it to exit status 2.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
}  // namespace mrtb
