// The equality check the allocator tests share: every selected trial of a config run in-process and
// over DDS on one session, tables byte for byte, and no testbed process left after the session.
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "mrtb/orchestrator/config.hpp"
#include "mrtb/sim/trial.hpp"
#include "mrtb/testbed/runner.hpp"
#include "support/trial_util.hpp"

namespace mrtb::test {

// The selected trials of `c`, each in-process and then over DDS (trial folders DIR/trial_N, one
// runner): their tables must be byte-identical; then the session ends, leaving no testbed process.
// `each` sees every trial's spec and in-process outcome for checks of its own.
inline void expect_dds_equals_inproc(const RunConfig& c, const std::string& dir, const std::string& label,
                                     const std::function<void(const TrialSpec&, const TrialOutcome&)>& each = {}) {
  dds::DdsRunnerOptions o;
  o.bin_dir = MRTB_BIN_DIR;
  dds::DdsRunner runner(o);
  const auto scs = load_selected_scenarios(c);
  for (size_t t = 0; t < scs.size(); ++t) {
    const TrialSpec spec = make_trial_spec(c, scs[t]);
    const TrialOutcome ref = run_trial_inproc(spec);
    ASSERT_EQ(ref.status, TrialStatus::Completed) << ref.error;
    if (each) each(spec, ref);
    const TrialOutcome got = runner.run(c, spec, dir + "/trial_" + std::to_string(t));
    ASSERT_NE(got.status, TrialStatus::Error) << got.error;
    EXPECT_EQ(tables_text(spec, ref), tables_text(spec, got)) << label << ", dds, trial " << t;
  }
  const uint64_t sid = runner.last_stats().session_id;
  runner.end_session();
  EXPECT_TRUE(dds::find_testbed_processes(dds::run_id_hex(sid)).empty());
}

}  // namespace mrtb::test
