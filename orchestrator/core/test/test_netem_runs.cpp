// netem through the run machinery: configs/loss files load and run, bad channel input is rejected with
// the file and key named, per-link tables add up, and replaying a run's own trace reproduces its tables.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "mrtb/core/errors.hpp"
#include "mrtb/description/channel_yaml.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/orchestrator/runner.hpp"
#include "mrtb/sim/tables.hpp"
#include "netem_config.hpp"

using namespace mrtb;
namespace fs = std::filesystem;

namespace {

using namespace mrtb::test::netem_config;

std::vector<std::string> loss_configs() {
  std::vector<std::string> v;
  for (auto& e : fs::directory_iterator(kLossDir))
    if (e.path().extension() == ".yaml") v.push_back(e.path().string());
  std::sort(v.begin(), v.end());
  return v;
}

TrialTables run_all(const RunConfig& cfg, const RunMeta& meta, std::vector<TrialOutcome>* outs = nullptr) {
  TrialTables t;
  for (auto& sc : load_selected_scenarios(cfg)) {
    TrialSpec spec = make_trial_spec(cfg, sc);
    TrialOutcome out = run_trial_inproc(spec);
    append_trial(t, spec, out, meta);
    if (outs) outs->push_back(std::move(out));
  }
  return t;
}

std::string csv(const Table& t) {
  std::ostringstream s;
  t.write_csv(s);
  return s.str();
}

fs::path temp_dir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("mrtb_netem_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

}  // namespace

TEST(NetemConfigs, EveryLossConfigLoadsAndRunsInProcess) {
  auto files = loss_configs();
  ASSERT_GE(files.size(), 7u);
  std::set<std::string> models;
  for (auto& f : files) {
    SCOPED_TRACE(f);
    RunConfig cfg = load_run_config(f);
    const int trials = std::min(2, cfg.mission.num_trials.value_or(2));  // replay.yaml's trace holds 1 trial
    cfg.mission.num_trials = trials;
    models.insert(netem::model_name(cfg.channel.loss));
    std::vector<TrialOutcome> outs;
    TrialTables t = run_all(cfg, run_meta(cfg), &outs);
    for (auto& o : outs) EXPECT_EQ(o.status, TrialStatus::Completed) << o.error;
    EXPECT_EQ(t.link_performance.size(), size_t(trials) * 4u * 3u);
    // The resolved config re-loads to the same channel.
    fs::path d = temp_dir("rt");
    std::ofstream(d / "c.yaml") << dump_run_config(cfg);
    RunConfig again = load_run_config((d / "c.yaml").string());
    EXPECT_EQ(channel_label(again.channel), channel_label(cfg.channel));
    fs::remove_all(d);
  }
  for (const char* m : {"ideal", "bernoulli", "gilbert_elliott", "rayleigh_style", "link_matrix", "schedule", "replay"})
    EXPECT_TRUE(models.count(m)) << "configs/loss has no example of " << m;
}

TEST(NetemConfigs, SwitchingTheChannelIsAYamlEdit) {
  RunConfig ge = parse("channel: {model: gilbert_elliot, p_gg: 0.75}\n");  // the reference's CLI spelling
  auto* g = std::get_if<netem::GilbertElliottLoss>(&ge.channel.loss);
  ASSERT_TRUE(g);
  EXPECT_EQ(g->form, netem::GeForm::Reference);
  EXPECT_DOUBLE_EQ(g->p_bb, 0.25);
  EXPECT_EQ(channel_label(ge.channel), "gilbert_elliott_0.75");
  RunConfig part = parse(
      "channel: {model: schedule, base: {model: bernoulli, p: 0.25}, events: [{at: 30, action: partition, robots: [0, "
      "1]}]}\n");
  EXPECT_TRUE(std::holds_alternative<netem::ScheduleLoss>(part.channel.loss));
  RunConfig net = parse("channel: {model: gilbert_elliott, form: netem, p: 0.1}\n");
  auto* n = std::get_if<netem::GilbertElliottLoss>(&net.channel.loss);
  ASSERT_TRUE(n);
  EXPECT_DOUBLE_EQ(n->r, 0.9);  // netem's default r = 1 - p
  EXPECT_DOUBLE_EQ(n->one_minus_h, 1.0);
  EXPECT_DOUBLE_EQ(n->one_minus_k, 0.0);
  RunConfig ry = parse("channel: {model: rayleigh_style}\n");
  auto* r = std::get_if<netem::RayleighLoss>(&ry.channel.loss);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->sensitivity_dbm, -65.0);
  EXPECT_EQ(r->tx_dbm, 30.0);
  EXPECT_EQ(ry.channel.decisions, netem::DecisionSource::Sequenced);
  EXPECT_EQ(ry.channel.protected_categories, std::vector<std::string>{"collision_intent"});
}

