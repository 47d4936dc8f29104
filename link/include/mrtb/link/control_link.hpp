#pragma once
// The reliable control link between the world and each agent (docs/testbed.md "Transport loss"): the
// command stream world -> agent and the report stream agent -> world. Plain C++, no DDS: the policy of
// both ends, written once; the processes wire it to their DDS writers and readers (control_dds.hpp).
//
//  * StreamSender numbers each message of its stream (1, 2, ... per process lifetime), keeps the last
//    one as written and writes it on the reliable path and, once copies are on, at once as a
//    best-effort copy; a retry re-sends the kept message as is (same sequence number).
//  * StreamReceiver takes each number once and in order, whichever path brought it first
//    (InOrderMerge), and says when a copy released a message (its reliable original was lost).
//  * CopiesSwitch turns the copies on for the session after kCopiesAfter messages only their copy
//    brought (the world's count), or when the peer says so (the agent follows the world's word).
//  * RetryRounds schedules one wait's retry rounds: the first after a delay, then at intervals
//    growing 1.25 x up to a cap; EventTimes derives both from the world's measured event times.
//
// A Transport for StreamSender has write(const Msg&) (the reliable path) and write_copy(const Msg&)
// (the best-effort retry path, advisory: a failed copy costs nothing but the next round).
#include <algorithm>
#include <cstdint>
#include <limits>
#include <vector>

#include "mrtb/link/dedup.hpp"

namespace mrtb::dds {

template <class Msg>
class StreamSender {
 public:
  // The next message's number; the caller then builds the message in last() and writes it.
  uint64_t next_seq() { return ++seq_; }
  uint64_t sent() const { return seq_; }  // numbers given so far
  // The storage the current message is built in (and kept in, for re-sends).
  Msg& last() { return last_; }
  const Msg& last() const { return last_; }
  // Writes last() on the reliable path, and as a copy too when `copies`.
  template <class Transport>
  void write(Transport& t, bool copies) {
    t.write(last_);
    if (copies) t.write_copy(last_);
  }
  // The kept message once more as a copy, if one was sent at all. True when it was re-sent.
  template <class Transport>
  bool resend(Transport& t) {
    if (seq_ == 0) return false;
    t.write_copy(last_);
    return true;
  }
  // The peer lacks every number from `first_lacking` on: re-sends the kept message if it is one of them.
  template <class Transport>
  bool resend_if_lacking(uint64_t first_lacking, Transport& t) {
    return seq_ > 0 && seq_ >= first_lacking && resend(t);
  }

 private:
  uint64_t seq_ = 0;
  Msg last_{};
};

template <class T>
class StreamReceiver {
 public:
  // Hands `v` (number `seq`) and every held message it unblocks to out(T&&), in order. True when a
  // copy (`via_copy`) released messages: its reliable original was lost in transport.
  template <class Out>
  bool push(uint64_t seq, T&& v, bool via_copy, Out&& out) {
    const uint64_t before = merge_.next();
    merge_.push(seq, std::move(v), out);
    return via_copy && merge_.next() != before;
  }
  uint64_t first_lacking() const { return merge_.next(); }  // what a retry asks the peer for
  size_t held() const { return merge_.held(); }
  long long duplicates() const { return merge_.duplicates(); }  // second copies dropped (lifetime)

 private:
  InOrderMerge<T> merge_;
};

// One end of the control link: the stream it sends (the world: commands; an agent: reports) and the
// stream it receives from the other end.
template <class Out, class In>
struct ControlLink {
  StreamSender<Out> out;
  StreamReceiver<In> in;
};

// Copies of everything once transport loss is seen; sticky for the session.
class CopiesSwitch {
 public:
  static constexpr long long kCopiesAfter = 3;
  // A message released by its copy. True when this one turns the copies on.
  bool copy_first() {
    if (++copy_first_ < kCopiesAfter || on_) return false;
    on_ = true;
    return true;
  }
  void follow(bool peer_on) { on_ = on_ || peer_on; }  // the peer's word (Command.copies)
  bool on() const { return on_; }
  long long copy_first_count() const { return copy_first_; }

