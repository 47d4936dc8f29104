#include "mrtb/world/cell.hpp"

#include <cstdio>

namespace mrtb {
std::string to_string(Cell c) { return "(" + std::to_string(c.x) + "," + std::to_string(c.y) + ")"; }
std::string robot_name(int rid) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%02d", rid);
  return buf;
}
}  // namespace mrtb
