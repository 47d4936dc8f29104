#pragma once
// The netem shim of one receiver (a robot agent of the DDS testbed): between the transport's data
// reader and the robot, it holds the samples that arrive and releases or discards each as the channel
// decided, in delivery order. Plain C++, no transport and no robot types: the payload is a template
// parameter (the agent's robot Message), samples are named by (sender, seq), and the agent feeds the
// shim what its readers take and hands what it releases to the robot (docs/testbed.md, "Processes and
// protocol" step 3, "Transport loss", "Real time").
//
// Virtual time: the world decides every fate. A sample is held until the world's WAKE names it to
// deliver (released in the WAKE's order) or to drop (discarded now, or at its arrival if the decision
// came first). Each (sender, seq) is taken once per trial: a second copy (a late reliable original or
// a retry copy) is a duplicate, dropped and counted.
//
// Real time: the shim decides each arriving sample itself with the channel model's local decisions
// (counter-based: a fate does not depend on the order in which the senders' samples interleave;
// reliable DDS hands each sender's samples over in seq order, as Gilbert-Elliott's chain needs),
// holds a delivered one until its due time (publish time + drawn delay, simulated seconds) and
// releases the due samples in (due, sender, seq) order; it records every delivery (sender, emulated
// delay, arrival - due: the testbed judges lateness against its tolerance) and the transport latencies
// the agent measured.
#include <algorithm>
#include <cstdint>
#include <functional>
#include <optional>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

#include "mrtb/netem/channel.hpp"

namespace mrtb::netem {

// Data samples seen in a trial, per sender: every sequence number up to a contiguous watermark plus the
// ones above it (each sender's samples all reach every peer eventually, so the set stays small).
class SeenSamples {
 public:
  // True the first time (sender, seq) is offered, false for every later copy.
  bool first(int sender, uint32_t seq);
  void clear() { per_.clear(); }

 private:
  struct Per {
    uint32_t upto = 0;
    std::unordered_set<uint32_t> above;
  };
  std::unordered_map<int, Per> per_;
};

// The real-time decision of one (sample, receiver): the channel model's local source, for one receiver.
class RealtimeDecider {
 public:
  // The channel of `cfg` with local decisions and no trace (the trial's seed and id key the counters).
  RealtimeDecider(ChannelConfig cfg, int robots, int receiver, uint64_t seed, int trial_id);
  struct Fate {
    bool delivered = false;
    double due = 0;                // delivered: publish time + the drawn delay
    DropWhy why = DropWhy::Model;  // dropped: the cut or the model
  };
  // `category` is the channel category; `sent_at` the publish time (simulated seconds).
  Fate decide(int sender, uint32_t seq, int category, double sent_at);

 private:
  Channel channel_;
  int receiver_;
  PyRandom unused_{0};  // the local source never draws from the stream it is handed
};

// What became of an arriving sample.
enum class Arrival : uint8_t {
  Held,       // kept until its release
  Discarded,  // dropped: the world's decision came first (virtual time) or the channel dropped it (real time)
  Duplicate,  // a second copy of a sample taken already (virtual time)
  Clash,      // the same (sender, seq) is held already: not a copy the testbed makes (a misbehaving sender)
};

template <class Payload>
class NetemShim {
 public:
  using Ref = std::pair<int, uint32_t>;  // (sender, seq)

  // A fresh trial in virtual time: nothing held, no decision pending, nothing seen, counters zero.
  void reset() {
    held_.clear();
    to_drop_.clear();
    seen_.clear();
    heap_.clear();
    decider_.reset();
    discarded_ = duplicates_ = 0;
    latency_ms_.clear();
    deliveries_.clear();
  }
  // The trial runs in real time from now on: every arrival is decided by the channel of `cfg`.
  void start_realtime(const ChannelConfig& cfg, int robots, int receiver, uint64_t seed, int trial_id) {
    heap_.clear();
    decider_.emplace(cfg, robots, receiver, seed, trial_id);
  }
  bool realtime() const { return decider_.has_value(); }

