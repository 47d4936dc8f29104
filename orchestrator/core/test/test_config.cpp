// The run config: strict loading, its errors (file, line, key, reason) and the resolved dump.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "mrtb/core/errors.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/orchestrator/run_folder.hpp"

#include "config_test_util.hpp"
#include "support/test_util.hpp"

using namespace mrtb;
using namespace mrtb::config_test;
namespace fs = std::filesystem;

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

// A value's error names the line it is on, whichever check refuses it: a type (robots), a bound of a
// field list (bundle_length), a hand-written range (channel.p), an unknown key, a list element.
TEST(Config, ValueErrorsNameTheLineOfTheValue) {
  TempDir d;
  auto with = [](const std::string& from, const std::string& to) {
    std::string t = kBase;
    t.replace(t.find(from), from.size(), to);
    return t;
  };
  EXPECT_NE(error_of(d, with("robots: 4", "robots: x")).find("c.yaml:3: key 'mission.robots': must be an integer"),
            std::string::npos);
  EXPECT_NE(error_of(d, with("bundle_length: 3", "bundle_length: 0"))
                .find("c.yaml:8: key 'allocator.bundle_length': must be >= 1 (got 0)"),
            std::string::npos)
      << error_of(d, with("bundle_length: 3", "bundle_length: 0"));
  EXPECT_NE(error_of(d, with("p: 0.25", "p: 1.5")).find("c.yaml:11: key 'channel.p': must be in [0, 1] (got 1.5)"),
            std::string::npos)
      << error_of(d, with("p: 0.25", "p: 1.5"));
  EXPECT_NE(error_of(d, kBase + "caps:\n  max_events: 10\n  max_event: 3\n").find("c.yaml:14: key 'caps.max_event'"),
            std::string::npos);
  const std::string q = error_of(d, kBase + "timing:\n  quarantine_schedule_s: [1.0,\n    -2]\n");
  EXPECT_NE(q.find("c.yaml:14: key 'timing.quarantine_schedule_s': must be >= 0 (got -2)"), std::string::npos) << q;
}

TEST(Config, UnknownKeyNamesFileAndKey) {
  TempDir d;
  auto e = error_of(d, kBase + "allocator_typo: 1\n");
  EXPECT_NE(e.find("c.yaml:12: key 'allocator_typo': unknown key"), std::string::npos) << e;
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
  EXPECT_NE(
      error_of(d, kBase + "timing:\n  turn_quarter_s: fast\n").find("key 'timing.turn_quarter_s': must be a number"),
      std::string::npos);
}

TEST(Config, MissingScenarioFileIsRejected) {
  TempDir d;
  std::string y = kBase;
  y.replace(y.find("s.csv"), 5, "nope.csv");
  auto e = error_of(d, y);
  // Names the config file, the key and the file as written.
  EXPECT_NE(e.find("c.yaml: key 'mission.scenario_file' ('nope.csv'): cannot open "), std::string::npos) << e;
  EXPECT_NE(e.find("nope.csv: No such file or directory"), std::string::npos) << e;
}

TEST(Config, YamlSyntaxErrorNamesTheFileAndLine) {
  TempDir d;
  auto e = error_of(d, "mission: [unclosed\n");
  EXPECT_NE(e.find("c.yaml:"), std::string::npos) << e;
}

