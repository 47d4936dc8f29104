// The DDS runner's own parts: the resolved config + trial file round trip, and the launchers (where a
// process runs: local, netns, ssh; their command lines and per-host Cyclone configurations; testbed.hosts
// checked against this machine, also through `mrtb run`).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "mrtb/core/errors.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/link/cyclone_xml.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/testbed/launcher.hpp"
#include "mrtb/testbed/run_files.hpp"
#include "mrtb/world/outcome_io.hpp"

#include "support/test_util.hpp"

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
    TrialSpec back = load_trial_description(d + "/work/trial.yaml").spec;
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
            "exec setsid -w sh -c 'echo $$ > '\\''/r/.h-1.pgid'\\'' && exec env '\\''CYCLONEDDS_URI=file:///r/x.xml'\\'' "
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
            "'/opt/b/mrtb-world' --version && '/opt/b/mrtb-agent' --version && test -r '/r/t/trial.yaml' && echo "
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
  EXPECT_FALSE(a.ctl_on_stdio);
  // The world with its control socket: on a netns host as fd 3 (spawn), on an ssh host on the ssh
  // session's stdin / stdout, which the remote shell moves to fds 3 and 4 before the exec.
  EXPECT_FALSE(pl.over_ssh(0));
  EXPECT_FALSE(pl.command(0, "mrtb-world", {"--x"}, env, "/r", 1, true).ctl_on_stdio);
  TestbedConfig tb_ssh = tb;
  tb_ssh.world_host = "a";
  dds::Placement ps(tb_ssh, 3, 17, "mrtb-x", "/local/bin");
  EXPECT_TRUE(ps.over_ssh(0));
  auto ws = ps.command(0, "mrtb-world", {"--x"}, env, "/r", 1, true);
  EXPECT_TRUE(ws.ctl_on_stdio);
  EXPECT_EQ(ws.args.back(), dds::ssh_run_command({"CYCLONEDDS_URI=file:///r/cyclonedds-a.xml", "MRTB_RUN_ID=ab"},
                                                 "/opt/b/mrtb-world", {"--x"}, "/r/.a-0.pgid", true));
  EXPECT_NE(ws.args.back().find("'\\''--x'\\'' 3<&0 4>&1 1>&2 0</dev/null'"), std::string::npos) << ws.args.back();
  EXPECT_EQ(dds::kSshCtlInFd, 3);
  EXPECT_EQ(dds::kSshCtlOutFd, 4);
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