  // ---- virtual time ----
  Arrival arrive(int sender, uint32_t seq, Payload&& p) {
    if (!seen_.first(sender, seq)) {
      ++duplicates_;
      return Arrival::Duplicate;
    }
    const uint64_t k = key_of(sender, seq);
    if (to_drop_.erase(k)) {
      ++discarded_;
      return Arrival::Discarded;
    }
    return held_.emplace(k, std::move(p)).second ? Arrival::Held : Arrival::Clash;
  }
  bool holds(int sender, uint32_t seq) const { return held_.count(key_of(sender, seq)) > 0; }
  // The held sample (sender, seq), taken out; nothing if it has not arrived.
  std::optional<Payload> take(int sender, uint32_t seq) {
    auto it = held_.find(key_of(sender, seq));
    if (it == held_.end()) return std::nullopt;
    std::optional<Payload> p(std::move(it->second));
    held_.erase(it);
    return p;
  }
  // The world dropped (sender, seq): discarded now if held, else at its arrival.
  void drop(int sender, uint32_t seq) {
    const uint64_t k = key_of(sender, seq);
    if (held_.erase(k))
      ++discarded_;
    else
      to_drop_.insert(k);
  }
  // A WAKE's decisions: each sample of `deliver` to out(Payload&&) in the order given, calling
  // pump(sender, seq) while it has not arrived (pump feeds the arrivals; it throws to give up); then
  // each sample of `drop` dropped.
  template <class Pump, class Out>
  void wake(const std::vector<Ref>& deliver, const std::vector<Ref>& drop_refs, Pump&& pump, Out&& out) {
    for (auto [s, q] : deliver) {
      std::optional<Payload> p;
      while (!(p = take(s, q))) pump(s, q);
      out(std::move(*p));
    }
    for (auto [s, q] : drop_refs) drop(s, q);
  }

  // ---- real time ----
  struct RtArrival {
    Arrival what = Arrival::Held;
    DropWhy why = DropWhy::Model;  // Discarded: why the channel dropped it
  };
  // A sample arriving at `arrival` (simulated seconds) with channel category `category`, published at
  // `sent_at`; `latency_ms` the transport latency the agent measured, if it could.
  RtArrival arrive_realtime(int sender, uint32_t seq, int category, double sent_at, double arrival,
                            std::optional<double> latency_ms, Payload&& p) {
    if (latency_ms) latency_ms_.push_back(*latency_ms);
    const uint64_t k = key_of(sender, seq);
    if (held_.count(k)) return {Arrival::Clash, DropWhy::Model};
    const RealtimeDecider::Fate f = decider_->decide(sender, seq, category, sent_at);
    if (!f.delivered) {
      ++discarded_;
      return {Arrival::Discarded, f.why};
    }
    deliveries_.push_back(Delivery{sender, f.due - sent_at, arrival - f.due});
    held_.emplace(k, std::move(p));
    heap_.push_back(Due{f.due, sender, seq});
    std::push_heap(heap_.begin(), heap_.end(), std::greater<Due>());
    return {Arrival::Held, DropWhy::Model};
  }
  struct Released {
    int sender;
    uint32_t seq;
    double due;
  };
  // A sample the channel delivered (real time), in simulated seconds: its emulated delay (due -
  // publish) and its lateness (arrival - due; negative when it came early and was held).
  struct Delivery {
    int sender;
    double delay;
    double lateness;
  };
  // Every held sample due by `now` to out(Payload&&, const Released&), in (due, sender, seq) order.
  template <class Out>
  void release_due(double now, Out&& out) {
    while (!heap_.empty() && heap_.front().due <= now) {
      std::pop_heap(heap_.begin(), heap_.end(), std::greater<Due>());
      const Due h = heap_.back();
      heap_.pop_back();
      std::optional<Payload> p = take(h.sender, h.seq);
      if (!p) continue;
      out(std::move(*p), Released{h.sender, h.seq, h.due});
    }
  }

  // ---- counters of the trial ----
  size_t held() const { return held_.size(); }
  long long discarded() const { return discarded_; }    // dropped by a decision (the world's or the channel's)
  long long duplicates() const { return duplicates_; }  // second copies dropped (virtual time)
  long long delivered() const { return (long long)deliveries_.size(); }  // real time: decided delivered
  const std::vector<Delivery>& deliveries() const { return deliveries_; }  // real time, in arrival order
  const std::vector<double>& latency_ms() const { return latency_ms_; }  // real time, in arrival order

 private:
  static uint64_t key_of(int s, uint32_t q) { return (uint64_t(uint32_t(s)) << 32) | q; }
  struct Due {
    double due;
    int sender;
    uint32_t seq;
    bool operator>(const Due& o) const {
      return due != o.due ? due > o.due : sender != o.sender ? sender > o.sender : seq > o.seq;
    }
  };
  std::unordered_map<uint64_t, Payload> held_;
  std::unordered_set<uint64_t> to_drop_;
  SeenSamples seen_;
  std::vector<Due> heap_;  // real time: min-heap by (due, sender, seq); payloads in held_
  std::optional<RealtimeDecider> decider_;
  long long discarded_ = 0, duplicates_ = 0;
  std::vector<double> latency_ms_;
  std::vector<Delivery> deliveries_;
};

}  // namespace mrtb::netem
