// Deterministic resampling primitives of `mrtb analyze` (see docs/analysis.md).
#pragma once

#include <Eigen/Dense>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <random>
#include <string_view>
#include <utility>
#include <vector>

#include "mrtb/core/hash.hpp"

namespace mrtb::analysis {

/// Resamples per count-matrix chunk of the paired bootstrap (analyze.cpp, clocks.cpp).
inline constexpr std::size_t kBootstrapChunk = 1000;

/// 100 (num / den - 1): by how many percent num exceeds den; NaN when den is 0.
inline double pct_ratio(double num, double den) {
  return den == 0.0 ? std::numeric_limits<double>::quiet_NaN() : 100.0 * (num / den - 1.0);
}

/// Stream names are hashed with FNV-1a and mixed with splitmix64 (mrtb/core/hash.hpp).
using mrtb::fnv1a64;
using mrtb::splitmix64;
/// Seed of the named stream: splitmix64(seed ^ splitmix64(fnv1a64(stream))).
std::uint64_t derive_seed(std::uint64_t seed, std::string_view stream) noexcept;

/// std::mt19937_64 with a library-independent unbiased integer mapping.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : eng_(seed) {}
  /// Uniform integer in [0, n), n >= 1: draw x = eng() until x >= (2^64 mod n), return x mod n.
  std::uint64_t below(std::uint64_t n);
  std::uint64_t next() { return eng_(); }

 private:
  std::mt19937_64 eng_;
};

/// Bootstrap count matrix (rows = resamples, columns = scenario rows 0..n-1) for resamples
/// [first, first + count) of the stream: resample r draws n indices with Rng::below(n) and counts
/// them. Generating resamples in chunks gives the same values as generating them all at once,
/// provided the same Rng is used for consecutive chunks.
Eigen::MatrixXd bootstrap_counts(Rng& rng, std::size_t n, std::size_t count);

/// Percentile p in [0,1] of the finite values of v (Hyndman-Fan type 7, linear interpolation
/// between order statistics: h = (m-1) p). NaN if there is no finite value.
double percentile(std::vector<double> v, double p);
// Two percentiles of the same values (one sort), e.g. the ends of a 95% interval.
std::pair<double, double> percentiles(std::vector<double> v, double p_lo, double p_hi);

/// Index of the smallest value of `means` among the allowed positions (allowed[i] != 0); exact ties
/// go to the smaller index (the B values are sorted ascending, so to the smaller B). -1 if none.
int argmin_first(const Eigen::Ref<const Eigen::VectorXd>& means, const std::vector<char>& allowed);

/// Fold structure of one cross-fitting repetition: a seeded Fisher-Yates permutation of the row
/// positions 0..n-1 (Rng seeded with `seed`; for i = n-1 down to 1 swap p[i], p[below(i+1)]),
/// split into `folds` contiguous near-equal parts: fold k holds p[floor(k n / K) .. floor((k+1) n / K)).
std::vector<std::vector<std::size_t>> make_folds(std::size_t n, int folds, std::uint64_t seed);

/// Per fold k, the sum of the rows of y that fold k holds, added in the fold's order (folds x columns).
Eigen::MatrixXd fold_sums(const Eigen::MatrixXd& y, const std::vector<std::vector<std::size_t>>& folds);

}  // namespace mrtb::analysis
