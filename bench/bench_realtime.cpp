// mrtb-bench-realtime: figures of the real-time clock on this machine (printed, never asserted).
//   For 2, 4 and 8 robots (or those given: 16 and 32 too) and a ladder of scales: R trials of the study
//   mission (HIPC B=3, ideal channel; scenarios without a target on a start cell of the layout), one
//   fresh set of processes per trial. Per (robots, scale): how many trials held real time by the
//   real-time verdict (realtime_verdict: the criteria of docs/testbed.md "Real time: the verdict"), the
//   worst trial's timer lateness p99 (wall ms, and as a share of the shortest step interval at the
//   scale), DDS publish -> arrival latency p50 / p99 (ms), late samples, collisions, CPU per trial (user
//   + system of every process, wait4), wall per trial, and the worst miss. Per robot count: the fastest
//   scale of the ladder at which every trial held. A team larger than the 19-cell west edge gets a grid
//   of its own size (32 robots: 32x32), with the same targets.
//   --xml FRAGMENT: testbed.cyclonedds_xml of every run (children of <Domain>: a later value wins).
//   mrtb-bench-realtime [--runs R] [--robots 2,4,8] [--scales 0.5,0.2,0.1,0.05,0.02] [--xml FRAGMENT]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "mrtb/core/scenario.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/testbed/runner.hpp"

#include "support/trial_util.hpp"

using namespace mrtb;
using test::scenarios_for;
namespace fs = std::filesystem;

namespace {
std::vector<double> parse_list(const char* s) {
  std::vector<double> v;
  std::stringstream ss(s);
  std::string f;
  while (std::getline(ss, f, ',')) v.push_back(std::atof(f.c_str()));
  return v;
}
// The study's scenario file without the rows that put a target on one of the layout's start cells.
}  // namespace

int main(int argc, char** argv) {
  int runs = 3;
  std::vector<double> robots{2, 4, 8}, scales{0.5, 0.2, 0.1, 0.05, 0.02};
  std::string extra_xml;
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string k = argv[i];
    if (k == "--runs") runs = std::atoi(argv[i + 1]);
    if (k == "--robots") robots = parse_list(argv[i + 1]);
    if (k == "--scales") scales = parse_list(argv[i + 1]);
    if (k == "--xml") extra_xml = argv[i + 1];
  }
  const fs::path base = fs::temp_directory_path() / ("mrtb-bench-realtime-" + std::to_string(::getpid()));
  fs::create_directories(base);
  dds::DdsRunnerOptions o;
  // o.bin_dir left empty: MRTB_BIN_DIR from the environment, else this program's own folder (a copied build measures its own binaries)
  std::printf("real time: %d trials per line, HIPC B=3, ideal channel, one process set per trial; "
              "19x19 grid (larger teams: a grid of the team's size)\n",
              runs);
  std::printf("%6s %6s %5s %5s %12s %9s %10s %10s %6s %5s %9s %9s %s\n", "robots", "scale", "ok", "held",
              "late_ms_p99", "late_%int", "lat_p50ms", "lat_p99ms", "late", "coll", "cpu_ms", "wall_ms", "worst miss");
  for (double rd : robots) {
    const int n = int(rd);
    double fastest = -1, estimate = 0;
    for (double scale : scales) {
      const fs::path d = base / ("n" + std::to_string(n) + "-s" + std::to_string(scale));
      fs::create_directories(d);
      const std::string cfgp = (d / "cfg.yaml").string();
      const int grid = std::max(19, n);
      std::ofstream(cfgp) << "mission: {grid_size: " << grid << ", robots: " << n
                          << ", scenario_file: " << scenarios_for(d, n, grid)
                          << ", first_trial: 0, num_trials: " << runs << "}\n"
                          << "allocator: {name: hipc, bundle_length: 3}\nchannel: {model: ideal}\n"
                          << "testbed: {clock: realtime, realtime_scale: " << scale
                          << ", wall_clock_limit_s: 600, reuse_processes: false}\n";
      RunConfig cfg = load_run_config(cfgp);
      cfg.testbed.cyclonedds_xml = extra_xml;
      auto scs = load_selected_scenarios(cfg);
      dds::DdsRunner runner(o);
      int ok = 0, held = 0;
      double worst_ms = 0, worst_share = 0, lat50 = 0, lat99 = 0, cpu = 0, wall = 0, worst_ratio = -1;
      long late = 0, coll = 0;
      std::string worst_miss = "-";
      for (auto& sc : scs) {
        const auto t0 = std::chrono::steady_clock::now();
        TrialOutcome out = runner.run(cfg, make_trial_spec(cfg, sc), (d / ("t" + std::to_string(sc.trial_id))).string());
        wall += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        for (auto& p : runner.last_stats().procs) cpu += p.cpu_ms;
        if (out.status != TrialStatus::Completed || !out.realtime) {
          std::printf("  trial %d: %s %s\n", sc.trial_id, status_name(out.status), out.error.c_str());
          continue;
        }
        ++ok;
        const auto& f = *out.realtime;
        worst_ms = std::max(worst_ms, f.lateness_ms_p99);
        const double interval_ms = f.min_interval_s * f.scale * 1e3;
        if (interval_ms > 0) worst_share = std::max(worst_share, 100.0 * f.lateness_ms_p99 / interval_ms);
        lat50 = std::max(lat50, f.latency_ms_p50);
        lat99 = std::max(lat99, f.latency_ms_p99);
        late += f.late_samples;
        coll += out.collisions;
        const RealtimeVerdict v = realtime_verdict(f);
        held += v.held;
        if (!v.held && v.worst().ratio() > worst_ratio) {
          worst_ratio = v.worst().ratio();
          worst_miss = "trial " + std::to_string(sc.trial_id) + ": " + v.worst().text();
        }
        estimate = std::max(estimate, f.sustainable_scale());
      }
      const double k = double(scs.size());
      std::printf("%6d %6g %2d/%-2d %2d/%-2d %12.3f %9.0f %10.3f %10.3f %6ld %5ld %9.0f %9.0f %s\n", n, scale, ok,
                  int(scs.size()), held, int(scs.size()), worst_ms, worst_share, lat50, lat99, late, coll, cpu / k,
                  wall / k, worst_miss.c_str());
      std::fflush(stdout);
      if (held == int(scs.size()) && (fastest < 0 || scale < fastest)) fastest = scale;
    }
    if (fastest > 0)
      std::printf("  %d robots: fastest scale that held (every trial): %g\n", n, fastest);
    else
      std::printf("  %d robots: no scale of the ladder held (estimate from the timer lateness: %.3g)\n", n, estimate);
  }
  fs::remove_all(base);
  return 0;
}
