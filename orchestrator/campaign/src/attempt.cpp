// One attempt of a run: its rows from the trial outcome, and the bytes a worker process replies with.
#include "attempt.hpp"

#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

#include "mrtb/core/format.hpp"
#include "mrtb/orchestrator/runner.hpp"

namespace mrtb::campaign {

// The attempt's rows from its outcome (completed for the tables, with the run's factor columns).
Attempt attempt_of(TrialOutcome& outc, const TrialSpec& spec, const RunMeta& meta, double seconds) {
  complete_outcome(outc, spec);
  TrialTables tabs;
  append_trial(tabs, spec, outc, meta);
  Attempt a;
  a.status = status_name(outc.status);
  a.error = outc.error;
  a.seconds = seconds;
  const auto tl = tabs.all();
  static_assert(kTables == tl.size(), "one journal table per table of TrialTables");
  std::ostringstream ss;
  for (int t = 0; t < kTables; ++t) {
    if (tl[t]->size() == 0) continue;
    ss.str("");
    ss.clear();
    tl[t]->write_csv(ss);
    std::string text = ss.str();
    const auto nl = text.find('\n');
    a.headers[size_t(t)] = text.substr(0, nl);
    a.rows[size_t(t)] = text.substr(nl + 1);
  }
  return a;
}

// An Attempt as bytes (a worker process's reply), in the journal's field encoding.
std::string encode_attempt(const Attempt& a) {
  std::string out;
  char sec[32];
  std::snprintf(sec, sizeof sec, "%.6f", a.seconds);
  put_field(out, a.status);
  put_field(out, a.error);
  put_field(out, sec);
  for (int t = 0; t < kTables; ++t) {
    put_field(out, a.headers[size_t(t)]);
    put_field(out, a.rows[size_t(t)]);
  }
  return out;
}

// The Attempts of a reply (encode_attempt's, concatenated).
std::vector<Attempt> decode_attempts(const std::string& s) {
  std::vector<Attempt> out;
  const char* p = s.data();
  const char* end = p + s.size();
  while (p != end) {
    Attempt a;
    std::string sec;
    bool ok = get_field(p, end, a.status) && get_field(p, end, a.error) && get_field(p, end, sec);
    for (int t = 0; ok && t < kTables; ++t)
      ok = get_field(p, end, a.headers[size_t(t)]) && get_field(p, end, a.rows[size_t(t)]);
    if (!ok) throw std::runtime_error("a worker process's reply is malformed");
    a.seconds = std::atof(sec.c_str());
    out.push_back(std::move(a));
  }
  return out;
}

}  // namespace mrtb::campaign
