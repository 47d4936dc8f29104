// Benchmark of `mrtb analyze` on a synthetic full study: 12,600 runs
// (t10: 300 scenarios x 3 allocators x 6 B x 2 channels; t5 and t20: 25 scenarios x 36 conditions),
// with the default settings (20,000 resamples, 50 x 10-fold cross-fitting, figures).
// Usage: mrtb-bench-analysis [--keep DIR] [--no-figures]
#include "mrtb/analysis/analysis.hpp"

#include <spdlog/spdlog.h>

#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>

namespace fs = std::filesystem;
using namespace mrtb::analysis;

namespace {

// Study means (reference model, section 14.1): J_sum and J_max per allocator, B, channel.
struct Means {
  double jsum_ideal, jsum_loss, jmax_ideal, jmax_loss, gs_ideal, gs_loss;
};
const std::map<std::string, std::vector<Means>> kMeans = {{"ACBBA",
                                                           {{81.06, 96.75, 23.49, 25.98, 0.064, 0.037},
                                                            {72.69, 94.04, 23.88, 26.48, 0.126, 0.065},
                                                            {70.71, 99.09, 24.63, 29.38, 0.158, 0.089},
                                                            {68.70, 103.47, 27.59, 31.39, 0.232, 0.098},
                                                            {67.80, 106.15, 30.19, 32.40, 0.273, 0.101},
                                                            {66.41, 108.33, 32.26, 33.07, 0.314, 0.095}}},
                                                          {"PI",
                                                           {{80.13, 102.99, 23.55, 27.15, 0.071, 0.030},
                                                            {72.04, 102.70, 25.74, 29.51, 0.171, 0.076},
                                                            {66.73, 106.80, 27.50, 33.48, 0.264, 0.115},
                                                            {63.03, 104.61, 33.35, 35.76, 0.414, 0.159},
                                                            {63.01, 106.82, 36.79, 38.90, 0.467, 0.189},
                                                            {61.29, 108.81, 45.39, 40.72, 0.579, 0.204}}},
                                                          {"HIPC",
                                                           {{75.20, 84.93, 22.78, 24.33, 0.088, 0.066},
                                                            {65.71, 75.34, 24.14, 24.79, 0.194, 0.146},
                                                            {59.57, 67.52, 26.41, 26.62, 0.318, 0.253},
                                                            {54.37, 63.98, 32.12, 31.47, 0.497, 0.392},
                                                            {52.95, 62.58, 36.36, 35.07, 0.560, 0.451},
                                                            {52.49, 62.16, 38.12, 36.90, 0.583, 0.477}}}};
const int kB[] = {1, 2, 3, 5, 8, 12};

std::size_t synthesise(const fs::path& csv) {
  std::ofstream o(csv);
  o << "scenario_set,algorithm,bundle_length,channel,comm_model,comm_level,trial_id,total_team_steps,"
       "max_robot_steps,messages_sent_by_topic,workload_gini_targets_found,workload_gini_steps,status\n";
  std::mt19937_64 g(7);
  std::normal_distribution<double> z(0.0, 1.0);
  std::size_t rows = 0;
  const std::pair<const char*, int> sets[] = {{"t10", 300}, {"t5", 25}, {"t20", 25}};
  for (const auto& [set, n] : sets) {
    const double scale = std::strcmp(set, "t10") == 0 ? 1.0 : (std::strcmp(set, "t5") == 0 ? 0.55 : 1.8);
    std::vector<double> u(static_cast<std::size_t>(n));
    for (auto& x : u) x = z(g);  // scenario difficulty, shared by all conditions (paired design)
    for (const char* a : {"ACBBA", "PI", "HIPC"})
      for (int bi = 0; bi < 6; ++bi)
        for (int loss = 0; loss < 2; ++loss)
          for (int id = 0; id < n; ++id) {
            const Means& m = kMeans.at(a)[static_cast<std::size_t>(bi)];
            const double js = (loss ? m.jsum_loss : m.jsum_ideal) * scale;
            const double jm = (loss ? m.jmax_loss : m.jmax_ideal) * scale;
            const double gs = loss ? m.gs_loss : m.gs_ideal;
            const double ui = u[static_cast<std::size_t>(id)];
            const long long jsum = std::max(4LL, std::llround(js * (1.0 + 0.12 * ui) + 7.0 * z(g)));
            const long long jmax = std::max(1LL, std::min(jsum, std::llround(jm * (1.0 + 0.10 * ui) + 3.0 * z(g))));
            const double gt = std::clamp(0.25 + 0.1 * z(g), 0.0, 0.75);
            const double gst = std::clamp(gs + 0.06 * z(g), 0.0, 0.75);
            o << set << ',' << a << ',' << kB[bi] << ',' << (loss ? "bernoulli_0.25" : "ideal") << ','
              << (loss ? "bernoulli" : "ideal") << ',' << (loss ? "0.25" : "1.0") << ',' << id << ',' << jsum << ','
              << jmax << ",alloc:12;pos:40," << gt << ',' << gst << ",ok\n";
            ++rows;
          }
  }
  return rows;
}

double secs(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

int main(int argc, char** argv) {
  std::string keep;
  bool figures = true;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--keep") == 0 && i + 1 < argc)
      keep = argv[++i];
    else if (std::strcmp(argv[i], "--no-figures") == 0)
      figures = false;
    else {
      std::fprintf(stderr, "usage: %s [--keep DIR] [--no-figures]\n", argv[0]);
      return 2;
    }
  }
  const fs::path dir =
      keep.empty() ? fs::temp_directory_path() / ("mrtb_bench_analysis_" + std::to_string(getpid())) : fs::path(keep);
  fs::create_directories(dir);
  const std::size_t rows = synthesise(dir / "system_performance.csv");

  Options opt;
  opt.results_dir = dir;
  opt.quiet = true;
  opt.figures = figures;
  const auto t0 = std::chrono::steady_clock::now();
  const Dataset d = load_dataset(opt);
  const auto t1 = std::chrono::steady_clock::now();
  Results r = analyze(d, opt);
  const auto t2 = std::chrono::steady_clock::now();
  const fs::path out = write_outputs(d, r, opt);
  const auto t3 = std::chrono::steady_clock::now();

  std::printf("mrtb-bench-analysis: %zu runs (%zu scenario sets), %d resamples, %d x %d-fold cross-fitting\n", rows,
              d.sets.size(), opt.resamples, opt.reps, opt.folds);
  std::printf("  read + validate   %8.3f s\n", secs(t0, t1));
  std::printf("  statistics        %8.3f s\n", secs(t1, t2));
  std::printf("  outputs%s %8.3f s\n", figures ? " + figures" : "          ", secs(t2, t3));
  std::printf("  total analysis    %8.3f s   (goal: < 60 s)\n", secs(t0, t3));
  std::printf("  warnings: %zu; output: %s\n", r.warnings.size(), out.string().c_str());
  if (keep.empty()) fs::remove_all(dir);
  return secs(t0, t3) < 60.0 ? 0 : 1;
}
