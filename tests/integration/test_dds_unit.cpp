// Round trips the DDS testbed relies on: outcome.yaml, the resolved config + trial file, the payload
// <-> IDL conversion.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include <sched.h>
#include <signal.h>
#include <sys/wait.h>

#include "mrtb/dds/common.hpp"
#include "mrtb/dds/cyclone_xml.hpp"
#include "mrtb/dds/dedup.hpp"
#include "mrtb/dds/launcher.hpp"
#include "mrtb/dds/outcome_io.hpp"
#include "mrtb/dds/run_files.hpp"
#include "mrtb/dds/stall_watch.hpp"
#include "mrtb/dds/trial_files.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/sim/tables.hpp"
#include "mrtb/world/errors.hpp"

#include "../support/test_util.hpp"

using namespace mrtb;
namespace fs = std::filesystem;

namespace {
std::string tmpdir(const std::string& name) { return test::scratch_dir("mrtb-dds-unit", name); }

std::string write_config(const std::string& dir, const std::string& extra) {
  std::string path = dir + "/cfg.yaml";
  std::ofstream(path) << "mission:\n  grid_size: 19\n  robots: 4\n  scenario_file: " << MRTB_SOURCE_DIR
                      << "/configs/scenarios/known_visit_10target_300.csv\n  num_trials: 3\n"
                      << extra;
  return path;
}
}  // namespace

TEST(OutcomeIo, RoundTripsExactly) {
  std::mt19937_64 g(7);
  std::vector<Cell> targets{{3, 4}, {10, 10}, {18, 2}}, starts{{0, 0}, {0, 6}, {0, 12}, {0, 18}};
  dds::TruthLog log{19, targets, starts, {}};
  WorldTruth w(Grid{19}, targets, starts);
  std::uniform_int_distribution<int> c(0, 18), r(0, 3);
  std::uniform_real_distribution<double> t(0, 1000);
  for (int i = 0; i < 500; ++i) {
    dds::MoveRecord m{r(g), Cell{c(g), c(g)}, t(g) / 3.0};
    w.apply_move(m.rid, m.cell, m.t);
    log.moves.push_back(m);
  }
  w.apply_move(1, Cell{10, 10}, 0.1 + 0.2);
  log.moves.push_back({1, Cell{10, 10}, 0.1 + 0.2});
  TrialOutcome o;
  o.status = TrialStatus::Stagnation;
  o.error = "no progress for 2000 events: \"quoted\"\n";
  o.events = 12345;
  o.clock = 1234.5678901234567;
  o.algorithm = "HIPC";
  o.rng_draws = 987654321012ULL;
  o.truth = w;
  o.bus = BusCounters(4);
  o.bus.sent_total = 77;
  o.bus.link_dropped[5] = 3;
  o.bus.sent_by_category[2] = 11;
  ShellCounters s;
  s.steps_total = 4;
  s.blocked_task_quarantine_time_s = 1.0 / 3.0;
  s.messages_ignored = 9;
  o.shell = {s, ShellCounters{}, s, ShellCounters{}};
  netem::TraceRecord tr;
  tr.trial_id = 3;
  tr.time = 0.1 + 0.2;
  tr.sender = 1;
  tr.receiver = 2;
  tr.msg_seq = 17;
  tr.category = 2;
  tr.delivered = false;
  tr.delay = 0.041;
  tr.stream_draws = 2;
  o.channel_trace = {tr, netem::TraceRecord{}};
  std::string text = dds::outcome_to_yaml(o, log);
  TrialOutcome back = dds::outcome_from_yaml(text);
  std::string why;
  EXPECT_TRUE(dds::outcomes_equal(o, back, &why)) << why;
  EXPECT_EQ(dds::outcome_to_yaml(back, log), text);
  // the tables agree too
  TrialSpec spec;
  spec.robots = 4;
  spec.starts = starts;
  spec.scenario.targets = targets;
  TrialTables a, b;
  append_trial(a, spec, o, RunMeta{});
  append_trial(b, spec, back, RunMeta{});
  std::ostringstream sa, sb;
  a.system_performance.write_csv(sa);
  b.system_performance.write_csv(sb);
  EXPECT_EQ(sa.str(), sb.str());
}

