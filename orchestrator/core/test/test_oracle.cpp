// The oracle slice: the first 20 stored trials of every one of the 36 study conditions must be
// reproduced exactly (the full 10,800 run under the ctest label `oracle_full`).
#include <gtest/gtest.h>

#include "mrtb/orchestrator/oracle.hpp"
#include "mrtb/sim/trial.hpp"

using namespace mrtb;

TEST(Oracle, First20TrialsOfEveryConditionMatchTheStoredStudy) {
  OracleOptions o;
  o.reference_csv = std::string(MRTB_SOURCE_DIR) + "/data/reference/reference_horizon_trials.csv";
  o.scenario_csv = std::string(MRTB_SOURCE_DIR) + "/configs/scenarios/known_visit_10target_300.csv";
  o.first_trial = 0;
  o.last_trial = 19;
  auto res = run_oracle(o);
  ASSERT_EQ(res.size(), 36u);
  for (auto& c : res) {
    EXPECT_EQ(c.compared, 20) << c.allocator << " B=" << c.bundle << " " << c.channel;
    EXPECT_EQ(c.matched, c.compared) << c.allocator << " B=" << c.bundle << " " << c.channel
                                     << " first mismatch: trial "
                                     << (c.mismatches.empty() ? -1 : c.mismatches[0].trial_id) << " "
                                     << (c.mismatches.empty() || c.mismatches[0].diffs.empty()
                                             ? ""
                                             : c.mismatches[0].diffs[0]);
  }
}

TEST(Oracle, HipcProvenanceMapFollowsTheFirstFailingTrials) {
  EXPECT_EQ(study_hipc_variant(2, "bernoulli", 78), HipcStallRecovery::ResetOnly);
  EXPECT_EQ(study_hipc_variant(2, "bernoulli", 79), HipcStallRecovery::MarkPeers);
  EXPECT_EQ(study_hipc_variant(8, "bernoulli", 5), HipcStallRecovery::MarkPeers);
  EXPECT_EQ(study_hipc_variant(1, "bernoulli", 299), HipcStallRecovery::ResetOnly);
  EXPECT_EQ(study_hipc_variant(12, "ideal", 299), HipcStallRecovery::ResetOnly);
}

// The regression trials of model.md §16 with the schedule (HEAD) rule: ACBBA B=3 Bernoulli trial 0
// quarantines twice and gives J_sum 89 instead of the legacy 84.
TEST(Oracle, BlockedGoalRuleSwitchChangesTheKnownTrial) {
  auto sc = load_scenarios(std::string(MRTB_SOURCE_DIR) + "/configs/scenarios/known_visit_10target_300.csv", 19,
                           edge_even_starts(19, 4), 1);
  TrialSpec s;
  s.starts = edge_even_starts(19, 4);
  s.scenario = sc[0];
  s.seed = 0;
  s.allocator.name = "acbba";
  s.allocator.bundle_length = 3;
  s.channel.loss = netem::BernoulliLoss{0.25};
  s.shell.blocked_goal_rule = BlockedGoalRule::Legacy;
  auto legacy = run_trial_inproc(s);
  long js = 0;
  for (auto& c : legacy.truth->credit()) js += c.steps_total;
  EXPECT_EQ(js, 84);
  s.shell.blocked_goal_rule = BlockedGoalRule::Schedule;
  auto head = run_trial_inproc(s);
  js = 0;
  int q = 0;
  for (auto& c : head.truth->credit()) js += c.steps_total;
  for (auto& c : head.shell) q += c.blocked_task_quarantines;
  EXPECT_EQ(js, 89);
  EXPECT_EQ(q, 2);
}
