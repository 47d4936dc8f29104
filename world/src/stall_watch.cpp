#include "mrtb/world/stall_watch.hpp"

#include <chrono>

#include "mrtb/link/common.hpp"

namespace mrtb::dds {

StallWatch::StallWatch(bool heartbeat) : last_tick_(mono_ns()) {
  if (heartbeat)
    heartbeat_ = std::thread([this] {
      while (!stop_.load(std::memory_order_relaxed)) {
        std::this_thread::sleep_for(std::chrono::nanoseconds(kTickNs));
        tick(mono_ns());
      }
    });
}

StallWatch::~StallWatch() {
  stop_.store(true);
  if (heartbeat_.joinable()) heartbeat_.join();
}

int64_t StallWatch::open_gap(int64_t now) const {
  const int64_t gap = now - last_tick_;
  return gap > kMinNs ? gap - kTickNs : 0;
}

void StallWatch::tick(int64_t now) {
  std::lock_guard<std::mutex> l(mu_);
  if (now <= last_tick_) return;
  if (const int64_t s = open_gap(now); s > 0) {
    total_ += s;
    last_end_ = now;
  }
  last_tick_ = now;
}

int64_t StallWatch::stalled_ns(int64_t now) const {
  std::lock_guard<std::mutex> l(mu_);
  return total_ + open_gap(now);
}

int64_t StallWatch::last_stall_end(int64_t now) const {
  std::lock_guard<std::mutex> l(mu_);
  return open_gap(now) > 0 ? now : last_end_;
}

}  // namespace mrtb::dds