TEST(OutcomeIo, RejectsGarbage) {
  EXPECT_THROW(dds::outcome_from_yaml("status: [\n"), std::runtime_error);
  EXPECT_THROW(dds::outcome_from_yaml("status: weird\n"), std::runtime_error);
}

TEST(TrialFiles, ConfigAndSpecRoundTrip) {
  for (std::string ch : {"channel: {model: ideal}\n", "channel: {model: bernoulli, p: 0.25}\n"}) {
    std::string d = tmpdir("rt");
    RunConfig cfg = load_run_config(
        write_config(d, "allocator: {name: nearest, bundle_length: 2}\n" + ch +
                            "timing: {turn_quarter_s: 0.1, async_step_jitter_s: 0.30000000000000004}\n"));
    // dump -> load -> dump is a fixed point
    std::string d1 = dump_run_config(cfg);
    std::ofstream(d + "/dump.yaml") << d1;
    EXPECT_EQ(dump_run_config(load_run_config(d + "/dump.yaml")), d1);
    auto scs = load_selected_scenarios(cfg);
    TrialSpec spec = make_trial_spec(cfg, scs[1]);
    dds::write_trial_files(cfg, spec, d + "/work");
    TrialSpec back = dds::read_trial_spec(d + "/work/config.yaml", d + "/work/trial.yaml", nullptr);
    EXPECT_EQ(back.seed, spec.seed);
    EXPECT_EQ(back.starts, spec.starts);
    EXPECT_EQ(back.heading, spec.heading);
    EXPECT_EQ(back.scenario.targets, spec.scenario.targets);
    EXPECT_EQ(back.scenario.trial_id, spec.scenario.trial_id);
    EXPECT_EQ(back.scheduler.async_step_jitter_s, spec.scheduler.async_step_jitter_s);
    EXPECT_EQ(back.shell.turn_quarter_s, spec.shell.turn_quarter_s);
    EXPECT_EQ(back.allocator.name, spec.allocator.name);
    EXPECT_EQ(back.allocator.bundle_length, spec.allocator.bundle_length);
    // the same outcome from both specs (in-process)
    std::string why;
    EXPECT_TRUE(dds::outcomes_equal(run_trial_inproc(spec), run_trial_inproc(back), &why)) << why;
  }
}

