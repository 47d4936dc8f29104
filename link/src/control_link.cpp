#include "mrtb/link/control_link.hpp"

namespace mrtb::dds {

namespace {
bool on_schedule(size_t n) { return (n & (n - 1)) == 0 || n % 1024 == 0; }  // 1, 2, 4, ... then every 1024

// The 10th percentile of `v` on on_schedule's sizes (else `p10` unchanged); an earlier value is kept
// until `v` has 8 samples.
void update_p10(const std::vector<int64_t>& v, int64_t& p10) {
  const size_t n = v.size();
  if (!on_schedule(n)) return;
  if (p10 != 0 && n < 8) return;
  std::vector<int64_t> w = v;
  std::nth_element(w.begin(), w.begin() + long(n / 10), w.end());
  p10 = w[n / 10];
}
}  // namespace

void EventTimes::note(int robot, int64_t ns) {
  by_robot_[size_t(robot)].push_back(ns);
  update_p10(by_robot_[size_t(robot)], fast_by_robot_[size_t(robot)]);
  all_.push_back(ns);
  update_p10(all_, fast_);
  const size_t n = all_.size();
  if (on_schedule(n)) {  // the median on update_p10's schedule
    std::vector<int64_t> v = all_;
    std::nth_element(v.begin(), v.begin() + long(n / 2), v.end());
    median_ = v[n / 2];
  }
}

}  // namespace mrtb::dds
