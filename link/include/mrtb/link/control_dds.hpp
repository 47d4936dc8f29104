#pragma once
// The DDS side of the control link (control_link.hpp): a stream's two writers, and taking what its
// readers hold. The policy (numbers, dedup, copies, retry rounds) stays in control_link.hpp.
#include <dds/dds.h>

#include "mrtb/link/common.hpp"

namespace mrtb::dds {

// The writers of one control stream, as a StreamSender's transport: the reliable writer (each write
// flushed at once, Internal/WriteBatch, see write_flushed) and the best-effort retry path's (a copy is
// advisory: a failed write only loses it). A message `m` is written as the DDS sample m.sample().
struct ControlWriters {
  dds_entity_t reliable = 0, retry = 0;
  const char* what = "write";
  template <class Msg>
  void write(const Msg& m) const {
    write_flushed(reliable, m.sample(), what);
  }
  template <class Msg>
  void write_copy(const Msg& m) const {
    dds_write(retry, m.sample());
    dds_write_flush(retry);
  }
  // A heartbeat now on the reliable writer: a reader missing a sample NACKs it (NackDelay 0) and the
  // writer retransmits, so the stream's gap closes without waiting for the periodic heartbeat.
  void heartbeat() const {
    dds_assert_liveliness(reliable);
    dds_write_flush(reliable);
  }
};

// Every sample `reader` holds, taken (kBatch at a time) and handed to fn(const Sample&); invalid
// samples (instance state changes) are skipped.
template <class Sample, int kBatch = 32, class Fn>
void take_each(dds_entity_t reader, Fn&& fn) {
  void* buf[kBatch];
  dds_sample_info_t info[kBatch];
  for (;;) {
    buf[0] = nullptr;
    const dds_return_t n = dds_take(reader, buf, info, kBatch, kBatch);
    if (n <= 0) break;
    for (dds_return_t i = 0; i < n; ++i)
      if (info[i].valid_data) fn(*static_cast<const Sample*>(buf[i]));
    dds_return_loan(reader, buf, n);
    if (n < kBatch) break;
  }
}

// A control stream's two readers, the reliable one first: every sample either holds, to
// fn(const Sample&, bool via_copy), for the stream's StreamReceiver.
template <class Sample, int kBatch = 32, class Fn>
void take_stream(dds_entity_t reliable, dds_entity_t retry, Fn&& fn) {
  take_each<Sample, kBatch>(reliable, [&](const Sample& s) { fn(s, false); });
  take_each<Sample, kBatch>(retry, [&](const Sample& s) { fn(s, true); });
}

}  // namespace mrtb::dds
