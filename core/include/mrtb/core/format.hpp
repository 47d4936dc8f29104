#pragma once
#include <string>

namespace mrtb {
// Python's repr() of a float: shortest round-trip digits, fixed notation for 1e-4 <= |v| < 1e16,
// ".0" for integral values, "1e+16" style otherwise.
std::string py_repr(double v);

// Length-prefixed fields, "<length>:<bytes>" each: the encoding of a campaign journal's records and of
// a worker process's replies. get_field reads one from [p, end) and advances p; false if malformed.
void put_field(std::string& out, const std::string& field);
bool get_field(const char*& p, const char* end, std::string& field);
}  // namespace mrtb
