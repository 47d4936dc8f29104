#include "mrtb/orchestrator/oracle.hpp"

#include <algorithm>
#include <map>

#include "mrtb/core/errors.hpp"
#include "mrtb/core/format.hpp"
#include "mrtb/sim/tables.hpp"
#include "mrtb/sim/trial.hpp"

namespace mrtb {

HipcStallRecovery study_hipc_variant(int bundle, const std::string& channel, int trial_id) {
  // First trial that stagnated under 87b9005 per Bernoulli condition; the run was resumed with the
  // fixed code from that trial on. No ideal or B = 1 condition failed.
  static const std::map<int, int> first_fail{{2, 79}, {3, 202}, {5, 134}, {8, 5}, {12, 106}};
  if (channel == "bernoulli") {
    auto it = first_fail.find(bundle);
    if (it != first_fail.end() && trial_id >= it->second) return HipcStallRecovery::MarkPeers;
  }
  return HipcStallRecovery::ResetOnly;
}

namespace {
std::string upper(std::string s) {
  for (auto& c : s) c = char(std::toupper(static_cast<unsigned char>(c)));
  return s;
}
}  // namespace

std::vector<OracleCondition> run_oracle(const OracleOptions& opt) {
  Table ref = Table::read_csv(opt.reference_csv);
  auto scenarios = load_scenarios(opt.scenario_csv, 19, edge_even_starts(19, 4));
  std::map<int, const Scenario*> by_id;
  for (auto& s : scenarios) by_id[s.trial_id] = &s;
  // index reference rows by (ALG, B, model, trial)
  std::map<std::tuple<std::string, int, std::string, int>, size_t> index;
  for (size_t i = 0; i < ref.size(); ++i)
    index[{ref.get(i, "algorithm"), std::stoi(ref.get(i, "bundle_length")), ref.get(i, "comm_model"),
           std::stoi(ref.get(i, "trial_id"))}] = i;

  static const std::vector<std::string> fields{"total_team_steps",
                                               "max_robot_steps",
                                               "events_processed",
                                               "messages_sent_total",
                                               "messages_delivered_total",
                                               "messages_dropped_total",
                                               "allocation_messages_sent_total",
                                               "duplicate_target_visits",
                                               "stall_recoveries_total",
                                               "final_target_completion_time_s",
                                               "steps_by_robot",
                                               "targets_by_robot"};

  std::vector<OracleCondition> result;
  for (auto& alg : opt.allocators)
    for (int B : opt.bundles)
      for (auto& ch : opt.channels) {
        OracleCondition cond{alg, B, ch, 0, 0, {}};
        for (int t = opt.first_trial; t <= opt.last_trial; ++t) {
          auto it = index.find({upper(alg), B, ch, t});
          if (it == index.end() || !by_id.count(t)) continue;
          TrialSpec spec;
          spec.grid_side = 19;
          spec.robots = 4;
          spec.starts = edge_even_starts(19, 4);
          spec.scenario = *by_id[t];
          spec.seed = uint64_t(t);
          spec.allocator.name = alg;
          spec.allocator.bundle_length = B;
          if (opt.hipc_stall == HipcStallMode::Study)
            spec.allocator.hipc_stall_recovery = study_hipc_variant(B, ch, t);
          else
            spec.allocator.hipc_stall_recovery = opt.hipc_stall == HipcStallMode::MarkPeers
                                                     ? HipcStallRecovery::MarkPeers
                                                     : HipcStallRecovery::ResetOnly;
          if (ch == "bernoulli")
            spec.channel.loss = netem::BernoulliLoss{0.25};
          else if (ch == "ideal")
            spec.channel.loss = netem::IdealLoss{};
          else
            throw InputError("oracle: unknown channel '" + ch + "' (ideal, bernoulli)");
          spec.shell.blocked_goal_rule = BlockedGoalRule::Legacy;
          spec.caps.max_events = 20000;
          spec.caps.max_stagnant_events = 2000;
          TrialOutcome out = run_trial_inproc(spec);
          TrialTables tabs;
          append_trial(tabs, spec, out, RunMeta{});
          const Table& sp = tabs.system_performance;
          OracleMismatch mm{t, {}};
          if (out.status != TrialStatus::Completed)
            mm.diffs.push_back(std::string("status: ") + status_name(out.status) + " (" + out.error + ")");
          for (auto& f : fields) {
            std::string ours = sp.get(0, f), stored = ref.get(it->second, f);
            if (ours != stored) mm.diffs.push_back(f + ": ours " + ours + ", stored " + stored);
          }
          cond.compared += 1;
          if (mm.diffs.empty())
            cond.matched += 1;
          else
            cond.mismatches.push_back(std::move(mm));
        }
        result.push_back(std::move(cond));
      }
  return result;
}

}  // namespace mrtb