TEST(NetemConfigs, BadInputNamesTheFileAndTheKey) {
  struct Case {
    const char* yaml;
    const char* key;
    const char* why;
  };
  const Case cases[] = {
      {"channel: {model: bernoulli, p: 1.5}\n", "channel.p", "must be in [0, 1]"},
      {"channel: {model: bernoulli, p: -0.1}\n", "channel.p", "must be in [0, 1]"},
      {"channel: {model: bernoulli}\n", "channel.p", "is required"},
      {"channel: {model: gilbert_elliott, p_gg: 2}\n", "channel.p_gg", "must be in [0, 1]"},
      {"channel: {model: gilbert_elliott, form: netem, p: 0.1, one_minus_h: 1.2}\n", "channel.one_minus_h", "[0, 1]"},
      {"channel: {model: gilbert_elliott, form: netem, p: 0.1, p_gg: 0.5}\n", "channel.p_gg", "unknown key"},
      {"channel: {model: gilbert_elliott, form: tc}\n", "channel.form", "reference or netem"},
      {"channel: {model: ideal, delay: {mean_s: -0.01}}\n", "channel.delay.mean_s", ">= 0"},
      {"channel: {model: ideal, delay: {jitter_s: -1}}\n", "channel.delay.jitter_s", ">= 0"},
      {"channel: {model: wifi}\n", "channel.model", "unknown loss model 'wifi'"},
      {"channel: {model: bernoulli, p: 0.1, q: 3}\n", "channel.q", "unknown key"},
      {"channel: {model: ideal, decisions: random}\n", "channel.decisions", "sequenced or local"},
      {"channel: {model: ideal, protected: [bids]}\n", "channel.protected", "unknown message category"},
      {"channel: {model: link_matrix, links: [{from: 0, to: 7, p: 0.5}]}\n", "channel.links[0].to",
       "robot 7 does not exist"},
      {"channel: {model: link_matrix, links: [{from: 1, to: 1, p: 0.5}]}\n", "channel.links[0].to", "two different"},
      {"channel: {model: link_matrix, default_p: 3}\n", "channel.default_p", "[0, 1]"},
      {"channel: {model: schedule, events: [{at: 5, action: heal}, {at: 4, action: heal}]}\n", "channel.events[1].at",
       "out of time order"},
      {"channel: {model: schedule, events: [{at: 1, action: partition, robots: [0, 4]}]}\n", "channel.events[0].robots",
       "robot 4 does not exist"},
      {"channel: {model: schedule, events: [{at: 1, action: partition, robots: [0, 1, 2, 3]}]}\n",
       "channel.events[0].robots", "every robot"},
      {"channel: {model: schedule, events: [{at: 1, action: blackout, robot: 9, until: 3}]}\n",
       "channel.events[0].robot", "robot 9 does not exist"},
      {"channel: {model: schedule, events: [{at: 3, action: blackout, robot: 1, until: 2}]}\n",
       "channel.events[0].until", "end after it starts"},
      {"channel: {model: schedule, events: [{at: 3, action: set_link, from: 0, to: 5, p: 1}]}\n",
       "channel.events[0].to", "robot 5 does not exist"},
      {"channel: {model: schedule, events: [{at: 3, action: set_link, from: 0, to: 1, p: 1.01}]}\n",
       "channel.events[0].p", "[0, 1]"},
      {"channel: {model: schedule, events: [{at: 3, action: jam}]}\n", "channel.events[0].action", "set_link"},
      {"channel: {model: schedule, events: [{at: -1, action: heal}]}\n", "channel.events[0].at", ">= 0"},
      {"channel: {model: schedule, base: {model: schedule}, events: []}\n", "channel.base.model", "plain model"},
      {"channel: {model: schedule, base: {model: bernoulli, p: 7}, events: []}\n", "channel.base.p", "[0, 1]"},
      {"channel: {model: schedule}\n", "channel.events", "is required"},
      {"channel: {model: replay, trace_file: no_such_trace.csv}\n", "channel.trace_file", "file not found"},
      {"channel: {model: replay}\n", "channel.trace_file", "is required"},
  };
  for (auto& c : cases) {
    SCOPED_TRACE(c.yaml);
    std::string e = error_of(c.yaml);
    ASSERT_FALSE(e.empty()) << "accepted";
    EXPECT_NE(e.find("inline_test.yaml"), std::string::npos) << e;
    EXPECT_NE(e.find(std::string("'") + c.key + "'"), std::string::npos) << e;
    EXPECT_NE(e.find(c.why), std::string::npos) << e;
  }
}