TEST(Payload, ConversionRoundTrips) {
  std::vector<Payload> ps;
  ps.push_back(StateMsg{{3, 4}});
  ps.push_back(IntentMsg{{1, 2}, std::nullopt});
  ps.push_back(IntentMsg{{1, 2}, Cell{1, 3}});
  AcbbaEntry a;
  a.sender = 2;
  a.cell = {5, 6};
  a.winner = 1;
  a.bid = 0.1 + 0.2;
  a.timestamp = 12.75;
  a.has_bundle = true;
  a.order = 1;
  a.bundle_cells = {{5, 6}, {7, 8}};
  ps.push_back(a);
  ps.push_back(AcbbaEntry{});
  PiEntry p;
  p.sender = 1;
  p.cell = {2, 2};
  p.owner = 3;
  p.significance = -1.5e-7;
  p.path_cells = {{1, 1}};
  ps.push_back(p);
  ps.push_back(PiClearPath{3, 99.0});
  HipcEntry h;
  h.sender = 0;
  h.cell = {9, 9};
  h.removed = true;
  h.bundle_cells = {{9, 9}, {10, 9}, {11, 9}};
  ps.push_back(h);
  PluginMsg pm;
  pm.channel_category = 1;
  pm.data = {0, 1, 2, 250, 255};
  ps.push_back(pm);
  uint32_t seq = 1;
  for (auto& pl : ps) {
    Message m{1, seq++, 3.25, pl};
    mrtb_dds_DataMsg s;
    std::vector<mrtb_dds_CellT> scratch;
    dds::to_idl(m, 42, s, scratch);
    EXPECT_EQ(s.run_id, 42u);
    std::string why;
    auto back = dds::from_idl(s, 4, 19, why);
    ASSERT_TRUE(back) << why;
    EXPECT_EQ(back->sender, m.sender);
    EXPECT_EQ(back->seq, m.seq);
    EXPECT_EQ(back->sent_at, m.sent_at);
    EXPECT_EQ(back->payload.index(), m.payload.index());
    // re-encode and compare field by field through a second conversion
    mrtb_dds_DataMsg s2;
    std::vector<mrtb_dds_CellT> scratch2;
    dds::to_idl(*back, 42, s2, scratch2);
    ASSERT_EQ(scratch.size(), scratch2.size());
    for (size_t k = 0; k < scratch.size(); ++k) {
      EXPECT_EQ(scratch[k].x, scratch2[k].x);
      EXPECT_EQ(scratch[k].y, scratch2[k].y);
    }
    EXPECT_EQ(s.payload._d, s2.payload._d);
    EXPECT_EQ(back->category(), m.category());
    if (auto* q = std::get_if<PluginMsg>(&back->payload)) {  // bytes and channel category travel unchanged
      EXPECT_EQ(s.payload._d, 7);
      EXPECT_EQ(q->channel_category, 1);
      EXPECT_EQ(q->data, pm.data);
    }
    EXPECT_FALSE(dds::outcome_to_yaml(TrialOutcome(), dds::TruthLog()).empty());
  }
  // malformed samples are refused with a reason
  Message m{7, 1, 0, StateMsg{{1, 1}}};
  mrtb_dds_DataMsg s;
  std::vector<mrtb_dds_CellT> scratch;
  dds::to_idl(m, 1, s, scratch);
  std::string why;
  EXPECT_FALSE(dds::from_idl(s, 4, 19, why));
  EXPECT_NE(why.find("out of range"), std::string::npos);
  s.sender = 1;
  s.payload._d = 12;  // 6..11 are plugin messages
  EXPECT_FALSE(dds::from_idl(s, 4, 19, why));
  EXPECT_NE(why.find("unknown payload discriminator 12"), std::string::npos) << why;
  s.payload._d = 0;
  s.payload._u.state.loc.x = 40;
  EXPECT_FALSE(dds::from_idl(s, 4, 19, why));
  // a plugin message over the size bound, or with a length but no bytes, is malformed
  std::vector<uint8_t> big(kPluginMsgMaxBytes + 1, 7);
  s.payload._d = 6;
  s.payload._u.plugin.data._buffer = big.data();
  s.payload._u.plugin.data._length = s.payload._u.plugin.data._maximum = uint32_t(big.size());
  s.payload._u.plugin.data._release = false;
  EXPECT_FALSE(dds::from_idl(s, 4, 19, why));
  EXPECT_NE(why.find("plugin message of 1025 bytes"), std::string::npos) << why;
  s.payload._u.plugin.data._length = 3;
  EXPECT_TRUE(dds::from_idl(s, 4, 19, why)) << why;
  s.payload._u.plugin.data._buffer = nullptr;
  EXPECT_FALSE(dds::from_idl(s, 4, 19, why));
}

// The testbed processes' scheduling (mrtb-world / mrtb-agent call it first): the calling thread and the
// threads it creates afterwards (as Cyclone's are) run SCHED_BATCH. On a thread of its own, so the test
// process keeps its policy.
TEST(BatchScheduling, CallerAndLaterThreadsAreBatch) {
  int caller = -1, later = -1, before_call = -1, off = -1;
  bool ok = false, off_ok = true;
  std::thread([&] {  // MRTB_DDS_SCHED_BATCH=0: left alone
    ::setenv("MRTB_DDS_SCHED_BATCH", "0", 1);
    off_ok = dds::use_batch_scheduling();
    off = sched_getscheduler(0);
    ::unsetenv("MRTB_DDS_SCHED_BATCH");
  }).join();
  EXPECT_FALSE(off_ok);
  EXPECT_EQ(off, SCHED_OTHER);
  std::thread t([&] {
    before_call = sched_getscheduler(0);
    ok = dds::use_batch_scheduling();
    caller = sched_getscheduler(0);
    std::thread([&] { later = sched_getscheduler(0); }).join();
  });
  t.join();
  EXPECT_EQ(before_call, SCHED_OTHER);
  ASSERT_TRUE(ok);
  EXPECT_EQ(caller, SCHED_BATCH);
  EXPECT_EQ(later, SCHED_BATCH);
  EXPECT_EQ(sched_getscheduler(0), SCHED_OTHER);  // this thread untouched
}

