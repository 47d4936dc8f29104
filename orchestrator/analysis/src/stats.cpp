#include "mrtb/analysis/stats.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace mrtb::analysis {

std::uint64_t derive_seed(std::uint64_t seed, std::string_view stream) noexcept {
  return splitmix64(seed ^ splitmix64(fnv1a64(stream)));
}

std::uint64_t Rng::below(std::uint64_t n) {
  if (n <= 1) return 0;
  const std::uint64_t lim = (0 - n) % n;  // 2^64 mod n
  for (;;) {
    const std::uint64_t x = eng_();
    if (x >= lim) return x % n;
  }
}

Eigen::MatrixXd bootstrap_counts(Rng& rng, std::size_t n, std::size_t count) {
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(count), static_cast<Eigen::Index>(n));
  for (std::size_t r = 0; r < count; ++r)
    for (std::size_t j = 0; j < n; ++j) w(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(rng.below(n))) += 1.0;
  return w;
}

namespace {
std::vector<double> finite_sorted(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  std::sort(v.begin(), v.end());
  return v;
}
double quantile_of_sorted(const std::vector<double>& v, double p) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const double h = (static_cast<double>(v.size()) - 1.0) * p;
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (h - static_cast<double>(lo)) * (v[hi] - v[lo]);
}
}  // namespace

double percentile(std::vector<double> v, double p) { return quantile_of_sorted(finite_sorted(std::move(v)), p); }

std::pair<double, double> percentiles(std::vector<double> v, double p_lo, double p_hi) {
  const auto s = finite_sorted(std::move(v));
  return {quantile_of_sorted(s, p_lo), quantile_of_sorted(s, p_hi)};
}

int argmin_first(const Eigen::Ref<const Eigen::VectorXd>& means, const std::vector<char>& allowed) {
  int best = -1;
  for (Eigen::Index i = 0; i < means.size(); ++i) {
    if (!allowed[static_cast<std::size_t>(i)]) continue;
    if (best < 0 || means(i) < means(best)) best = static_cast<int>(i);
  }
  return best;
}

std::vector<std::vector<std::size_t>> make_folds(std::size_t n, int folds, std::uint64_t seed) {
  if (folds < 2 || static_cast<std::size_t>(folds) > n) throw std::invalid_argument("make_folds: need 2 <= folds <= n");
  std::vector<std::size_t> p(n);
  std::iota(p.begin(), p.end(), std::size_t{0});
  Rng rng(seed);
  for (std::size_t i = n - 1; i >= 1; --i) std::swap(p[i], p[rng.below(i + 1)]);
  std::vector<std::vector<std::size_t>> out(static_cast<std::size_t>(folds));
  const auto k_count = static_cast<std::size_t>(folds);
  for (std::size_t k = 0; k < k_count; ++k) {
    const std::size_t a = k * n / k_count, b = (k + 1) * n / k_count;
    out[k].assign(p.begin() + static_cast<std::ptrdiff_t>(a), p.begin() + static_cast<std::ptrdiff_t>(b));
  }
  return out;
}

Eigen::MatrixXd fold_sums(const Eigen::MatrixXd& y, const std::vector<std::vector<std::size_t>>& folds) {
  Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(folds.size()), y.cols());
  for (std::size_t k = 0; k < folds.size(); ++k)
    for (std::size_t i : folds[k]) sum.row(static_cast<Eigen::Index>(k)) += y.row(static_cast<Eigen::Index>(i));
  return sum;
}

}  // namespace mrtb::analysis
