#include "mrtb/core/cell.hpp"

#include <cstdio>

namespace mrtb {
std::string to_string(Cell c) {
  std::string s(1, '(');  // appended piecewise: GCC 12's -Wrestrict misfires on "literal" + std::string&&
  s += std::to_string(c.x);
  s += ',';
  s += std::to_string(c.y);
  s += ')';
  return s;
}
std::string robot_name(int rid) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%02d", rid);
  return buf;
}
}  // namespace mrtb