// Inputs that must be refused. Each case is a change to the base config and the
// message it must give (file and key named).
TEST(Config, BadInputsTable) {
  struct Case {
    const char* name;
    std::string from, to;  // replace `from` in kBase with `to` ("" from = append `to`)
    std::string error;
  };
  const std::vector<Case> cases = {
      {"duplicate key", "robots: 4\n", "robots: 4\n  robots: 3\n",
       "c.yaml:4: key 'mission.robots' appears twice (first on line 3)"},
      {"duplicate top-level key", "", "allocator:\n  name: pi\n", "key 'allocator' appears twice (first on line 6)"},
      {"duplicate nested key", "p: 0.25\n", "p: 0.25\n  p: 0.5\n", "key 'channel.p' appears twice"},
      {"grid too large", "grid_size: 19", "grid_size: 100000", "key 'mission.grid_size': must be <= 1000 (got 100000)"},
      {"grid just too large", "grid_size: 19", "grid_size: 1001",
       "key 'mission.grid_size': must be <= 1000 (got 1001)"},
      {"grid at G*G overflow", "grid_size: 19", "grid_size: 46341", "key 'mission.grid_size': must be <= 1000"},
      {"bundle too long", "bundle_length: 3", "bundle_length: 2000000000",
       "key 'allocator.bundle_length': must be <= 1000 (got 2000000000)"},
      {"event cap too large", "", "caps:\n  max_events: 5000000000\n", "key 'caps.max_events': must be <= 1000000000"},
      {"stagnation cap too large", "", "caps:\n  max_stagnant_events: 2000000000\n",
       "key 'caps.max_stagnant_events': must be <= 1000000000"},
      {"num_trials too large", "num_trials: 2", "num_trials: 2000000000",
       "key 'mission.num_trials': must be <= 1000000"},
      {"wall clock limit too large", "", "testbed:\n  wall_clock_limit_s: 1e300\n",
       "key 'testbed.wall_clock_limit_s': must be <= 604800 (got 1e+300)"},
      {"robots too many", "  grid_size: 19\n  robots: 4\n", "  grid_size: 200\n  robots: 150\n",
       "key 'mission.robots': at most 99 robots"},
      {"not an integer", "grid_size: 19", "grid_size: abc", "key 'mission.grid_size': must be an integer (got 'abc')"},
      {"trials past the last row", "num_trials: 2", "first_trial: 298\n  num_trials: 5",
       "key 'mission.num_trials': 5 trials from row 298 go past the last row of"},
  };
  for (auto& c : cases) {
    TempDir d;
    std::string y = kBase;
    if (c.from.empty())
      y += c.to;
    else {
      ASSERT_NE(y.find(c.from), std::string::npos) << c.name;
      y.replace(y.find(c.from), c.from.size(), c.to);
    }
    auto e = error_of(d, y);
    EXPECT_NE(e.find(c.error), std::string::npos) << c.name << ": got '" << e << "'";
  }
}

TEST(Config, ScenarioRowDefectsNameTheConfigKeyAndRow) {
  TempDir d;
  d.write("dup.csv", "trial_id,target1_x,target1_y\n0,3,3\n0,4,4\n");
  std::string y = kBase;
  y.replace(y.find("s.csv"), 5, "dup.csv");
  auto e = error_of(d, y);
  EXPECT_NE(e.find("c.yaml: key 'mission.scenario_file' ('dup.csv'): "), std::string::npos) << e;
  EXPECT_NE(e.find("dup.csv:3: trial_id 0 is a duplicate"), std::string::npos) << e;
}

