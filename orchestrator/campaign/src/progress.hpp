#pragma once
// The campaign's progress display (stderr): a bar on a terminal, plain lines otherwise (at most every
// `interval_s` and at every 10 %), or nothing. Separate from the executor, which only reports counts.
#include <chrono>
#include <string>

#include "mrtb/campaign/execute.hpp"

namespace mrtb::campaign {

class ProgressDisplay {
 public:
  // `total` runs in the campaign (or shard), `done_before` of them finished in earlier sessions.
  ProgressDisplay(ProgressMode mode, std::string campaign, size_t total, size_t done_before, double interval_s);
  ProgressMode mode() const { return mode_; }
  // `ran`: runs finished (final) in this session, `failed` of them failed; `final_line` at the end.
  void update(size_t ran, size_t failed, bool final_line);

 private:
  using Clock = std::chrono::steady_clock;
  ProgressMode mode_;
  std::string name_;
  size_t total_, done_before_;
  double interval_s_;
  Clock::time_point t_run_, last_line_;
  int last_decile_ = -1;
  size_t last_printed_ = size_t(-1);
};

}  // namespace mrtb::campaign
