#pragma once
// How long this process could not run: a heartbeat thread ticks every kTickNs, and a gap between two
// ticks longer than kMinNs is a stall (the process was not scheduled: a paused or overloaded machine, a
// frozen process). The world's waits for an agent do not count its own stalls (an answer that came
// meanwhile could not have been noticed, and a machine that stops the world usually stops the run's
// agents alike), and a DDS liveliness loss seen just after a stall is not taken as the agent's
// (Cyclone's leases expire on both sides when every process of a run stood still).
#include <atomic>
#include <cstdint>
#include <mutex>
#include <thread>

namespace mrtb::dds {

class StallWatch {
 public:
  static constexpr int64_t kTickNs = 20000000;  // 20 ms
  static constexpr int64_t kMinNs = 250000000;  // gaps above 250 ms are stalls
  // `heartbeat`: start the thread (false: the caller calls tick(), as the unit tests do).
  explicit StallWatch(bool heartbeat = true);
  ~StallWatch();
  StallWatch(const StallWatch&) = delete;
  StallWatch& operator=(const StallWatch&) = delete;

  // One heartbeat at `now` (CLOCK_MONOTONIC ns).
  void tick(int64_t now);
  // The stalled time up to `now`, summed since construction; a gap still open at `now` counts too.
  int64_t stalled_ns(int64_t now) const;
  // When the latest stall ended (`now` if one is still open at `now`); 0: none yet.
  int64_t last_stall_end(int64_t now) const;

 private:
  mutable std::mutex mu_;
  int64_t last_tick_ = 0, total_ = 0, last_end_ = 0;
  int64_t open_gap(int64_t now) const;  // the current gap's stalled part (0 below kMinNs); mu_ held
  std::atomic<bool> stop_{false};
  std::thread heartbeat_;
};

}  // namespace mrtb::dds
