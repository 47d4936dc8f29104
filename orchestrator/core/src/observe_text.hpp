#pragma once
// Text forms shared by the replay (observe.cpp) and the trajectory picture (picture.cpp).
#include <cstdio>
#include <string>

namespace mrtb::observe_text {

// A robot id as two digits ("07").
inline std::string id2(int r) {
  char b[16];
  std::snprintf(b, sizeof b, "%02d", r);
  return b;
}
// `v` with `prec` decimals.
inline std::string fixed(double v, int prec) {
  char b[48];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

}  // namespace mrtb::observe_text
