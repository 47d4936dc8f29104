// The trial description: written, read back and equal, field by field, for every channel kind and a
// plugin allocator with params; refused when malformed, with a one-line message naming file and key.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "mrtb/core/errors.hpp"
#include "mrtb/description/channel_yaml.hpp"
#include "mrtb/description/sections.hpp"
#include "mrtb/description/trial_description.hpp"

using namespace mrtb;
namespace fs = std::filesystem;

namespace {

std::string scratch(const std::string& name) {
  const char* t = std::getenv("TMPDIR");
  fs::path d = fs::path(t && *t ? t : fs::temp_directory_path().string()) /
               ("mrtb_desc_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

void same_base(const netem::BaseLossConfig& a, const netem::BaseLossConfig& b) {
  ASSERT_EQ(a.index(), b.index());
  if (auto* x = std::get_if<netem::BernoulliLoss>(&a)) {
    EXPECT_EQ(x->p, std::get<netem::BernoulliLoss>(b).p);
  }
  if (auto* x = std::get_if<netem::GilbertElliottLoss>(&a)) {
    auto& y = std::get<netem::GilbertElliottLoss>(b);
    EXPECT_EQ(x->form, y.form);
    EXPECT_EQ(x->p_gg, y.p_gg);
    EXPECT_EQ(x->p_bb, y.p_bb);
    EXPECT_EQ(x->initial_good, y.initial_good);
    EXPECT_EQ(x->p, y.p);
    EXPECT_EQ(x->r, y.r);
    EXPECT_EQ(x->one_minus_h, y.one_minus_h);
    EXPECT_EQ(x->one_minus_k, y.one_minus_k);
  }
  if (auto* x = std::get_if<netem::RayleighLoss>(&a)) {
    auto& y = std::get<netem::RayleighLoss>(b);
    EXPECT_EQ(x->sensitivity_dbm, y.sensitivity_dbm);
    EXPECT_EQ(x->tx_dbm, y.tx_dbm);
    EXPECT_EQ(x->pl_ref_db, y.pl_ref_db);
    EXPECT_EQ(x->exponent, y.exponent);
    EXPECT_EQ(x->d_ref_m, y.d_ref_m);
    EXPECT_EQ(x->cell_m, y.cell_m);
  }
  if (auto* x = std::get_if<netem::LinkMatrixLoss>(&a)) {
    auto& y = std::get<netem::LinkMatrixLoss>(b);
    EXPECT_EQ(x->default_p, y.default_p);
    ASSERT_EQ(x->links.size(), y.links.size());
    for (size_t i = 0; i < x->links.size(); ++i) {
      EXPECT_EQ(x->links[i].from, y.links[i].from);
      EXPECT_EQ(x->links[i].to, y.links[i].to);
      EXPECT_EQ(x->links[i].p, y.links[i].p);
    }
  }
}

void same_channel(const netem::ChannelConfig& a, const netem::ChannelConfig& b) {
  ASSERT_EQ(a.loss.index(), b.loss.index()) << netem::model_name(a.loss) << " vs " << netem::model_name(b.loss);
  if (auto* s = std::get_if<netem::ScheduleLoss>(&a.loss)) {
    auto& t = std::get<netem::ScheduleLoss>(b.loss);
    same_base(*s->base, *t.base);
    ASSERT_EQ(s->events.size(), t.events.size());
    for (size_t i = 0; i < s->events.size(); ++i) {
      const auto &x = s->events[i], &y = t.events[i];
      EXPECT_EQ(x.kind, y.kind);
      EXPECT_EQ(x.at, y.at);
      EXPECT_EQ(x.from, y.from);
      EXPECT_EQ(x.to, y.to);
      EXPECT_EQ(x.both, y.both);
      EXPECT_EQ(x.p, y.p);
      EXPECT_EQ(x.robots, y.robots);
      EXPECT_EQ(x.robot, y.robot);
      EXPECT_EQ(x.until, y.until);
    }
  } else if (auto* r = std::get_if<netem::ReplayLoss>(&a.loss)) {
    auto& q = std::get<netem::ReplayLoss>(b.loss);
    EXPECT_EQ(r->missing, q.missing);
    ASSERT_TRUE(r->trace && q.trace);
    EXPECT_EQ(fs::absolute(r->trace->file).lexically_normal(), fs::path(q.trace->file));
    ASSERT_EQ(r->trace->records.size(), q.trace->records.size());
    for (size_t i = 0; i < r->trace->records.size(); ++i) {
      const auto &x = r->trace->records[i], &y = q.trace->records[i];
      EXPECT_EQ(x.trial_id, y.trial_id);
      EXPECT_EQ(x.sender, y.sender);
      EXPECT_EQ(x.receiver, y.receiver);
      EXPECT_EQ(x.msg_seq, y.msg_seq);
      EXPECT_EQ(x.delivered, y.delivered);
      EXPECT_EQ(x.delay, y.delay);
      EXPECT_EQ(x.stream_draws, y.stream_draws);
    }
  } else {
    same_base(netem::to_base(a.loss), netem::to_base(b.loss));
  }
  EXPECT_EQ(a.delay.kind, b.delay.kind);
  EXPECT_EQ(a.delay.mean_s, b.delay.mean_s);
  EXPECT_EQ(a.delay.jitter_s, b.delay.jitter_s);
  EXPECT_EQ(a.protected_categories, b.protected_categories);
  EXPECT_EQ(a.decisions, b.decisions);
  EXPECT_EQ(a.trace, b.trace);
  EXPECT_EQ(a.rate.bytes_per_s, b.rate.bytes_per_s);
  EXPECT_EQ(a.rate.queue_limit, b.rate.queue_limit);
}

void same(const TrialDescription& a, const TrialDescription& b) {
  EXPECT_EQ(a.clock, b.clock);
  EXPECT_EQ(a.realtime_scale, b.realtime_scale);
  EXPECT_EQ(a.view.pace, b.view.pace);  // a live view's pacing reaches the world as an argument
  EXPECT_EQ(a.view.control_file, b.view.control_file);
  EXPECT_EQ(a.event_log, b.event_log);
  EXPECT_EQ(a.hooks.crash.robot, b.hooks.crash.robot);
  EXPECT_EQ(a.hooks.crash.at_event, b.hooks.crash.at_event);
  EXPECT_EQ(a.hooks.hang.robot, b.hooks.hang.robot);
  EXPECT_EQ(a.hooks.hang.at_event, b.hooks.hang.at_event);
  const TrialSpec &s = a.spec, &t = b.spec;
  EXPECT_EQ(s.grid_side, t.grid_side);
  EXPECT_EQ(s.robots, t.robots);
  EXPECT_EQ(s.starts, t.starts);
  EXPECT_EQ(s.heading, t.heading);
  EXPECT_EQ(s.scenario.trial_id, t.scenario.trial_id);
  EXPECT_EQ(s.scenario.targets, t.scenario.targets);
  EXPECT_EQ(s.seed, t.seed);
  EXPECT_EQ(s.allocator.name, t.allocator.name);
  EXPECT_EQ(s.allocator.bundle_length, t.allocator.bundle_length);
  EXPECT_EQ(s.allocator.max_candidate_cells, t.allocator.max_candidate_cells);
  EXPECT_EQ(s.allocator.hipc_stall_recovery, t.allocator.hipc_stall_recovery);
  EXPECT_EQ(s.allocator.plugin, t.allocator.plugin);
  EXPECT_EQ(s.allocator.params, t.allocator.params);
  EXPECT_EQ(s.allocator.plugin_sha256, t.allocator.plugin_sha256);
  same_channel(s.channel, t.channel);
  const ShellConfig &x = s.shell, &y = t.shell;
  EXPECT_EQ(x.planner.move_cost, y.planner.move_cost);
  EXPECT_EQ(x.planner.turn_cost, y.planner.turn_cost);
  EXPECT_EQ(x.planner.visited_step_penalty, y.planner.visited_step_penalty);
  EXPECT_EQ(x.planner.reward_factor, y.planner.reward_factor);
  EXPECT_EQ(x.planner.min_step_cost, y.planner.min_step_cost);
  EXPECT_EQ(x.turn_quarter_s, y.turn_quarter_s);
  EXPECT_EQ(x.replan_delay_s, y.replan_delay_s);
  EXPECT_EQ(x.no_goal_delay_s, y.no_goal_delay_s);
  EXPECT_EQ(x.collision_intent_settle_s, y.collision_intent_settle_s);
  EXPECT_EQ(x.collision_goal_backoff_max_s, y.collision_goal_backoff_max_s);
  EXPECT_EQ(x.quarantine_schedule_s, y.quarantine_schedule_s);
  EXPECT_EQ(x.stalled_allocation_recovery_s, y.stalled_allocation_recovery_s);
  EXPECT_EQ(x.blocked_goal_rule, y.blocked_goal_rule);
  EXPECT_EQ(s.scheduler.async_step_mean_s, t.scheduler.async_step_mean_s);
  EXPECT_EQ(s.scheduler.async_step_jitter_s, t.scheduler.async_step_jitter_s);
  EXPECT_EQ(s.scheduler.async_min_delay_s, t.scheduler.async_min_delay_s);
  EXPECT_EQ(s.scheduler.async_max_delay_s, t.scheduler.async_max_delay_s);
  EXPECT_EQ(s.scheduler.async_initial_spread_s, t.scheduler.async_initial_spread_s);
  EXPECT_EQ(s.caps.max_events, t.caps.max_events);
  EXPECT_EQ(s.caps.max_stagnant_events, t.caps.max_stagnant_events);
}

// A description whose every field differs from its default, with the channel given as YAML.
TrialDescription sample(const std::string& dir, const std::string& channel_yaml) {
  TrialDescription d;
  TrialSpec& s = d.spec;
  s.grid_side = 12;
  s.robots = 4;
  s.starts = {{0, 0}, {0, 4}, {0, 7}, {0, 11}};
  s.heading = {0, 1};
  s.scenario.trial_id = 41;
  s.scenario.targets = {{3, 4}, {11, 11}, {5, 0}};
  s.seed = 18446744073709551557ULL;  // beyond int64: the seed is unsigned
  yamlx::Ctx ctx(dir + "/given.yaml");
  s.allocator =
      parse_allocator(ctx,
                      YAML::Load(std::string("{name: plugin, plugin: ") + GREEDY_PLUGIN +
                                 ", bundle_length: 5, max_candidate_cells: 17, hipc_stall_recovery: reset_only,"
                                 " params: {claim_timeout_s: 12.5, tie_break: random}}"),
                      dir);
  s.channel = parse_channel(ctx, YAML::Load(channel_yaml), "channel", s.robots);
  s.shell.planner = {1.5, 0.1 + 0.2, 3.25, 6.0, 0.02};
  s.shell.turn_quarter_s = 0.1;
  s.shell.replan_delay_s = 0.7;
  s.shell.no_goal_delay_s = 1.0 / 3.0;
  s.shell.collision_intent_settle_s = 0.2;
  s.shell.collision_goal_backoff_max_s = 4.0;
  s.shell.quarantine_schedule_s = {1, 2.5};
  s.shell.stalled_allocation_recovery_s = 99.0;
  s.shell.blocked_goal_rule = BlockedGoalRule::Schedule;
  s.scheduler = {1.7, 0.2, 1.4, 1.9, 0.3};
  s.caps = {1234, 567};
  d.clock = ClockMode::Realtime;
  d.realtime_scale = 0.1;
  d.event_log = true;
  d.view = ViewPacing{0.25, "/run-folder/.staging/view.ctl"};
  return d;
}

TrialDescription round_trip(const TrialDescription& d, const std::string& dir) {
  const std::string text = dump_trial_description(d);
  const std::string path = dir + "/" + kTrialDescriptionFile;
  std::ofstream(path) << text;
  TrialDescription back = load_trial_description(path);
  EXPECT_EQ(dump_trial_description(back), text);  // and the dump is a fixed point
  return back;
}

}  // namespace

TEST(TrialDescription, RoundTripsEveryChannelKindAndAPluginWithParams) {
  const std::string dir = scratch("rt");
  const std::string trace = std::string(MRTB_SOURCE_DIR) + "/configs/loss/traces/bernoulli_trial0.csv";
  const std::vector<std::string> channels = {
      "{model: ideal}",
      "{model: bernoulli, p: 0.25, decisions: local, trace: true, protected: [state, pi_entry],"
      " delay: {kind: fixed, mean_s: 0.05}}",
      "{model: gilbert_elliott, form: reference, p_gg: 0.8, p_bb: 0.3, initial_good: 0.7,"
      " delay: {kind: normal, mean_s: 0.03, jitter_s: 0.005}}",
      "{model: gilbert_elliott, form: netem, p: 0.1, r: 0.4, one_minus_h: 0.9, one_minus_k: 0.05}",
      "{model: rayleigh_style, sensitivity_dbm: -70, tx_dbm: 20, pl_ref_db: 41, exponent: 2.5, d_ref_m: 2,"
      " cell_m: 1.5}",
      "{model: link_matrix, default_p: 0.1, links: [{from: 0, to: 1, p: 0.5}, {from: 2, to: 3, p: 0.9, both: true}]}",
      "{model: schedule, base: {model: bernoulli, p: 0.2}, events: [{at: 1, action: set_link, from: 0, to: 2,"
      " p: 0.6, both: true}, {at: 2.5, action: partition, robots: [1, 3]}, {at: 3, action: blackout, robot: 2,"
      " duration: 4}, {at: 9, action: heal}]}",
      "{model: replay, trace_file: " + trace + ", missing: deliver}",
      "{model: bernoulli, p: 0.5, rate: {bytes_per_s: 20000, queue_limit: 7}}",
  };
  for (auto& ch : channels) {
    SCOPED_TRACE(ch);
    const TrialDescription d = sample(dir, ch);
    ASSERT_EQ(d.spec.allocator.params.at("tie_break"), "random");
    ASSERT_EQ(d.spec.allocator.plugin_sha256.size(), 64u);
    same(d, round_trip(d, dir));
  }
  TrialDescription v = sample(dir, "{model: ideal}");
  v.clock = ClockMode::Virtual;
  v.event_log = false;
  v.spec.allocator = AllocatorConfig{};  // a built-in allocator: no plugin keys written
  const TrialDescription back = round_trip(v, dir);
  same(v, back);
  EXPECT_EQ(dump_trial_description(v).find("plugin"), std::string::npos);
  fs::remove_all(dir);
}

TEST(TrialDescription, RefusesWhatItDoesNotKnowInOneLine) {
  const std::string dir = scratch("bad");
  const std::string good = dump_trial_description(sample(dir, "{model: bernoulli, p: 0.25}"));
  struct Case {
    std::string from, to, message;
  };
  const std::vector<Case> cases = {
      {"run:\n", "run:\n  colour: red\n", "key 'run.colour': unknown key"},
      {"clock: realtime", "clock: sometimes", "key 'run.clock': must be virtual or realtime (got 'sometimes')"},
      {"robots: 4", "robots: four", "key 'trial.robots': must be an integer (got 'four')"},
      {"p: 0.25", "p: 1.5", "key 'channel.p': must be in [0, 1]"},
      {"  trial_id: 41\n", "", "key 'trial.trial_id': is required"},
      {"max_events: 1234", "max_events: 0", "key 'caps.max_events': must be >= 1 (got 0)"},
      {"max_events: 1234", "max_events: 5000000000", "key 'caps.max_events': must be <= 1000000000 (got 5000000000)"},
      {"blocked_goal_rule: schedule", "blocked_goal_rule: often",
       "key 'shell.blocked_goal_rule': must be legacy or schedule (got 'often')"},
      {"min_step_cost: 0.02", "min_step_cost: 0", "key 'planner.min_step_cost': must be > 0 (got 0)"},
      {"quarantine_schedule_s: [1.0, 2.5]", "quarantine_schedule_s: [1, -2]",
       "key 'timing.quarantine_schedule_s': must be >= 0 (got -2)"},
      {"quarantine_schedule_s: [1.0, 2.5]", "quarantine_schedule_s: []",
       "key 'timing.quarantine_schedule_s': must be a non-empty list of numbers"},
      {"turn_quarter_s: 0.1", "turn_quarter_s: -0.5", "key 'timing.turn_quarter_s': must be >= 0 (got -0.5)"},
      {"turn_quarter_s: 0.1", "turn_quarter_s: 0.1\n  turn_half_s: 1",
       "key 'timing.turn_half_s': unknown key (allowed here: async_initial_spread_s,"},
  };
  for (auto& c : cases) {
    SCOPED_TRACE(c.to);
    std::string text = good;
    const auto at = text.find(c.from);
    ASSERT_NE(at, std::string::npos);
    text.replace(at, c.from.size(), c.to);
    const std::string path = dir + "/bad.yaml";
    std::ofstream(path) << text;
    try {
      load_trial_description(path);
      ADD_FAILURE() << "accepted";
    } catch (const InputError& e) {
      const std::string m = e.what();
      // "PATH:LINE: ..." where the value is in the file, "PATH: ..." otherwise.
      EXPECT_EQ(m.rfind(path + ":", 0), 0u) << m;
      EXPECT_NE(m.find(c.message), std::string::npos) << m;
      EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    }
  }
  // A repeated key is refused with its line.
  std::ofstream(dir + "/twice.yaml") << good << "run: {clock: virtual, realtime_scale: 1, event_log: false}\n";
  EXPECT_THROW(load_trial_description(dir + "/twice.yaml"), InputError);
  fs::remove_all(dir);
}

// The test hooks (the teardown tests' faults) travel in the description: written only when set, read
// back equal, each robot finding its own; a malformed or unknown hook is refused in one line.
TEST(TrialDescription, TestHooksRoundTripAndAreRefusedWhenUnknown) {
  const std::string dir = scratch("hooks");
  TrialDescription d = sample(dir, "{model: ideal}");
  EXPECT_FALSE(d.hooks.any());
  EXPECT_EQ(dump_trial_description(d).find("test_hooks"), std::string::npos) << "written only when set";
  d.hooks.crash = {1, 5};
  TrialDescription back = round_trip(d, dir);
  same(d, back);
  EXPECT_FALSE(back.hooks.hang.set());
  EXPECT_EQ(back.hooks.crash.at(1), 5);
  EXPECT_EQ(back.hooks.crash.at(0), -1) << "another robot's hook";
  d.hooks.hang = {3, 2};
  back = round_trip(d, dir);
  same(d, back);
  EXPECT_EQ(back.hooks.hang.at(3), 2);
  const std::string text = dump_trial_description(d);
  ASSERT_NE(text.find("test_hooks:\n  crash: {robot: 1, at_event: 5}\n  hang: {robot: 3, at_event: 2}"),
            std::string::npos)
      << text;
  struct Case {
    std::string from, to, message;
  };
  const std::vector<Case> cases = {
      {"hang: {robot: 3, at_event: 2}", "stall: {robot: 3, at_event: 2}",
       "key 'test_hooks.stall': unknown key (allowed here: crash, hang)"},
      {"hang: {robot: 3, at_event: 2}", "hang: {robot: 3, at_event: 2, signal: 9}",
       "key 'test_hooks.hang.signal': unknown key (allowed here: at_event, robot)"},
      {"hang: {robot: 3, at_event: 2}", "hang: {robot: 4, at_event: 2}",
       "key 'test_hooks.hang.robot': must be a robot of the trial, in [0, 3]"},
      {"crash: {robot: 1, at_event: 5}", "crash: {robot: 1, at_event: 0}",
       "key 'test_hooks.crash.at_event': must be >= 1 (got 0)"},
      {"crash: {robot: 1, at_event: 5}", "crash: {robot: 1}", "key 'test_hooks.crash.at_event': is required"},
  };
  for (auto& c : cases) {
    SCOPED_TRACE(c.to);
    std::string bad = text;
    const auto at = bad.find(c.from);
    ASSERT_NE(at, std::string::npos);
    bad.replace(at, c.from.size(), c.to);
    const std::string path = dir + "/bad.yaml";
    std::ofstream(path) << bad;
    try {
      load_trial_description(path);
      ADD_FAILURE() << "accepted";
    } catch (const InputError& e) {
      const std::string m = e.what();
      EXPECT_EQ(m.rfind(path + ":", 0), 0u) << m;  // PATH:LINE: where the value is in the file
      EXPECT_NE(m.find(c.message), std::string::npos) << m;
      EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    }
  }
  fs::remove_all(dir);
}

// A session's reader reads the settings once while they stay the same and every trial's own block each
// time; what it returns equals load_trial_description's, refusals included.
TEST(TrialDescriptionReader, ReadsTheSettingsOnceWhileTheyStayTheSame) {
  const std::string dir = scratch("reader");
  TrialDescriptionReader reader;
  int n = 0;
  auto read = [&](const TrialDescription& d) {
    const std::string path = dir + "/" + std::to_string(++n) + ".yaml";
    std::ofstream(path) << dump_trial_description(d);
    const TrialDescription back = reader.load(path);
    same(load_trial_description(path), back);
    same(d, back);
    EXPECT_EQ(dump_trial_description(back), dump_trial_description(d));
    return path;
  };
  TrialDescription d = sample(dir, "{model: ideal}");
  d.spec.allocator = AllocatorConfig{};
  read(d);
  EXPECT_EQ(reader.full_reads(), 1);
  d.spec.scenario.trial_id = 42;  // another trial of the session: only its block is read
  d.spec.seed = 7;
  d.spec.starts = {{1, 0}, {2, 4}, {3, 7}, {4, 11}};
  d.spec.heading = {1, 0};
  d.spec.scenario.targets = {{6, 6}};
  read(d);
  EXPECT_EQ(reader.full_reads(), 1);
  d.spec.channel = parse_channel(yamlx::Ctx("x"), YAML::Load("{model: bernoulli, p: 0.25}"), "channel", 4);
  read(d);  // other settings: read in full, and remembered
  EXPECT_EQ(reader.full_reads(), 2);
  d.spec.grid_side = 15;
  read(d);
  EXPECT_EQ(reader.full_reads(), 2);
  d.spec.robots = 3;  // the settings' checks depend on the team: read in full
  d.spec.starts.pop_back();
  read(d);
  EXPECT_EQ(reader.full_reads(), 3);
  // a bad block of a trial whose settings are remembered is refused as load_trial_description refuses it
  std::string text = dump_trial_description(d);
  text.replace(text.find("robots: 3"), 9, "robots: three");
  const std::string bad = dir + "/bad.yaml";
  std::ofstream(bad) << text;
  std::string want;
  try {
    load_trial_description(bad);
  } catch (const InputError& e) {
    want = e.what();
  }
  ASSERT_NE(want.find("key 'trial.robots': must be an integer (got 'three')"), std::string::npos) << want;
  try {
    reader.load(bad);
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), want);
  }
  // a plugin's settings are read in full every time (its library loaded and its hash checked)
  const TrialDescription p = sample(dir, "{model: ideal}");
  read(p);
  read(p);
  EXPECT_EQ(reader.full_reads(), 5);
  fs::remove_all(dir);
}
