// Ways for a test to die of a fatal signal (the fatal-signal report's tests and the crashing test
// plugin): a write to an unmapped address in the first page (SIGSEGV; not through a null pointer,
// which UBSan stops before it faults), abort() (SIGABRT), unbounded recursion (a stack overflow,
// SIGSEGV). volatile: the compiler can prove neither the address bad nor the recursion endless, and
// emits both.
#pragma once

#include <cstdlib>
#include <string>

namespace mrtb::test {

inline constexpr unsigned long kBadAddress = 0x10;
inline int* volatile g_bad = reinterpret_cast<int*>(kBadAddress);
inline volatile bool g_deeper = true;

inline int recurse(int depth) {
  volatile char pad[1024];
  pad[0] = char(depth);
  if (!g_deeper) return pad[0];
  return recurse(depth + 1) + pad[0];
}

// how: segv | abort | stack
inline void crash(const std::string& how) {
  if (how == "abort") std::abort();
  if (how == "stack") (void)recurse(0);
  *g_bad = 42;
}

}  // namespace mrtb::test
