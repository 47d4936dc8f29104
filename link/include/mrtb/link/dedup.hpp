#pragma once
// Duplicate suppression for the testbed's retry paths (docs/testbed.md "Transport loss"). Plain C++,
// no DDS: the adapters feed it what their readers take.
//
// A reliable stream (commands world -> agent, reports agent -> world) may also arrive as best-effort
// copies (the retry path): every copy carries the stream's sequence number (1, 2, ... per writer and
// process lifetime). InOrderMerge releases each sequence number exactly once and in order, whichever
// path brought it first; a later copy is a duplicate. Data samples are identified by (sender, seq):
// the receiver's netem shim takes each once (mrtb/netem/netem_shim.hpp).
#include <cstdint>
#include <map>
#include <utility>

namespace mrtb::dds {

template <class T>
class InOrderMerge {
 public:
  // Hands `v` (sequence number `seq` >= 1) and every held item it unblocks to `out(T&&)`, in sequence
  // order. A number already released or held is a duplicate: dropped and counted.
  template <class Out>
  void push(uint64_t seq, T&& v, Out&& out) {
    if (seq < next_ || ahead_.count(seq)) {
      ++duplicates_;
      return;
    }
    if (seq > next_) {  // a copy overtook a gap: hold it until the gap fills (the reliable path fills it)
      ahead_.emplace(seq, std::move(v));
      return;
    }
    out(std::move(v));
    ++next_;
    for (auto it = ahead_.begin(); it != ahead_.end() && it->first == next_; it = ahead_.erase(it)) {
      out(std::move(it->second));
      ++next_;
    }
  }
  uint64_t next() const { return next_; }  // the first number not released yet
  size_t held() const { return ahead_.size(); }
  long long duplicates() const { return duplicates_; }

 private:
  uint64_t next_ = 1;
  std::map<uint64_t, T> ahead_;
  long long duplicates_ = 0;
};

}  // namespace mrtb::dds
