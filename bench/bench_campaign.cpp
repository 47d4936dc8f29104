// Campaign throughput (runs per second), in-process and over DDS (when the build has the DDS transport),
// on a stated slice of the primary design: the first S ten-target scenarios x ACBBA, PI, HIPC x
// B in {1, 2, 3, 5, 8, 12} x {ideal, Bernoulli 0.25}. Wall clock from start to the combined tables and
// manifest written (journal with group commit included).
//
//   mrtb-bench-campaign [--scenarios S] [--dds-scenarios S] [--jobs K] [--no-dds] [--dds-compare]
// (DDS runs with testbed.reuse_processes: true; --dds-compare also measures one process set per run)
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>

#include "mrtb/campaign/campaign.hpp"
#include "mrtb/campaign/execute.hpp"
#include "mrtb/orchestrator/runner.hpp"
#include "mrtb/robot/allocator.hpp"
#include "mrtb/testbed/runner.hpp"
#include "scratch_dir.hpp"

namespace fs = std::filesystem;
using namespace mrtb;
using namespace mrtb::campaign;

static std::string yaml_for(int scenarios, const std::string& bls, const char* reuse = "true") {
  std::string allocs;
  for (auto& a : allocator_names())
    if (a != "nearest") allocs += (allocs.empty() ? "" : ", ") + a;
  if (allocs.empty()) allocs = "nearest";
  std::ostringstream y;
  y << "campaign: bench\nbase:\n  mission: {grid_size: 19, robots: 4}\n  shell: {blocked_goal_rule: legacy}\n"
    << "  testbed: {reuse_processes: " << reuse << "}\n"
    << "  caps: {max_events: 20000, max_stagnant_events: 2000}\n  seed: {base: 0, mode: per_trial}\n"
    << "factors:\n  scenario_sets:\n    - {name: t10, file: " << MRTB_SOURCE_DIR
    << "/configs/scenarios/known_visit_10target_300.csv, num_trials: " << scenarios << "}\n"
    << "  allocators: [" << allocs << "]\n  bundle_lengths: " << bls << "\n"
    << "  channels:\n    - {name: ideal, model: ideal}\n    - {name: bernoulli_0.25, model: bernoulli, p: 0.25}\n";
  return y.str();
}

// CPU seconds of this process and of its children that have ended (an in-process campaign's runs
// execute in its worker processes, reaped when the campaign ends).
static double cpu_s() {
  double s = 0;
  for (int who : {RUSAGE_SELF, RUSAGE_CHILDREN}) {
    struct rusage ru;
    ::getrusage(who, &ru);
    s += double(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) + 1e-6 * double(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
  }
  return s;
}

static double measure(const Campaign& c, const std::string& transport, int jobs, Result& r) {
  std::string dir = mrtb::bench::make_scratch_dir("mrtb-bench-campaign");
  Options o;
  o.out_dir = dir + "/out";
  o.transport = transport;
  o.jobs = jobs;
  o.progress = ProgressMode::None;
  auto t0 = std::chrono::steady_clock::now();
  r = run_campaign(c, o);
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::error_code ec;
  fs::remove_all(dir, ec);
  return s;
}

int main(int argc, char** argv) {
  int scenarios = 50, dds_scenarios = 5, jobs = int(std::max(1u, std::thread::hardware_concurrency()));
  bool dds = true, dds_compare = false;  // --dds-compare: also DDS without process reuse
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--scenarios" && i + 1 < argc)
      scenarios = std::atoi(argv[++i]);
    else if (a == "--dds-scenarios" && i + 1 < argc)
      dds_scenarios = std::atoi(argv[++i]);
    else if (a == "--jobs" && i + 1 < argc)
      jobs = std::atoi(argv[++i]);
    else if (a == "--no-dds")
      dds = false;
    else if (a == "--dds-compare")
      dds_compare = true;
    else {
      std::cerr
          << "usage: mrtb-bench-campaign [--scenarios S] [--dds-scenarios S] [--jobs K] [--no-dds] [--dds-compare]\n";
      return 2;
    }
  }
  std::cout << "campaign throughput on " << std::thread::hardware_concurrency() << " cores, jobs = " << jobs << "\n";
  {
    Campaign c = parse_campaign(YAML::Load(yaml_for(scenarios, "[1, 2, 3, 5, 8, 12]")), "bench.yaml", ".");
    // Raw trial rate (no campaign machinery), single thread, for reference.
    InprocRunner ir;
    auto t0 = std::chrono::steady_clock::now();
    const double c0 = cpu_s();
    size_t n = c.size();
    for (size_t i = 0; i < n; ++i) {
      TrialSpec s = run_spec(c, c.runs[i]);
      (void)ir.run(run_config(c, c.runs[i]), s, "");
    }
    double raw = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double raw_cpu = cpu_s() - c0;
    Result r;
    const double c1 = cpu_s();
    double s = measure(c, "inproc", jobs, r);
    const double camp_cpu = cpu_s() - c1;
    std::printf(
        "inproc: slice t10[0:%d] x %zu allocators x 6 B x 2 channels = %zu runs in %.2f s: %.0f runs/s "
        "(%zu ok, %zu failed; bare trial %.3f ms single-threaded)\n",
        scenarios, c.allocators.size(), c.size(), s, double(c.size()) / s, r.ok, r.failed, 1e3 * raw / double(n));
    std::printf(
        "inproc: CPU per run %.3f ms in the campaign vs %.3f ms per bare trial (campaign overhead %.3f ms/run); "
        "CPU-bound ceiling on %d cores: %.0f runs/s\n",
        1e3 * camp_cpu / double(c.size()), 1e3 * raw_cpu / double(n),
        1e3 * (camp_cpu / double(c.size()) - raw_cpu / double(n)), jobs, double(jobs) * double(c.size()) / camp_cpu);
  }
  if (dds) {
    mrtb::dds::register_dds_runner();
    for (const char* reuse : {"true", "false"}) {
      if (std::string(reuse) == "false" && !dds_compare) continue;
      Campaign c = parse_campaign(YAML::Load(yaml_for(dds_scenarios, "[1, 3, 12]", reuse)), "bench.yaml", ".");
      Result r;
      double s = measure(c, "dds", jobs, r);
      std::printf(
          "dds:    slice t10[0:%d] x %zu allocators x B {1,3,12} x 2 channels = %zu runs in %.2f s: %.1f runs/s "
          "(%zu ok, %zu failed; reuse_processes: %s)\n",
          dds_scenarios, c.allocators.size(), c.size(), s, double(c.size()) / s, r.ok, r.failed, reuse);
    }
  }
  return 0;
}