TEST(NetemTables, LinkPerformanceAddsUpToTheBusTotals) {
  RunConfig cfg = load_run_config(kLossDir + "/gilbert_elliott.yaml");
  cfg.mission.num_trials = 2;
  std::vector<TrialOutcome> outs;
  TrialTables t = run_all(cfg, run_meta(cfg), &outs);
  ASSERT_EQ(t.link_performance.size(), 24u);
  for (size_t k = 0; k < 2; ++k) {
    long sent = 0, del = 0, drop = 0;
    for (size_t i = k * 12; i < k * 12 + 12; ++i) {
      sent += std::stol(t.link_performance.get(i, "messages_sent"));
      del += std::stol(t.link_performance.get(i, "messages_delivered"));
      drop += std::stol(t.link_performance.get(i, "messages_dropped"));
      EXPECT_NE(t.link_performance.get(i, "sender_id"), t.link_performance.get(i, "receiver_id"));
      EXPECT_EQ(t.link_performance.get(i, "comm_model"), "gilbert_elliott");
      EXPECT_EQ(t.link_performance.get(i, "trial_id"), t.system_performance.get(k, "trial_id"));
    }
    EXPECT_EQ(sent, outs[k].bus.sent_total * 3);  // every publish goes to the 3 other robots
    EXPECT_EQ(del, outs[k].bus.delivered_total);
    EXPECT_EQ(drop, outs[k].bus.dropped_total);
    EXPECT_GT(drop, 0);
  }
  // link_performance.csv is written with the other tables.
  fs::path d = temp_dir("tables");
  write_tables(t, d.string());
  EXPECT_TRUE(fs::exists(d / "link_performance.csv"));
  EXPECT_FALSE(fs::exists(d / "drop_trace.csv")) << "no trace unless channel.trace is on";
  fs::remove_all(d);
}

TEST(NetemTables, TracingDoesNotChangeTheRun) {
  RunConfig cfg = load_run_config(kLossDir + "/bernoulli.yaml");
  cfg.mission.num_trials = 2;
  RunMeta meta = run_meta(cfg);
  TrialTables plain = run_all(cfg, meta);
  cfg.channel.trace = true;
  TrialTables traced = run_all(cfg, meta);
  EXPECT_EQ(csv(plain.system_performance), csv(traced.system_performance));
  EXPECT_EQ(csv(plain.link_performance), csv(traced.link_performance));
  EXPECT_GT(traced.drop_trace.size(), 0u);
  EXPECT_EQ(plain.drop_trace.size(), 0u);
}

// Replay guarantee: a run replayed from its own drop trace (same config apart from the channel model,
// same seeds and trials) reproduces every table, whatever the decision source.
TEST(NetemReplay, ReplayingARunsOwnTraceReproducesItsTables) {
  for (const char* file : {"bernoulli.yaml", "bernoulli_local.yaml", "gilbert_elliott.yaml",
                           "gilbert_elliott_local.yaml", "rayleigh_style.yaml", "schedule.yaml"}) {
    SCOPED_TRACE(file);
    RunConfig cfg = load_run_config(kLossDir + "/" + file);
    cfg.mission.num_trials = 3;
    cfg.channel.trace = true;
    RunMeta meta = run_meta(cfg);
    TrialTables first = run_all(cfg, meta);
    fs::path d = temp_dir("replay");
    write_tables(first, d.string());
    ASSERT_TRUE(fs::exists(d / "drop_trace.csv"));

    std::ofstream(d / "replay.yaml") << "mission: {scenario_file: " << kLossDir
                                     << "/../scenarios/known_visit_10target_300.csv, num_trials: 3}\n"
                                     << "channel: {model: replay, trace_file: drop_trace.csv, trace: true}\n";
    RunConfig rc = load_run_config((d / "replay.yaml").string());
    EXPECT_EQ(netem::model_name(rc.channel.loss), "replay");
    rc.allocator = cfg.allocator;
    rc.seed = cfg.seed;
    rc.channel.delay = cfg.channel.delay;
    rc.channel.protected_categories = cfg.channel.protected_categories;
    TrialTables second = run_all(rc, meta);
    EXPECT_EQ(csv(first.trial_summary), csv(second.trial_summary));
    EXPECT_EQ(csv(first.system_performance), csv(second.system_performance));
    EXPECT_EQ(csv(first.robot_performance), csv(second.robot_performance));
    EXPECT_EQ(csv(first.target_performance), csv(second.target_performance));
    EXPECT_EQ(csv(first.link_performance), csv(second.link_performance));
    EXPECT_EQ(csv(first.drop_trace), csv(second.drop_trace)) << "the replayed run's trace is the trace";
    fs::remove_all(d);
  }
}

