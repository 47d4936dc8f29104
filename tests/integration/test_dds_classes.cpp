// dds::World and dds::Agent as library classes, in one process: N agents on threads and the world on
// the test's thread, over Cyclone DDS on loopback (a domain id of the testbed's lock files), give the
// in-process runner's outcome; either alone times out at the ready barrier with its own error.
#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "mrtb/agent/agent.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/testbed/domain_lease.hpp"
#include "mrtb/world/outcome_io.hpp"
#include "mrtb/world/world.hpp"

#include "support/test_util.hpp"

using namespace mrtb;
namespace fs = std::filesystem;

namespace {

std::string tmpdir(const std::string& name) { return test::scratch_dir("mrtb-dds-classes", name); }

// One DDS domain for the whole test process (Cyclone reads CYCLONEDDS_URI when it creates a domain):
// a free id of the runner's domain leases (ids 215-231) and the testbed's loopback config.
struct TestDomain {
  dds::DomainLease lease;
  int id = -1;
  TestDomain() {
    lease.acquire(132, 60.0);
    id = lease.domain;
    const std::string dir = tmpdir("domain");
    std::ofstream(dir + "/cyclonedds.xml") << dds::cyclone_xml(id, "mrtb-classes-" + std::to_string(::getpid()), 16);
    ::setenv("CYCLONEDDS_URI", ("file://" + dir + "/cyclonedds.xml").c_str(), 1);
  }
};
TestDomain& domain() {
  static TestDomain d;
  return d;
}

std::shared_ptr<spdlog::logger> quiet_log(const std::string& name) {
  return std::make_shared<spdlog::logger>(name, std::make_shared<spdlog::sinks::null_sink_mt>());
}

TrialSpec spec_of(const std::string& dir, const std::string& alloc, const std::string& channel, int trial) {
  std::string path = dir + "/cfg.yaml";
  std::ofstream(path) << "mission:\n  grid_size: 19\n  robots: 4\n  scenario_file: " << MRTB_SOURCE_DIR
                      << "/configs/scenarios/known_visit_10target_300.csv\n  num_trials: 5\n"
                      << "allocator: {name: " << alloc << ", bundle_length: 3}\nchannel: " << channel << "\n";
  RunConfig cfg = load_run_config(path);
  return make_trial_spec(cfg, load_selected_scenarios(cfg)[size_t(trial)]);
}

}  // namespace

TEST(DdsWorldAgent, OneProcessTrialEqualsTheInprocessRunner) {
  const int dom = domain().id;
  ASSERT_GE(dom, 0) << "no free DDS domain id";
  const std::string d = tmpdir("trial");
  const TrialSpec spec = spec_of(d, "hipc", "{model: bernoulli, p: 0.25}", 1);
  const uint64_t session_id = 0x5eed0000u + uint64_t(::getpid()), run_id = session_id + 1;
  // The trial's BEGIN names folder `d`; each agent's loader gives the spec (and checks the folder).
  std::vector<std::unique_ptr<dds::Agent>> agents;
  for (int r = 0; r < spec.robots; ++r) {
    auto load = [&spec, d](const std::string& dir) {
      if (dir != d) throw std::runtime_error("BEGIN names " + dir + ", not " + d);
      return dds::Agent::TrialSetup{spec, -1, -1};
    };
    agents.push_back(std::make_unique<dds::Agent>(spec.robots, r, session_id, dom, quiet_log("agent"), 10.0, 60.0, load,
                                                  dds::agent_process_name(r)));
  }
  std::vector<std::string> agent_errors(size_t(spec.robots));
  std::vector<std::thread> threads;
  for (int r = 0; r < spec.robots; ++r)
    threads.emplace_back([&, r] {
      try {
        agents[size_t(r)]->wait_matched(30.0);
        agents[size_t(r)]->run();
      } catch (const std::exception& e) {
        agent_errors[size_t(r)] = e.what();
      }
    });
  TrialOutcome got;
  {
    dds::World w(spec.robots, session_id, dom, quiet_log("world"), 60.0);
    w.ready(30.0);
    w.begin_trial(spec, run_id);
    w.begin_agents(d);  // BEGIN -> BEGUN
    w.run();
    got = w.finish();  // STOP, counters
    w.quit_agents();   // QUIT, BYE, FIN
  }
  for (auto& t : threads) t.join();
  for (int r = 0; r < spec.robots; ++r) EXPECT_EQ(agent_errors[size_t(r)], "") << "agent " << r;
  EXPECT_EQ(got.status, TrialStatus::Completed) << got.error;
  std::string why;
  EXPECT_TRUE(dds::outcomes_equal(run_trial_inproc(spec), got, &why)) << why;
}

TEST(DdsWorldAgent, WorldAloneFailsAtTheReadyBarrier) {
  const int dom = domain().id;
  ASSERT_GE(dom, 0);
  dds::World w(2, 0xabc0000u + uint64_t(::getpid()), dom, quiet_log("world"), 5.0);
  try {
    w.ready(0.3);
    FAIL() << "ready barrier passed without agents";
  } catch (const dds::WorldFailure& e) {
    EXPECT_NE(std::string(e.what()).find("ready barrier: agents not matched"), std::string::npos) << e.what();
  }
}

TEST(DdsWorldAgent, AgentAloneFailsAtTheReadyBarrier) {
  const int dom = domain().id;
  ASSERT_GE(dom, 0);
  const std::string d = tmpdir("alone");
  const TrialSpec spec = spec_of(d, "nearest", "{model: ideal}", 0);
  dds::Agent a(
      spec.robots, 1, 0xdef0000u + uint64_t(::getpid()), dom, quiet_log("agent"), 1.0, 1.0,
      [&spec](const std::string&) { return dds::Agent::TrialSetup{spec, -1, -1}; }, "agent_01");
  a.begin_trial({spec, -1, -1}, 0xdef0000u + uint64_t(::getpid()));
  try {
    a.wait_matched(0.3);
    FAIL() << "ready barrier passed without the world";
  } catch (const dds::AgentFatal& e) {
    EXPECT_NE(std::string(e.what()).find("ready barrier: peers not matched"), std::string::npos) << e.what();
  }
}
