#pragma once
// A generator whose stream equals CPython's random.Random(seed) (model.md §4.5, appendix A):
// MT19937 seeded by init_by_array, random(), uniform(), expovariate(), getrandbits(), randbelow(),
// sample().
#include <cstdint>
#include <vector>

namespace mrtb {

class PyRandom {
 public:
  explicit PyRandom(uint64_t seed = 0) { seed_int(seed); }
  void seed_int(uint64_t seed);

  uint32_t genrand_uint32();
  double random();  // [0, 1), 53 bits
  double uniform(double lo, double hi) { return lo + (hi - lo) * random(); }
  double expovariate(double lambd);  // -ln(1 - random()) / lambd
  uint32_t getrandbits(int k);       // 1 <= k <= 32
  uint64_t randbelow(uint64_t n);    // n >= 1
  // random.sample(range(n), k): indexes into a population of size n, in draw order.
  std::vector<int> sample_indices(int n, int k);
  uint64_t draws() const { return draws_; }  // 32-bit outputs consumed so far

 private:
  void init_genrand(uint32_t s);
  void init_by_array(const std::vector<uint32_t>& key);
  uint32_t mt_[624];
  int mti_ = 625;
  uint64_t draws_ = 0;
};

}  // namespace mrtb
