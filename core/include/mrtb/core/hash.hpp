// The project's two non-cryptographic hashes, in one place: 64-bit FNV-1a (names and texts -> 64 bits:
// campaign fingerprints, analysis stream names) and splitmix64 (mixing seeds and counters: netem's
// counter-based draws, analysis stream seeds).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

namespace mrtb {

// FNV-1a's standard 64-bit offset basis and prime.
inline constexpr uint64_t kFnv1aOffsetBasis = 14695981039346656037ULL;
inline constexpr uint64_t kFnv1aPrime = 1099511628211ULL;

// 64-bit FNV-1a of `n` bytes, continuing from `h` (chain calls to hash several pieces).
inline uint64_t fnv1a64(const void* data, size_t n, uint64_t h = kFnv1aOffsetBasis) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < n; ++i) {
    h ^= p[i];
    h *= kFnv1aPrime;
  }
  return h;
}
inline uint64_t fnv1a64(std::string_view s, uint64_t h = kFnv1aOffsetBasis) { return fnv1a64(s.data(), s.size(), h); }

// The splitmix64 finaliser (a bijective 64-bit mix).
inline constexpr uint64_t mix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}
// splitmix64's golden-ratio increment.
inline constexpr uint64_t kSplitmixGamma = 0x9E3779B97F4A7C15ULL;
// One splitmix64 step from state x: mix64(x + gamma).
inline constexpr uint64_t splitmix64(uint64_t x) { return mix64(x + kSplitmixGamma); }

}  // namespace mrtb