TEST(CycloneXml, LoopbackOnly) {
  std::string x = dds::cyclone_xml(17, "mrtb-abc", 7);
  EXPECT_NE(x.find("<Domain id=\"17\">"), std::string::npos);
  EXPECT_NE(x.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos);
  EXPECT_NE(x.find("<Peer address=\"127.0.0.1\" />"), std::string::npos);
  EXPECT_NE(x.find("<Tag>mrtb-abc</Tag>"), std::string::npos);
  EXPECT_NE(x.find("name=\"lo\""), std::string::npos);
  EXPECT_NE(x.find("<WriteBatch>true</WriteBatch>"), std::string::npos);  // every write site flushes
  EXPECT_NE(x.find("<SPDPInterval>100ms</SPDPInterval>"), std::string::npos);  // one host: announce often
  // writers block only far above the acknowledgement threshold (transport loss)
  EXPECT_NE(x.find("<WhcHigh>50kB</WhcHigh><WhcHighInit>50kB</WhcHighInit><WhcAdaptive>false</WhcAdaptive>"),
            std::string::npos);
}

TEST(CycloneXml, ExtraSettingsFollowAsASecondDomainElement) {
  dds::CycloneXmlOptions o;
  o.domain_id = 5;
  o.tag = "t";
  o.extra_xml = "<Internal><Test><XmitLossiness>100</XmitLossiness></Test></Internal>";
  const std::string x = dds::cyclone_xml(o);
  const auto first = x.find("<Domain id=\"5\">"), second = x.find("<Domain id=\"5\">", first + 1);
  ASSERT_NE(second, std::string::npos) << x;
  EXPECT_GT(x.find("<XmitLossiness>100</XmitLossiness>"), second);
  EXPECT_GT(second, x.find("</Domain>"));  // after the generated settings: Cyclone lets the later one win
  EXPECT_EQ(dds::cyclone_xml(5, "t", 8), [] {
    dds::CycloneXmlOptions p;
    p.domain_id = 5;
    p.tag = "t";
    return dds::cyclone_xml(p);
  }());
}

TEST(Launcher, ParsesTheThreeKinds) {
  EXPECT_EQ(dds::Launcher::parse("local").kind, dds::Launcher::Kind::Local);
  auto n = dds::Launcher::parse("netns mrtb-a");
  EXPECT_EQ(n.kind, dds::Launcher::Kind::Netns);
  EXPECT_EQ(n.target, "mrtb-a");
  auto s = dds::Launcher::parse("ssh robot@lab-1");
  EXPECT_EQ(s.kind, dds::Launcher::Kind::Ssh);
  EXPECT_EQ(s.target, "robot@lab-1");
  EXPECT_THROW(dds::Launcher::parse("ssh"), std::invalid_argument);
  EXPECT_THROW(dds::Launcher::parse("local x"), std::invalid_argument);
  EXPECT_THROW(dds::Launcher::parse("rsh h"), std::invalid_argument);
}

TEST(Launcher, CommandLines) {
  EXPECT_EQ(dds::shell_quote("a b"), "'a b'");
  EXPECT_EQ(dds::shell_quote("it's"), "'it'\\''s'");
  EXPECT_EQ(dds::netns_argv("/usr/sbin/ip", "ns1", "/b/mrtb-agent", {"--robot", "2"}),
            (std::vector<std::string>{"/usr/sbin/ip", "netns", "exec", "ns1", "/b/mrtb-agent", "--robot", "2"}));
  const std::string run = dds::ssh_run_command({"CYCLONEDDS_URI=file:///r/x.xml", "MRTB_RUN_ID=ab"},
                                               "/opt/b/mrtb-agent", {"--log", "/r/agent 00.log"}, "/r/.h-1.pgid");
  EXPECT_EQ(run,
            "exec setsid sh -c 'echo $$ > '\\''/r/.h-1.pgid'\\'' && exec env '\\''CYCLONEDDS_URI=file:///r/x.xml'\\'' "
            "'\\''MRTB_RUN_ID=ab'\\'' '\\''/opt/b/mrtb-agent'\\'' '\\''--log'\\'' '\\''/r/agent 00.log'\\'''");
  auto argv = dds::ssh_argv("robot@h", run);
  ASSERT_GE(argv.size(), 4u);
  EXPECT_EQ(argv[0], "ssh");
  EXPECT_NE(std::find(argv.begin(), argv.end(), "BatchMode=yes"), argv.end());
  EXPECT_EQ(argv[argv.size() - 3], "robot@h");
  EXPECT_EQ(argv[argv.size() - 2], "--");
  EXPECT_EQ(argv.back(), run);
  EXPECT_EQ(dds::ssh_signal_command("/r/.h-1.pgid", 15),
            "test -r '/r/.h-1.pgid' && kill -15 -- -\"$(cat '/r/.h-1.pgid')\" 2>/dev/null; true");
  EXPECT_EQ(dds::ssh_check_command("/opt/b", "/r/t"),
            "'/opt/b/mrtb-world' --version && '/opt/b/mrtb-agent' --version && test -r '/r/t/config.yaml' && echo "
            "work-dir-ok");
}

