#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "mrtb/orchestrator/config.hpp"
#include "mrtb/world/errors.hpp"

using namespace mrtb;
namespace fs = std::filesystem;

namespace {
struct TempDir {
  fs::path p;
  TempDir() {
    p = fs::temp_directory_path() / ("mrtb-cfg-" + std::to_string(::getpid()) + "-" + std::to_string(rand()));
    fs::create_directories(p);
    fs::copy_file(std::string(MRTB_SHARED_DIR) + "/data/known_visit_10target_300.csv", p / "s.csv");
  }
  ~TempDir() { fs::remove_all(p); }
  std::string write(const std::string& name, const std::string& text) {
    std::ofstream(p / name) << text;
    return (p / name).string();
  }
};

const std::string kBase = R"(mission:
  grid_size: 19
  robots: 4
  scenario_file: s.csv
  num_trials: 2
allocator:
  name: nearest
  bundle_length: 3
channel:
  model: bernoulli
  p: 0.25
)";

std::string error_of(TempDir& d, const std::string& yaml) {
  std::string path = d.write("c.yaml", yaml);
  try {
    load_run_config(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Config, LoadsAndResolvesDefaults) {
  TempDir d;
  auto c = load_run_config(d.write("c.yaml", kBase));
  EXPECT_EQ(c.mission.robots, 4);
  EXPECT_EQ(c.allocator.bundle_length, 3);
  ASSERT_TRUE(std::holds_alternative<netem::BernoulliLoss>(c.channel.loss));
  EXPECT_EQ(std::get<netem::BernoulliLoss>(c.channel.loss).p, 0.25);
  EXPECT_EQ(c.shell.blocked_goal_rule, BlockedGoalRule::Legacy);
  EXPECT_EQ(c.caps.max_events, 20000);
  EXPECT_EQ(c.mission.scenario_path, (d.p / "s.csv").lexically_normal().string());
  EXPECT_EQ(load_selected_scenarios(c).size(), 2u);
}

TEST(Config, ResolvedDumpLoadsBackToTheSameConfig) {
  TempDir d;
  auto c = load_run_config(d.write("c.yaml", kBase + "timing:\n  turn_quarter_s: 0.35\nseed: 7\n"));
  std::string dumped = dump_run_config(c);
  auto c2 = load_run_config(d.write("again.yaml", dumped));
  EXPECT_EQ(dump_run_config(c2), dumped);
  EXPECT_EQ(c2.shell.turn_quarter_s, 0.35);
  EXPECT_EQ(c2.seed.base, 7u);
}

TEST(Config, UnknownKeyNamesFileAndKey) {
  TempDir d;
  auto e = error_of(d, kBase + "allocator_typo: 1\n");
  EXPECT_NE(e.find("c.yaml: key 'allocator_typo': unknown key"), std::string::npos) << e;
  auto e2 = error_of(d, kBase + "caps:\n  max_event: 3\n");
  EXPECT_NE(e2.find("key 'caps.max_event': unknown key"), std::string::npos) << e2;
}

TEST(Config, BundleLengthBelowOneIsRejected) {
  TempDir d;
  std::string y = kBase;
  y.replace(y.find("bundle_length: 3"), 16, "bundle_length: 0");
  auto e = error_of(d, y);
  EXPECT_NE(e.find("key 'allocator.bundle_length': must be >= 1 (got 0)"), std::string::npos) << e;
}

TEST(Config, MoreRobotsThanGridSideIsRejected) {
  TempDir d;
  std::string y = kBase;
  y.replace(y.find("robots: 4"), 9, "robots: 20");
  auto e = error_of(d, y);
  EXPECT_NE(e.find("key 'mission.robots': more robots (20) than the grid side (19)"), std::string::npos) << e;
}

TEST(Config, BadValuesAreRejectedWithTheReason) {
  TempDir d;
  std::string y = kBase;
  y.replace(y.find("p: 0.25"), 7, "p: 1.5");
  EXPECT_NE(error_of(d, y).find("key 'channel.p': must be in [0, 1] (got 1.5)"), std::string::npos);
  std::string y2 = kBase;
  y2.replace(y2.find("name: nearest"), 13, "name: bogus");
  EXPECT_NE(error_of(d, y2).find("key 'allocator.name': unknown allocator 'bogus'"), std::string::npos);
  std::string y3 = kBase;
  y3.replace(y3.find("model: bernoulli"), 16, "model: carrier_pigeon");
  EXPECT_NE(error_of(d, y3).find("key 'channel.model': unknown loss model 'carrier_pigeon'"), std::string::npos);
  EXPECT_NE(error_of(d, kBase + "timing:\n  turn_quarter_s: fast\n").find("key 'timing.turn_quarter_s': must be a number"),
            std::string::npos);
}

TEST(Config, MissingScenarioFileIsRejected) {
  TempDir d;
  std::string y = kBase;
  y.replace(y.find("s.csv"), 5, "nope.csv");
  auto e = error_of(d, y);
  EXPECT_NE(e.find("nope.csv: cannot open scenario file"), std::string::npos) << e;
}

TEST(Config, YamlSyntaxErrorNamesTheFileAndLine) {
  TempDir d;
  auto e = error_of(d, "mission: [unclosed\n");
  EXPECT_NE(e.find("c.yaml:"), std::string::npos) << e;
}

TEST(RunCommand, BadConfigExitsTwoAndWritesNothing) {
  TempDir d;
  std::string out = (d.p / "out").string();
  std::string y = kBase + "output:\n  dir: " + out + "\n";
  y.replace(y.find("robots: 4"), 9, "robots: 40");
  std::string cfg = d.write("bad.yaml", y);
  std::string cmd = std::string(MRTB_BIN_DIR) + "/mrtb run " + cfg + " --transport inproc >/dev/null 2>" +
                    (d.p / "err.txt").string();
  int rc = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(rc));
  EXPECT_EQ(WEXITSTATUS(rc), 2);
  EXPECT_FALSE(fs::exists(out));
  std::ifstream ef(d.p / "err.txt");
  std::string err((std::istreambuf_iterator<char>(ef)), {});
  EXPECT_NE(err.find("bad.yaml: key 'mission.robots'"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;  // one line
}

TEST(RunCommand, InprocRunWritesTheRunFolder) {
  TempDir d;
  std::string out = (d.p / "out").string();
  std::string cfg = d.write("ok.yaml", kBase + "output:\n  dir: " + out + "\n");
  std::string cmd = std::string(MRTB_BIN_DIR) + "/mrtb run " + cfg + " --transport inproc --quiet >/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  for (auto f : {"config_used.yaml", "run.yaml", "trial_summary.csv", "system_performance.csv",
                 "robot_performance.csv", "target_performance.csv"})
    EXPECT_TRUE(fs::exists(fs::path(out) / f)) << f;
  // config_used.yaml is a loadable, fully resolved config
  auto c = load_run_config((fs::path(out) / "config_used.yaml").string());
  EXPECT_EQ(c.allocator.name, "nearest");
  EXPECT_EQ(c.testbed.transport, "inproc");
}

TEST(RunFolder, StagingFolderOfAKilledRunIsRemovedByTheNextRun) {
  TempDir d;
  const fs::path stale = d.p / ".out.tmp-999999999";  // no such pid
  fs::create_directories(stale / "trials");
  const fs::path live = d.p / (".out.tmp-" + std::to_string(::getppid()));  // a live process's
  fs::create_directories(live);
  std::string out = (d.p / "out").string();
  std::string cfg = d.write("ok.yaml", kBase + "output:\n  dir: " + out + "\n");
  ASSERT_EQ(std::system((std::string(MRTB_BIN_DIR) + "/mrtb run " + cfg + " --transport inproc --quiet >/dev/null").c_str()), 0);
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_TRUE(fs::exists(live));  // another live run's staging folder is left alone
  EXPECT_TRUE(fs::exists(fs::path(out) / "system_performance.csv"));
}

// testbed.cyclonedds_xml: a fragment of <Domain> children, checked for well-formedness at load time.
TEST(Config, CycloneXmlFragmentIsCheckedAndDumped) {
  TempDir d;
  auto c = load_run_config(d.write(
      "c.yaml", kBase + "testbed:\n  cyclonedds_xml: '<Internal><Test><XmitLossiness>100</XmitLossiness></Test></Internal>'\n"));
  EXPECT_EQ(c.testbed.cyclonedds_xml, "<Internal><Test><XmitLossiness>100</XmitLossiness></Test></Internal>");
  auto c2 = load_run_config(d.write("again.yaml", dump_run_config(c)));
  EXPECT_EQ(c2.testbed.cyclonedds_xml, c.testbed.cyclonedds_xml);
  EXPECT_EQ(dump_run_config(c2), dump_run_config(c));
  // comments, attributes, self-closing elements, entities are fine
  EXPECT_EQ(error_of(d, kBase + "testbed:\n  cyclonedds_xml: |\n    <!-- x -->\n    <Internal><HeartbeatInterval min=\"1ms\">2ms</HeartbeatInterval></Internal>\n    <General><Interfaces><NetworkInterface name='lo' /></Interfaces></General>\n"),
            "");
  struct Bad {
    std::string xml, why;
  };
  for (const Bad& b : std::vector<Bad>{
           {"<Internal><NackDelay>1ms</Internal>", "</Internal> closes <NackDelay>"},
           {"<Internal>", "<Internal> is not closed"},
           {"</Internal>", "</Internal> closes nothing"},
           {"<Internal><HeartbeatInterval min=1ms>2ms</HeartbeatInterval></Internal>", "attribute 'min' of <HeartbeatInterval> is not quoted"},
           {"<Internal>a & b</Internal>", "bad '&'"},
           {"hello", "text outside any element"},
           {"<?xml version=\"1.0\"?><Internal/>", "no declarations here"},
           {"<Domain id=\"1\"><Internal/></Domain>", "give the children of <Domain>"},
           {"<1bad/>", "bad element name '1bad'"},
       }) {
    const auto e = error_of(d, kBase + "testbed:\n  cyclonedds_xml: '" + b.xml + "'\n");
    EXPECT_NE(e.find("c.yaml: key 'testbed.cyclonedds_xml': " + b.why), std::string::npos) << b.xml << " -> " << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << "one line: " << e;
  }
}

TEST(Config, HostsPlaceTheProcessesAndAreCheckedStrictly) {
  TempDir d;
  const std::string hosts = "testbed:\n  hosts:\n"
                            "    - {name: w, launcher: netns mrtb-w, interface: veth-w, address: 10.213.0.1}\n"
                            "    - {name: a, launcher: ssh robot@lab-a, interface: eth0, address: 10.213.0.2, bin_dir: /opt/mrtb/bin}\n"
                            "    - {name: l, launcher: local, interface: eth1, address: 10.213.0.3}\n"
                            "  world_host: w\n  agent_hosts: [a, l]\n";
  auto c = load_run_config(d.write("c.yaml", kBase + hosts));
  ASSERT_EQ(c.testbed.hosts.size(), 3u);
  EXPECT_EQ(c.testbed.hosts[1].launcher, "ssh robot@lab-a");
  EXPECT_EQ(c.testbed.hosts[1].bin_dir, "/opt/mrtb/bin");
  EXPECT_EQ(c.testbed.world_host, "w");
  EXPECT_EQ(c.testbed.agent_hosts, (std::vector<std::string>{"a", "l"}));
  auto c2 = load_run_config(d.write("again.yaml", dump_run_config(c)));
  EXPECT_EQ(dump_run_config(c2), dump_run_config(c));
  EXPECT_EQ(c2.testbed.hosts[2].address, "10.213.0.3");
  auto bad = [&](const std::string& from, const std::string& to) {
    std::string y = kBase + hosts;
    y.replace(y.find(from), from.size(), to);
    return error_of(d, y);
  };
  EXPECT_NE(bad("netns mrtb-w", "telnet x").find("key 'testbed.hosts[0].launcher': must be 'local', 'ssh HOST' or 'netns NAME'"), std::string::npos);
  EXPECT_NE(bad("netns mrtb-w", "netns a;rm").find("key 'testbed.hosts[0].launcher': 'netns' needs one namespace name"), std::string::npos);
  EXPECT_NE(bad("ssh robot@lab-a", "ssh -oProxyCommand=x").find("key 'testbed.hosts[1].launcher'"), std::string::npos);
  EXPECT_NE(bad("10.213.0.1", "127.0.0.1").find("key 'testbed.hosts[0].address': a loopback address"), std::string::npos);
  EXPECT_NE(bad("10.213.0.1", "239.1.2.3").find("key 'testbed.hosts[0].address': must be a unicast address"), std::string::npos);
  EXPECT_NE(bad("10.213.0.1", "my-host").find("key 'testbed.hosts[0].address': must be an IPv4 or IPv6 address"), std::string::npos);
  EXPECT_NE(bad("name: l,", "name: w,").find("key 'testbed.hosts[2].name': duplicate host name 'w'"), std::string::npos);
  EXPECT_NE(bad("world_host: w", "world_host: x").find("key 'testbed.world_host': unknown host 'x'"), std::string::npos);
  EXPECT_NE(bad("[a, l]", "[a, q]").find("key 'testbed.agent_hosts': unknown host 'q'"), std::string::npos);
  EXPECT_NE(bad("world_host: w", "world_host: a").find("key 'testbed.world_host': a world on an ssh host needs testbed.reuse_processes: false"), std::string::npos);
  EXPECT_EQ(bad("world_host: w", "reuse_processes: false\n  world_host: a"), "");
  EXPECT_NE(bad(", address: 10.213.0.3", "").find("key 'testbed.hosts[2].address': is required"), std::string::npos);
  EXPECT_NE(error_of(d, kBase + "testbed:\n  world_host: w\n").find("key 'testbed.world_host': needs testbed.hosts"), std::string::npos);
}