 private:
  bool on_ = false;
  long long copy_first_ = 0;
};

// The retry rounds of one wait: the first round `first` after its start, then at intervals growing
// 1.25 x, at most `max_interval`. Times in ns on any monotonic clock.
class RetryRounds {
 public:
  static constexpr int64_t kNever = std::numeric_limits<int64_t>::max();
  // `enabled` false: no round at all (next() is kNever).
  RetryRounds(int64_t start, int64_t first, int64_t max_interval, bool enabled)
      : step_(first), max_(max_interval), next_(enabled ? start + first : kNever) {}
  int64_t next() const { return next_; }
  // True when a round is due at `now` (the caller runs it); the next one is then scheduled.
  bool due(int64_t now) {
    if (now < next_) return false;
    if (rounds_++ == 0) first_round_ = now;
    step_ = std::min<int64_t>(step_ + step_ / 4, max_);
    next_ = now + step_;
    return true;
  }
  int rounds() const { return rounds_; }
  int64_t first_round() const { return first_round_; }  // when the first round ran (rounds() > 0)

 private:
  int64_t step_, max_, next_;
  int rounds_ = 0;
  int64_t first_round_ = 0;
};

// The world's event times (wall ns from a WAKE to its STEP report), which pace the retry rounds: the
// first round after kRetryFactor x the 10th percentile of the loss-free event times, within
// [kRetryMinNs, kRetryFirstMaxNs]; then intervals growing to at most kRetryIntervalFactor x that
// percentile within [kRetryMaxIntervalNs, kRetryMaxIntervalCapNs]. Both scale with the events, so a
// slow link (a rate-limited host, events of tens of ms) is not flooded with retry copies that its own
// queue then drops. Per robot (a robot behind a slow link has slow events; its rounds wait for its own
// pace) once it has 8 events, else the session's; the percentiles are kept across the session's
// trials. The median paces the world's progress timeout.
class EventTimes {
 public:
  static constexpr int64_t kRetryFactor = 2, kRetryIntervalFactor = 4;
  static constexpr int64_t kRetryMinNs = 500000, kRetryFirstMaxNs = 200000000, kRetryMaxIntervalNs = 4000000,
                           kRetryMaxIntervalCapNs = 1000000000;

  // A new trial: its times start empty; the percentiles of the session stay.
  void begin_trial(int robots) {
    all_.clear();
    all_.reserve(1024);
    by_robot_.assign(size_t(robots), {});
    fast_by_robot_.resize(size_t(robots), 0);
    median_ = 0;
  }
  void note(int robot, int64_t ns);
  const std::vector<int64_t>& trial() const { return all_; }  // the trial's times in event order
  int64_t median() const { return median_; }                  // of the trial so far (0: none yet)
  int64_t fast(int robot) const {  // robot's 10th percentile, or the session's (robot < 0: the session's)
    const int64_t own = robot >= 0 && size_t(robot) < fast_by_robot_.size() ? fast_by_robot_[size_t(robot)] : 0;
    return own > 0 ? own : fast_;
  }
  int64_t retry_after(int robot) const {
    return std::clamp<int64_t>(kRetryFactor * fast(robot), kRetryMinNs, kRetryFirstMaxNs);
  }
  int64_t retry_interval_max(int robot) const {
    return std::clamp<int64_t>(kRetryIntervalFactor * fast(robot), kRetryMaxIntervalNs, kRetryMaxIntervalCapNs);
  }

 private:
  std::vector<int64_t> all_;
  std::vector<std::vector<int64_t>> by_robot_;
  std::vector<int64_t> fast_by_robot_;
  int64_t fast_ = 0, median_ = 0;
};

}  // namespace mrtb::dds
