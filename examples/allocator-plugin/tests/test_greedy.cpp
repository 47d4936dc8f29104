// The GREEDY plugin under the real robot shell and trial engine of the installed mrtb (mrtb::sim):
// its params are validated, it completes missions, it is deterministic, and its claims travel in the
// channel category it chose.
#include <mrtb/core/scenario.hpp>
#include <mrtb/robot/plugin_allocator.hpp>
#include <mrtb/sim/trial.hpp>

#include <cstdio>
#include <string>

using namespace mrtb;

namespace {
int failures = 0;
#define CHECK(cond)                                                                 \
  do {                                                                              \
    if (!(cond)) {                                                                  \
      std::fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      ++failures;                                                                   \
    }                                                                               \
  } while (0)

AllocatorConfig greedy(std::map<std::string, std::string> params = {}) {
  AllocatorConfig a;
  a.name = kPluginAllocatorName;
  a.plugin = GREEDY_PLUGIN;
  a.params = resolve_plugin_params(load_allocator_plugin(a.plugin), params);
  return a;
}

TrialSpec spec_for(const Scenario& sc, const AllocatorConfig& a, double loss) {
  TrialSpec s;
  s.grid_side = 19;
  s.robots = 4;
  s.starts = edge_even_starts(19, 4);
  s.scenario = sc;
  s.seed = uint64_t(sc.trial_id);
  s.allocator = a;
  if (loss > 0) s.channel.loss = netem::BernoulliLoss{loss};
  return s;
}

long plugin_sent(const TrialOutcome& o, int channel_cat) {
  return o.bus.sent_by_category[size_t(int(Category::Plugin) + channel_cat)];
}

std::string rejection(const std::map<std::string, std::string>& params) {
  try {
    (void)resolve_plugin_params(load_allocator_plugin(GREEDY_PLUGIN), params);
  } catch (const PluginError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

int main() {
  // params: defaults filled in, bad values and unknown keys rejected with the key named.
  {
    auto p = greedy().params;
    CHECK(p.at("claim_timeout_s") == "60");
    CHECK(p.at("tie_break") == "lower_cell");
    CHECK(p.at("protect_claims") == "false");
    CHECK(rejection({{"claim_timeout_s", "-1"}}).find("params.claim_timeout_s") != std::string::npos);
    CHECK(rejection({{"claim_timeout_s", "soon"}}).find("must be a number") != std::string::npos);
    CHECK(rejection({{"tie_break", "coin"}}).find("params.tie_break") != std::string::npos);
    CHECK(rejection({{"colour", "red"}}).find("params.colour: unknown") != std::string::npos);
    CHECK(rejection({{"tie_break", "random"}}).empty());
  }
  auto scenarios = generate_scenarios(19, 20, 10, 4, 7);
  // Missions complete, with claims on the data topic, deterministically.
  {
    auto a = greedy();
    int completed = 0;
    for (auto& sc : scenarios) {
      auto o1 = run_trial_inproc(spec_for(sc, a, 0.0));
      auto o2 = run_trial_inproc(spec_for(sc, a, 0.0));
      CHECK(o1.algorithm == "GREEDY");
      CHECK(o1.error.empty());
      completed += o1.status == TrialStatus::Completed && o1.truth->all_completed();
      CHECK(plugin_sent(o1, MRTB_CHANNEL_ACBBA_ENTRY) > 0);
      CHECK(o1.events == o2.events && o1.clock == o2.clock && o1.rng_draws == o2.rng_draws);
      CHECK(o1.bus.sent_total == o2.bus.sent_total);
    }
    CHECK(completed == int(scenarios.size()));
  }
  // The chosen channel category decides protection: lossy claims are dropped under loss, protected
  // claims never are (they count as protected traffic).
  {
    auto lossy = greedy(), prot = greedy({{"protect_claims", "true"}});
    long lossy_unprotected = 0, prot_plugin = 0, prot_protected = 0, prot_intents = 0;
    for (int i = 0; i < 5; ++i) {
      auto o = run_trial_inproc(spec_for(scenarios[size_t(i)], lossy, 0.3));
      lossy_unprotected += o.bus.unprotected_sent;
      CHECK(o.bus.dropped_total > 0);
      auto q = run_trial_inproc(spec_for(scenarios[size_t(i)], prot, 0.3));
      CHECK(plugin_sent(q, MRTB_CHANNEL_ACBBA_ENTRY) == 0);
      prot_plugin += plugin_sent(q, MRTB_CHANNEL_COLLISION_INTENT);
      prot_intents += q.bus.sent_by_category[size_t(Category::CollisionIntent)];
      prot_protected += q.bus.protected_sent;
    }
    CHECK(lossy_unprotected > 0);
    CHECK(prot_plugin > 0);
    CHECK(prot_protected == prot_plugin + prot_intents);
  }
  // tie_break: random draws from the robot's own stream: still deterministic per trial seed.
  {
    auto a = greedy({{"tie_break", "random"}});
    for (int i = 0; i < 5; ++i) {
      auto o1 = run_trial_inproc(spec_for(scenarios[size_t(i)], a, 0.0));
      auto o2 = run_trial_inproc(spec_for(scenarios[size_t(i)], a, 0.0));
      CHECK(o1.status == TrialStatus::Completed);
      CHECK(o1.events == o2.events && o1.clock == o2.clock);
    }
  }
  if (failures)
    std::fprintf(stderr, "%d check(s) failed\n", failures);
  else
    std::printf("test_greedy: all checks passed\n");
  return failures ? 1 : 0;
}