// Per host: its own interface, every used host's address as a unicast peer, no loopback, no multicast;
// the processes' commands go through their host's launcher and point at that host's file.
TEST(Launcher, PlacementPerHost) {
  TestbedConfig tb;
  tb.hosts = {{"w", "netns ns-w", "veth-w", "10.213.0.1", ""},
              {"a", "ssh robot@a", "eth0", "10.213.0.2", "/opt/b"},
              {"unused", "local", "eth9", "10.213.0.9", ""}};
  tb.world_host = "w";
  tb.agent_hosts = {"w", "a"};
  tb.cyclonedds_xml = "<Internal><NackDelay>1ms</NackDelay></Internal>";
  dds::Placement pl(tb, 3, 17, "mrtb-x", "/local/bin");
  EXPECT_EQ(pl.host_of(0), "w");
  EXPECT_EQ(pl.host_of(1), "w");
  EXPECT_EQ(pl.host_of(2), "a");
  EXPECT_EQ(pl.host_of(3), "w");
  const std::string xw = pl.xml_for_host("w"), xa = pl.xml_for_host("a");
  EXPECT_NE(xw.find("<NetworkInterface name=\"veth-w\" />"), std::string::npos) << xw;
  EXPECT_NE(xa.find("<NetworkInterface name=\"eth0\" />"), std::string::npos);
  for (const auto& x : {xw, xa}) {
    EXPECT_NE(x.find("<Peers><Peer address=\"10.213.0.1\" /><Peer address=\"10.213.0.2\" /></Peers>"),
              std::string::npos)
        << x;
    EXPECT_EQ(x.find("127.0.0.1"), std::string::npos);
    EXPECT_EQ(x.find("\"lo\""), std::string::npos);
    EXPECT_EQ(x.find("10.213.0.9"), std::string::npos);
    EXPECT_NE(x.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos);
    EXPECT_NE(x.find("<Tag>mrtb-x</Tag>"), std::string::npos);
    EXPECT_NE(x.find("<NackDelay>1ms</NackDelay>"), std::string::npos);
    EXPECT_EQ(x.find("SPDPInterval"), std::string::npos) << "announcements across hosts at Cyclone's pace";
    EXPECT_EQ(x.find("Watermarks"), std::string::npos) << "across hosts Cyclone's adaptive watermarks";
    EXPECT_NE(x.find("<HeartbeatInterval min=\"5ms\" minsched=\"20ms\" max=\"8s\">100ms</HeartbeatInterval>"),
              std::string::npos)
        << "across hosts heartbeats that do not feed a congested link";
  }
  const std::vector<std::string> env{"PATH=/usr/bin", "CYCLONEDDS_URI=file:///r/cyclonedds.xml", "MRTB_RUN_ID=ab"};
  auto w = pl.command(0, "mrtb-world", {"--x"}, env, "/r", 1);
  EXPECT_EQ(fs::path(w.exe).filename(), "ip");
  EXPECT_EQ(w.args, (std::vector<std::string>{"netns", "exec", "ns-w", "/local/bin/mrtb-world", "--x"}));
  EXPECT_EQ(w.cpu, 1);
  EXPECT_NE(std::find(w.env.begin(), w.env.end(), "CYCLONEDDS_URI=file:///r/cyclonedds-w.xml"), w.env.end());
  EXPECT_TRUE(w.ssh_target.empty());
  auto a = pl.command(2, "mrtb-agent", {"--robot", "1"}, env, "/r", 1);
  EXPECT_EQ(fs::path(a.exe).filename(), "ssh");
  EXPECT_EQ(a.cpu, -1);
  EXPECT_EQ(a.ssh_target, "robot@a");
  EXPECT_EQ(a.remote_pidfile, "/r/.a-2.pgid");
  EXPECT_EQ(a.args.back(), dds::ssh_run_command({"CYCLONEDDS_URI=file:///r/cyclonedds-a.xml", "MRTB_RUN_ID=ab"},
                                                "/opt/b/mrtb-agent", {"--robot", "1"}, "/r/.a-2.pgid"));
  // without hosts: local, loopback, the single cyclonedds.xml
  dds::Placement one(TestbedConfig{}, 2, 3, "t", "/local/bin");
  auto l = one.command(1, "mrtb-agent", {"--robot", "0"}, env, "/r", -1);
  EXPECT_EQ(l.exe, "/local/bin/mrtb-agent");
  EXPECT_EQ(l.args, (std::vector<std::string>{"--robot", "0"}));
  EXPECT_EQ(l.env, env);
  EXPECT_EQ(one.xml_for_host(""), dds::cyclone_xml(3, "t", 5));
  EXPECT_NE(one.xml_for_host("").find("<SPDPInterval>100ms</SPDPInterval>"), std::string::npos);
  EXPECT_NE(one.xml_for_host("").find("<WhcAdaptive>false</WhcAdaptive>"), std::string::npos);
  EXPECT_NE(one.xml_for_host("").find(">10ms</HeartbeatInterval>"), std::string::npos);
}