// testbed.cyclonedds_xml: a fragment of <Domain> children, checked for well-formedness at load time.
TEST(Config, CycloneXmlFragmentIsCheckedAndDumped) {
  TempDir d;
  auto c = load_run_config(d.write(
      "c.yaml",
      kBase + "testbed:\n  cyclonedds_xml: '<Internal><Test><XmitLossiness>100</XmitLossiness></Test></Internal>'\n"));
  EXPECT_EQ(c.testbed.cyclonedds_xml, "<Internal><Test><XmitLossiness>100</XmitLossiness></Test></Internal>");
  auto c2 = load_run_config(d.write("again.yaml", dump_run_config(c)));
  EXPECT_EQ(c2.testbed.cyclonedds_xml, c.testbed.cyclonedds_xml);
  EXPECT_EQ(dump_run_config(c2), dump_run_config(c));
  // comments, attributes, self-closing elements, entities are fine
  EXPECT_EQ(error_of(d, kBase + "testbed:\n  cyclonedds_xml: |\n    <!-- x -->\n    <Internal><HeartbeatInterval "
                                "min=\"1ms\">2ms</HeartbeatInterval></Internal>\n    "
                                "<General><Interfaces><NetworkInterface name='lo' /></Interfaces></General>\n"),
            "");
  struct Bad {
    std::string xml, why;
  };
  for (const Bad& b : std::vector<Bad>{
           {"<Internal><NackDelay>1ms</Internal>", "</Internal> closes <NackDelay>"},
           {"<Internal>", "<Internal> is not closed"},
           {"</Internal>", "</Internal> closes nothing"},
           {"<Internal><HeartbeatInterval min=1ms>2ms</HeartbeatInterval></Internal>",
            "attribute 'min' of <HeartbeatInterval> is not quoted"},
           {"<Internal>a & b</Internal>", "bad '&'"},
           {"hello", "text outside any element"},
           {"<?xml version=\"1.0\"?><Internal/>", "no declarations here"},
           {"<Domain id=\"1\"><Internal/></Domain>", "give the children of <Domain>"},
           {"<1bad/>", "bad element name '1bad'"},
       }) {
    const auto e = error_of(d, kBase + "testbed:\n  cyclonedds_xml: '" + b.xml + "'\n");
    EXPECT_NE(e.find("c.yaml:13: key 'testbed.cyclonedds_xml': " + b.why), std::string::npos) << b.xml << " -> " << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << "one line: " << e;
  }
}

TEST(Config, HostsPlaceTheProcessesAndAreCheckedStrictly) {
  TempDir d;
  const std::string hosts =
      "testbed:\n  hosts:\n"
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
  EXPECT_NE(bad("netns mrtb-w", "telnet x")
                .find("key 'testbed.hosts[0].launcher': must be 'local', 'ssh HOST' or 'netns NAME'"),
            std::string::npos);
  EXPECT_NE(bad("netns mrtb-w", "netns a;rm").find("key 'testbed.hosts[0].launcher': 'netns' needs one namespace name"),
            std::string::npos);
  EXPECT_NE(bad("ssh robot@lab-a", "ssh -oProxyCommand=x").find("key 'testbed.hosts[1].launcher'"), std::string::npos);
  EXPECT_NE(bad("10.213.0.1", "127.0.0.1").find("key 'testbed.hosts[0].address': a loopback address"),
            std::string::npos);
  EXPECT_NE(bad("10.213.0.1", "239.1.2.3").find("key 'testbed.hosts[0].address': must be a unicast address"),
            std::string::npos);
  EXPECT_NE(bad("10.213.0.1", "my-host").find("key 'testbed.hosts[0].address': must be an IPv4 or IPv6 address"),
            std::string::npos);
  EXPECT_NE(bad("name: l,", "name: w,").find("key 'testbed.hosts[2].name': duplicate host name 'w'"),
            std::string::npos);
  EXPECT_NE(bad("world_host: w", "world_host: x").find("key 'testbed.world_host': unknown host 'x'"),
            std::string::npos);
  EXPECT_NE(bad("[a, l]", "[a, q]").find("key 'testbed.agent_hosts': unknown host 'q'"), std::string::npos);
  // A world on an ssh host takes its control channel through the ssh session, with or without reuse.
  EXPECT_EQ(bad("world_host: w", "world_host: a"), "");
  EXPECT_EQ(bad("world_host: w", "reuse_processes: false\n  world_host: a"), "");
  EXPECT_NE(bad(", address: 10.213.0.3", "").find("key 'testbed.hosts[2].address': is required"), std::string::npos);
  EXPECT_NE(error_of(d, kBase + "testbed:\n  world_host: w\n").find("key 'testbed.world_host': needs testbed.hosts"),
            std::string::npos);
}

