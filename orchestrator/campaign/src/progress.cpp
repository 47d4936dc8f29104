#include "progress.hpp"

#include <unistd.h>

#include <cstdio>
#include <iostream>

namespace mrtb::campaign {

namespace {
double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string hms(double s) {
  if (!(s >= 0) || s > 1e8) return "--:--:--";
  long v = long(s + 0.5);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", v / 3600, (v / 60) % 60, v % 60);
  return buf;
}
}  // namespace

ProgressDisplay::ProgressDisplay(ProgressMode mode, std::string campaign, size_t total, size_t done_before,
                                 double interval_s)
    : mode_(mode),
      name_(std::move(campaign)),
      total_(total),
      done_before_(done_before),
      interval_s_(interval_s),
      t_run_(Clock::now()),
      last_line_(Clock::now()) {
  if (mode_ == ProgressMode::Auto) mode_ = ::isatty(STDERR_FILENO) ? ProgressMode::Bar : ProgressMode::Lines;
  if (mode_ == ProgressMode::Lines) {
    last_decile_ = total_ ? int(100.0 * double(done_before_) / double(total_) / 10.0) : 10;
    if (done_before_)
      std::cerr << "campaign " << name_ << ": resuming, " << done_before_ << "/" << total_
                << " runs already in the journal\n";
  }
}

void ProgressDisplay::update(size_t ran, size_t failed, bool final_line) {
  if (mode_ == ProgressMode::None) return;
  const size_t d = done_before_ + ran;
  const double el = since(t_run_);
  const double rate = el > 0 ? double(ran) / el : 0;
  const size_t left = total_ > d ? total_ - d : 0;
  const double eta = rate > 0 ? double(left) / rate : -1;
  const double pct = total_ ? 100.0 * double(d) / double(total_) : 100.0;
  char line[256];
  if (mode_ == ProgressMode::Bar) {
    const int width = 30;
    int fill = int(pct / 100.0 * width + 1e-9);
    std::string bar(size_t(fill), '#');
    bar += std::string(size_t(width - fill), '.');
    std::snprintf(line, sizeof line, "\r\033[K[%s] %zu/%zu (%.1f%%) %.1f runs/s ETA %s%s%s", bar.c_str(), d, total_,
                  pct, rate, hms(eta).c_str(), failed ? (" failed " + std::to_string(failed)).c_str() : "",
                  final_line ? "\n" : "");
    std::cerr << line << std::flush;
  } else {
    const int decile = int(pct / 10.0);
    if (final_line ? d == last_printed_ : (since(last_line_) < interval_s_ && decile == last_decile_)) return;
    last_line_ = Clock::now();
    last_decile_ = decile;
    last_printed_ = d;
    std::snprintf(line, sizeof line, "campaign %s: %zu/%zu runs (%.1f%%), %.1f runs/s, ETA %s, %zu failed\n",
                  name_.c_str(), d, total_, pct, rate, hms(eta).c_str(), failed);
    std::cerr << line << std::flush;
  }
}

}  // namespace mrtb::campaign