TEST(NetemReplay, MissingEntriesFollowThePolicy) {
  RunConfig cfg = load_run_config(kLossDir + "/bernoulli.yaml");
  cfg.mission.num_trials = 1;
  cfg.channel.trace = true;
  TrialTables first = run_all(cfg, run_meta(cfg));
  fs::path d = temp_dir("replay_missing");
  write_tables(first, d.string());
  {  // keep the first 300 fates only: the rest of the run has no trace entries
    std::ifstream in(d / "drop_trace.csv");
    std::ofstream out(d / "short_trace.csv");
    std::string line;
    for (int k = 0; k < 301 && std::getline(in, line); ++k) out << line << "\n";
  }
  for (std::string policy : {"error", "deliver", "drop"}) {
    std::ofstream(d / "r.yaml") << "mission: {scenario_file: " << kLossDir
                                << "/../scenarios/known_visit_10target_300.csv, num_trials: 1}\n"
                                << "channel: {model: replay, trace_file: short_trace.csv, missing: " << policy << "}\n";
    RunConfig rc = load_run_config((d / "r.yaml").string());
    std::vector<TrialOutcome> outs;
    run_all(rc, run_meta(rc), &outs);
    ASSERT_EQ(outs.size(), 1u);
    if (policy == "error") {
      EXPECT_EQ(outs[0].status, TrialStatus::Error);
      EXPECT_NE(outs[0].error.find("replay: no trace entry"), std::string::npos) << outs[0].error;
    } else {
      EXPECT_NE(outs[0].status, TrialStatus::Error) << outs[0].error;
    }
  }
  // A trace naming a robot the run does not have is rejected at load time.
  std::ofstream(d / "r.yaml") << "mission: {scenario_file: " << kLossDir
                              << "/../scenarios/known_visit_10target_300.csv, robots: 2}\n"
                              << "channel: {model: replay, trace_file: drop_trace.csv}\n";
  try {
    load_run_config((d / "r.yaml").string());
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("channel.trace_file"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos) << e.what();
  }
  fs::remove_all(d);
}

TEST(NetemLocal, LocalDecisionsLeaveTheTrialStreamToTheScheduler) {
  // Under `decisions: local` the channel takes no draw from the trial stream (loss or delay).
  RunConfig cfg = load_run_config(kLossDir + "/bernoulli_local.yaml");
  cfg.mission.num_trials = 1;
  auto sc = load_selected_scenarios(cfg);
  TrialSpec spec = make_trial_spec(cfg, sc[0]);
  TrialOutcome out = run_trial_inproc(spec);
  ASSERT_EQ(out.status, TrialStatus::Completed) << out.error;
  for (auto& t : out.channel_trace) EXPECT_EQ(t.stream_draws, 0u);
  EXPECT_GT(out.bus.dropped_total, 0);
}

TEST(NetemReplay, ShippedReplayConfigReproducesBernoulliTrial0) {
  RunConfig orig = load_run_config(kLossDir + "/bernoulli.yaml");
  orig.mission.num_trials = 1;
  RunConfig rep = load_run_config(kLossDir + "/replay.yaml");
  RunMeta meta = run_meta(orig);
  TrialTables a = run_all(orig, meta), b = run_all(rep, meta);
  EXPECT_EQ(csv(a.system_performance), csv(b.system_performance));
  EXPECT_EQ(csv(a.link_performance), csv(b.link_performance));
}