// Pre-flight: a netns host whose namespace does not exist is a one-line error before any spawn.
TEST(Launcher, MissingNamespaceIsReportedBeforeAnySpawn) {
  TestbedConfig tb;
  tb.hosts = {{"w", "netns mrtb-no-such-namespace-" + std::to_string(::getpid()), "veth-w", "10.213.0.1", ""}};
  tb.world_host = "w";
  tb.agent_hosts = {"w"};
  dds::Placement pl(tb, 2, 3, "t", "/local/bin");
  try {
    pl.check("/tmp");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("host w: network namespace 'mrtb-no-such-namespace-"), std::string::npos)
        << e.what();
  }
  dds::Placement local(TestbedConfig{}, 2, 3, "t", "/local/bin");
  EXPECT_NO_THROW(local.check("/tmp"));
}

namespace {
// The InputError text of check_hosts(tb) ("" if it passes).
std::string host_problem(const TestbedConfig& tb) {
  try {
    dds::check_hosts(tb, "c.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
TestbedConfig one_host(const std::string& launcher, const std::string& interface, const std::string& address) {
  TestbedConfig tb;
  tb.hosts = {{"w", launcher, interface, address, ""}};
  tb.world_host = "w";
  tb.agent_hosts = {"w"};
  return tb;
}
bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }
}  // namespace

// testbed.hosts against this machine (check_hosts), before anything runs: a missing network namespace,
// an interface that does not exist there and an address that is not there are each one line naming the
// key. As root, also inside a network namespace the test makes (a veth pair, 10.213.9.1 on one end).
TEST(Launcher, HostsAreCheckedAgainstTheMachineNamingTheKey) {
  std::string absent = "10.213.250.1";  // an address this machine does not have
  for (int k = 2; k < 250; ++k) {
    bool mine = false;
    for (auto& i : dds::network_interfaces())
      for (auto& a : i.addresses) mine = mine || a == absent;
    if (!mine) break;
    absent = "10.213.250." + std::to_string(k);
  }
  EXPECT_EQ(host_problem(one_host("local", "lo", "127.0.0.1")), "");
  EXPECT_EQ(host_problem(one_host("local", "127.0.0.1", "127.0.0.1")), "");  // an interface named by its address
  std::string e = host_problem(one_host("local", "mrtb-no-if0", "127.0.0.1"));
  EXPECT_TRUE(has(e, "c.yaml: key 'testbed.hosts[0].interface': no interface 'mrtb-no-if0' in this host")) << e;
  e = host_problem(one_host("local", "lo", absent));
  EXPECT_TRUE(has(e, "c.yaml: key 'testbed.hosts[0].address': " + absent + " is not an address of this host")) << e;
  const std::string missing = "mrtb-no-such-namespace-" + std::to_string(::getpid());
  e = host_problem(one_host("netns " + missing, "veth-w", "10.213.0.1"));
  EXPECT_TRUE(has(e, "c.yaml: key 'testbed.hosts[0].launcher': network namespace '" + missing + "' does not exist"))
      << e;
  // A host no process is placed on is not checked.
  TestbedConfig spare = one_host("local", "lo", "127.0.0.1");
  spare.hosts.push_back({"spare", "netns " + missing, "x", "10.213.0.9", ""});
  EXPECT_EQ(host_problem(spare), "");

  if (::geteuid() != 0 || std::system("ip -V >/dev/null 2>&1") != 0) {
    std::cout << "not root or no iproute2: the network namespace case is not run\n";
    return;
  }
  const std::string ns = "mrtb-pf-" + std::to_string(::getpid());
  ASSERT_EQ(std::system(("ip netns add " + ns + " && ip -n " + ns + " link add va type veth peer name vb && ip -n " +
                         ns + " addr add 10.213.9.1/24 dev va")
                            .c_str()),
            0);
  struct Gone {
    std::string ns;
    ~Gone() { (void)std::system(("ip netns del " + ns + " 2>/dev/null").c_str()); }
  } gone{ns};
  EXPECT_EQ(host_problem(one_host("netns " + ns, "va", "10.213.9.1")), "");
  e = host_problem(one_host("netns " + ns, "eth0", "10.213.9.1"));
  EXPECT_TRUE(has(e, "key 'testbed.hosts[0].interface': no interface 'eth0' in network namespace '" + ns + "'")) << e;
  EXPECT_TRUE(has(e, "va")) << "the interfaces there are listed: " << e;
  e = host_problem(one_host("netns " + ns, "va", "10.213.9.2"));
  EXPECT_TRUE(has(e, "key 'testbed.hosts[0].address': 10.213.9.2 is not an address of network namespace '" + ns +
                         "' (there: 10.213.9.1)"))
      << e;
}

// As a user meets it: `mrtb run` of a config whose host names a missing network namespace exits 2 with
// one line naming the key, before any process starts or any folder is written.
TEST(Launcher, MrtbRunWithAMissingNamespaceExits2NamingTheKey) {
  const std::string d = tmpdir("hosts-run");
  const std::string missing = "mrtb-no-such-namespace-" + std::to_string(::getpid());
  const std::string cfg =
      write_config(d, "testbed:\n  hosts:\n    - {name: w, launcher: netns " + missing +
                          ", interface: veth-w, address: 10.213.0.1}\n  world_host: w\n  agent_hosts: [w]\n");
  EXPECT_EQ(test::run_command({test::mrtb_tool(), "run", cfg, "--out", d + "/out"}, d + "/out.txt", d + "/err.txt"), 2);
  std::ifstream ef(d + "/err.txt");
  std::string err((std::istreambuf_iterator<char>(ef)), {});
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_TRUE(has(err, "key 'testbed.hosts[0].launcher': network namespace '" + missing + "' does not exist")) << err;
  EXPECT_FALSE(fs::exists(d + "/out"));
}

// The retry paths' dedup (dedup.hpp): a stream item that arrives twice (reliable original and
// best-effort copy, either first) is released once, and items are released in sequence order even
// when a copy overtakes a gap.
TEST(Dedup, InOrderMergeReleasesEachOnceInOrder) {
  dds::InOrderMerge<std::string> m;
  std::vector<std::string> out;
  auto sink = [&](std::string&& v) { out.push_back(std::move(v)); };
  m.push(1, "wake1", sink);
  m.push(1, "wake1 (copy)", sink);  // the copy after the original
  m.push(3, "reply3 (copy)", sink);  // overtakes the lost 2: held
  EXPECT_EQ(out, (std::vector<std::string>{"wake1"}));
  EXPECT_EQ(m.held(), 1u);
  m.push(3, "reply3", sink);  // held already: a duplicate
  m.push(2, "draw2", sink);   // fills the gap: 2 then 3
  m.push(2, "draw2 (copy)", sink);
  EXPECT_EQ(out, (std::vector<std::string>{"wake1", "draw2", "reply3 (copy)"}));
  EXPECT_EQ(m.next(), 4u);
  EXPECT_EQ(m.held(), 0u);
  EXPECT_EQ(m.duplicates(), 3);
}

TEST(Dedup, SeenSamplesAcceptsEachSenderSeqOnce) {
  dds::SeenSamples s;
  EXPECT_TRUE(s.first(1, 1));
  EXPECT_FALSE(s.first(1, 1));  // the second copy
  EXPECT_TRUE(s.first(1, 3));   // a copy ahead of the reliable stream
  EXPECT_TRUE(s.first(2, 1));   // another sender's seq 1
  EXPECT_TRUE(s.first(1, 2));   // the gap fills
  EXPECT_FALSE(s.first(1, 2));
  EXPECT_FALSE(s.first(1, 3));  // below the watermark now
  EXPECT_TRUE(s.first(1, 4));
  std::mt19937 rng(7);  // every seq offered twice in a random order: each accepted exactly once
  std::vector<uint32_t> v;
  for (uint32_t q = 1; q <= 500; ++q) v.insert(v.end(), {q, q});
  std::shuffle(v.begin(), v.end(), rng);
  int accepted = 0;
  for (uint32_t q : v) accepted += s.first(3, q) ? 1 : 0;
  EXPECT_EQ(accepted, 500);
  s.clear();  // a new trial: seqs start again
  EXPECT_TRUE(s.first(1, 1));
}

// The stall watch, driven by hand (no heartbeat thread): gaps between ticks longer than kMinNs are
// stalls, less the tick period; a gap still open counts up to now.
TEST(StallWatch, GapsAboveTheThresholdAreStallsAndAnOpenGapCounts) {
  using dds::StallWatch;
  StallWatch w(false);
  const int64_t t0 = dds::mono_ns(), ms = 1000000;
  w.tick(t0);
  for (int i = 1; i <= 10; ++i) w.tick(t0 + i * 20 * ms);
  w.tick(t0 + 200 * ms + StallWatch::kMinNs);  // exactly the threshold: not a stall
  const int64_t t1 = t0 + 200 * ms + StallWatch::kMinNs;
  EXPECT_EQ(w.stalled_ns(t1), 0);
  EXPECT_EQ(w.last_stall_end(t1), 0);
  w.tick(t1 + 3000 * ms);  // stood still 3 s
  const int64_t t2 = t1 + 3000 * ms;
  EXPECT_EQ(w.stalled_ns(t2), 3000 * ms - StallWatch::kTickNs);
  EXPECT_EQ(w.last_stall_end(t2), t2);
  w.tick(t2 + 20 * ms);
  EXPECT_EQ(w.stalled_ns(t2 + 20 * ms), 3000 * ms - StallWatch::kTickNs);
  EXPECT_EQ(w.last_stall_end(t2 + 20 * ms), t2);
  // No tick for a second now: that gap is open and counts already.
  const int64_t t3 = t2 + 20 * ms + 1000 * ms;
  EXPECT_EQ(w.stalled_ns(t3), 3000 * ms - StallWatch::kTickNs + 1000 * ms - StallWatch::kTickNs);
  EXPECT_EQ(w.last_stall_end(t3), t3);
  EXPECT_EQ(w.stalled_ns(t2 + 20 * ms + 100 * ms), 3000 * ms - StallWatch::kTickNs);  // below the threshold
}

// With its heartbeat: a process stopped for a second sees that stall.
TEST(StallWatch, AStoppedProcessSeesItsStall) {
  const pid_t child = ::fork();
  if (child == 0) {
    dds::StallWatch w;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    ::raise(SIGSTOP);  // the parent continues us after a second
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    const int64_t s = w.stalled_ns(dds::mono_ns());
    ::_exit(s >= 800000000 ? 0 : 1);
  }
  ASSERT_GT(child, 0);
  int st = 0;
  ASSERT_EQ(::waitpid(child, &st, WUNTRACED), child);
  ASSERT_TRUE(WIFSTOPPED(st));
  std::this_thread::sleep_for(std::chrono::seconds(1));
  ::kill(child, SIGCONT);
  ASSERT_EQ(::waitpid(child, &st, 0), child);
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << "the stall of a stopped process was not seen";
}
