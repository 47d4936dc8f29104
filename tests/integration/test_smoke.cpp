// CI smoke test (ctest label smoke): `mrtb run configs/smoke-2robots.yaml`, two robots as real processes
// over Cyclone DDS; the run completes, its four tables equal the in-process runner's byte for byte, and
// no testbed process is left afterwards.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "mrtb/testbed/runner.hpp"

namespace fs = std::filesystem;

namespace {
std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}
int run(const std::string& cmd) {
  int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}
}  // namespace

TEST(Smoke, TwoRobotsOverDdsMatchInproc) {
  const fs::path base = fs::temp_directory_path() / ("mrtb-smoke-" + std::to_string(::getpid()));
  fs::remove_all(base);
  fs::create_directories(base);
  const std::string mrtb = std::string(MRTB_BIN_DIR) + "/mrtb";
  const std::string cfg = std::string(MRTB_SOURCE_DIR) + "/configs/smoke-2robots.yaml";
  const fs::path dds = base / "smoke_dds", inproc = base / "smoke_inproc";
  ASSERT_EQ(
      run(mrtb + " run " + cfg + " --quiet --out " + dds.string() + " > " + (base / "dds.txt").string() + " 2>&1"), 0)
      << slurp(base / "dds.txt");
  ASSERT_EQ(run(mrtb + " run " + cfg + " --quiet --transport inproc --out " + inproc.string() + " > " +
                (base / "inproc.txt").string() + " 2>&1"),
            0)
      << slurp(base / "inproc.txt");
  EXPECT_NE(slurp(base / "dds.txt").find("[dds]"), std::string::npos) << "the default transport is dds";
  EXPECT_NE(slurp(base / "dds.txt").find("0 failed"), std::string::npos);
  for (auto t : {"trial_summary.csv", "system_performance.csv", "robot_performance.csv", "target_performance.csv",
                 "link_performance.csv"}) {
    const std::string a = slurp(dds / t), b = slurp(inproc / t);
    EXPECT_FALSE(a.empty()) << t;
    EXPECT_EQ(a, b) << t;
  }
  EXPECT_NE(slurp(dds / "trial_summary.csv").find(",ok,"), std::string::npos);
  // per-process logs and exit statuses of every trial
  for (auto& e : fs::directory_iterator(dds / "trials")) {
    for (auto f : {"world.log", "agent_00.log", "agent_01.log", "processes.yaml"})
      EXPECT_TRUE(fs::exists(e.path() / f)) << e.path() << "/" << f;
    EXPECT_EQ(slurp(e.path() / "processes.yaml").find("signal:"), std::string::npos)
        << "every process exited by itself";
  }
  // no testbed process of this run left (their arguments name the run folder)
  for (auto& p : mrtb::dds::find_testbed_processes())
    EXPECT_EQ(p.find(base.string()), std::string::npos) << "left behind: " << p;
  fs::remove_all(base);
}
