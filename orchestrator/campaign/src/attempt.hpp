#pragma once
// Internal to the campaign library: one attempt of a run as the journal records it, and its encoding in
// a worker process's reply.
#include <array>
#include <string>
#include <vector>

#include "mrtb/campaign/journal.hpp"
#include "mrtb/sim/tables.hpp"

namespace mrtb::campaign {

// One attempt of a run as the journal records it: what a worker (a thread, or a worker process)
// computes, filed by the campaign process.
struct Attempt {
  std::string status, error;
  double seconds = 0;
  std::array<std::string, kTables> headers, rows;  // headers[t] empty: table t has no rows
};

// The attempt's rows from its outcome (completed for the tables, with the run's factor columns).
Attempt attempt_of(TrialOutcome& outc, const TrialSpec& spec, const RunMeta& meta, double seconds);
// An Attempt as bytes (a worker process's reply), in the journal's field encoding.
std::string encode_attempt(const Attempt& a);
// The Attempts of a reply (encode_attempt's, concatenated). Throws std::runtime_error when malformed.
std::vector<Attempt> decode_attempts(const std::string& s);

}  // namespace mrtb::campaign
