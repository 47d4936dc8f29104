#pragma once
#include <string>

namespace mrtb {
// Python's repr() of a float: shortest round-trip digits, fixed notation for 1e-4 <= |v| < 1e16,
// ".0" for integral values, "1e+16" style otherwise.
std::string py_repr(double v);
}  // namespace mrtb