// testbed.realtime_policy: record by default, each of record / fail / retry loads and is dumped, anything
// else is a one-line error naming the file, the key and the values allowed.
TEST(Config, MissedTrialPolicyIsTypedWithRecordAsDefault) {
  TempDir d;
  EXPECT_EQ(load_run_config(d.write("c.yaml", kBase)).testbed.realtime_policy, RealtimePolicy::Record);
  const std::map<std::string, RealtimePolicy> ok{
      {"record", RealtimePolicy::Record}, {"fail", RealtimePolicy::Fail}, {"retry", RealtimePolicy::Retry}};
  for (auto& [name, p] : ok) {
    const RunConfig c = load_run_config(d.write("c.yaml", kBase + "testbed:\n  realtime_policy: " + name + "\n"));
    EXPECT_EQ(c.testbed.realtime_policy, p) << name;
    const std::string dumped = dump_run_config(c);
    EXPECT_NE(dumped.find("realtime_policy: " + name), std::string::npos) << dumped;
    EXPECT_EQ(load_run_config(d.write("again.yaml", dumped)).testbed.realtime_policy, p) << name;
  }
  for (const std::string bad : {"sometimes", "Fail", "\"\"", "3", "[fail]", "{x: 1}"}) {
    const std::string e = error_of(d, kBase + "testbed:\n  realtime_policy: " + bad + "\n");
    EXPECT_NE(e.find("c.yaml:13: key 'testbed.realtime_policy': "), std::string::npos) << bad << ": " << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  }
  const std::string e = error_of(d, kBase + "testbed:\n  realtime_policy: sometimes\n");
  EXPECT_NE(e.find("must be record, fail or retry (got 'sometimes')"), std::string::npos) << e;
}

// docs/configuration.md's key table names every key the loader accepts and no key it refuses: each
// section's keys come from the field lists the loader reads (a row `S.*` or `S` documents the keys
// its other columns name in backquotes).
TEST(Config, TheKeyTableInTheDocsMatchesTheFieldLists) {
  const auto keys = run_config_section_keys();
  std::ifstream f(std::string(MRTB_SOURCE_DIR) + "/docs/configuration.md");
  ASSERT_TRUE(f) << "docs/configuration.md";
  struct Row {
    std::vector<std::string> key_col, rest;  // the backquoted words of the first column, of the others
  };
  std::vector<Row> rows;
  auto quoted = [](const std::string& s) {
    std::vector<std::string> out;
    for (size_t a = s.find('`'); a != std::string::npos; a = s.find('`', a)) {
      size_t b = s.find('`', a + 1);
      if (b == std::string::npos) break;
      out.push_back(s.substr(a + 1, b - a - 1));
      a = b + 1;
    }
    return out;
  };
  for (std::string line; std::getline(f, line);) {
    if (line.rfind("| `", 0) != 0) continue;
    const size_t bar = line.find('|', 1);
    rows.push_back({quoted(line.substr(0, bar)), quoted(line.substr(bar))});
  }
  ASSERT_GT(rows.size(), 30u);
  auto documented = [&](const std::string& section, const std::string& key) {
    for (auto& r : rows)
      for (auto& k : r.key_col) {
        if (k == section + "." + key) return true;
        if (k == section + ".*" || k == section)
          for (auto& w : r.rest)
            if (w == key || w.rfind(key + " ", 0) == 0 || w.find("{" + key) != std::string::npos ||
                w.find(", " + key) != std::string::npos)
              return true;
      }
    return false;
  };
  for (auto& [section, ks] : keys)
    for (auto& k : ks) EXPECT_TRUE(documented(section, k)) << section << "." << k << " is not in the key table";
  for (auto& r : rows)
    for (auto& k : r.key_col) {
      const size_t dot = k.find('.');
      if (dot == std::string::npos || k.substr(dot + 1) == "*") continue;
      auto s = keys.find(k.substr(0, dot));
      if (s == keys.end()) continue;  // channel.*: docs/netem.md, per model
      EXPECT_TRUE(s->second.count(k.substr(dot + 1))) << k << " is in the key table but the loader refuses it";
    }
  // The check itself: a key the loader has is found, one it lacks is not.
  EXPECT_TRUE(documented("mission", "robots"));
  EXPECT_FALSE(documented("mission", "no_such_key"));
}
