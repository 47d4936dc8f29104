// Prints in-process trial throughput: per allocator at B = 1, 3, 12 over the 300 study scenarios
// (one thread), the cost of the event log (docs/observing.md), and the whole 10,800-trial primary design
// on every core.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include <filesystem>

#include "mrtb/core/scenario.hpp"
#include "mrtb/sim/event_log.hpp"
#include "mrtb/sim/trial.hpp"

using namespace mrtb;
using Clock = std::chrono::steady_clock;

static TrialSpec spec_of(const Scenario& sc, const std::string& alg, int B, bool lossy) {
  TrialSpec s;
  s.starts = edge_even_starts(19, 4);
  s.scenario = sc;
  s.seed = uint64_t(sc.trial_id);
  s.allocator.name = alg;
  s.allocator.bundle_length = B;
  if (lossy) s.channel.loss = netem::BernoulliLoss{0.25};
  return s;
}

int main(int argc, char** argv) {
  std::string file =
      argc > 1 ? argv[1] : std::string(MRTB_SOURCE_DIR) + "/configs/scenarios/known_visit_10target_300.csv";
  auto scenarios = load_scenarios(file, 19, edge_even_starts(19, 4));
  std::printf("in-process trials per second over %zu scenarios (one thread, ideal + bernoulli 0.25)\n",
              scenarios.size());
  std::printf("%-8s %4s %12s %12s %10s\n", "alloc", "B", "trials/s", "ms/trial", "events/s");
  for (std::string alg : {"nearest", "acbba", "pi", "hipc"}) {
    for (int B : {1, 3, 12}) {
      if (alg == "nearest" && B != 1) continue;
      long events = 0;
      auto t0 = Clock::now();
      int n = 0;
      for (bool lossy : {false, true})
        for (auto& sc : scenarios) {
          auto out = run_trial_inproc(spec_of(sc, alg, B, lossy));
          events += out.events;
          ++n;
        }
      double s = std::chrono::duration<double>(Clock::now() - t0).count();
      std::printf("%-8s %4d %12.0f %12.3f %10.0f\n", alg.c_str(), B, n / s, 1000 * s / n, events / s);
    }
  }
  // The event log's cost: the same trials with and without recording (written to a scratch file).
  {
    const std::string path =
        (std::filesystem::temp_directory_path() / ("mrtb-bench-events-" + std::to_string(::getpid()) + ".csv")).string();
    std::printf("\nevent log cost (acbba B=3, %zu scenarios x {ideal, bernoulli 0.25}, one thread)\n", scenarios.size());
    double secs[2] = {0, 0};
    long bytes = 0, n = 0, events = 0;
    for (int rep = 0; rep < 2; ++rep)
      for (int logged = 0; logged < 2; ++logged) {
        auto t0 = Clock::now();
        for (bool lossy : {false, true})
          for (auto& sc : scenarios) {
            TrialSpec spec = spec_of(sc, "acbba", 3, lossy);
            if (logged) {
              EventLogWriter w(path, event_log_header(spec));
              auto out = run_trial_inproc(spec, &w);
              if (rep) {
                bytes += w.bytes();
                events += out.events;
                ++n;
              }
            } else {
              run_trial_inproc(spec);
            }
          }
        if (rep) secs[logged] = std::chrono::duration<double>(Clock::now() - t0).count();  // rep 0 warms up
      }
    std::filesystem::remove(path);
    std::printf("  without log %.3f ms/trial, with log %.3f ms/trial (+%.0f %%); %.0f bytes/trial, %.1f bytes/event\n",
                1000 * secs[0] / double(n), 1000 * secs[1] / double(n), 100 * (secs[1] / secs[0] - 1),
                double(bytes) / double(n), double(bytes) / double(events));
  }
  // The whole primary design: 3 allocators x 6 B x 2 channels x 300 scenarios.
  struct Job {
    std::string alg;
    int B;
    bool lossy;
    size_t sc;
  };
  std::vector<Job> jobs;
  for (std::string alg : {"acbba", "pi", "hipc"})
    for (int B : {1, 2, 3, 5, 8, 12})
      for (bool lossy : {false, true})
        for (size_t i = 0; i < scenarios.size(); ++i) jobs.push_back({alg, B, lossy, i});
  unsigned threads = std::max(1u, std::thread::hardware_concurrency());
  std::atomic<size_t> next{0};
  std::atomic<long> failed{0};
  auto t0 = Clock::now();
  std::vector<std::thread> pool;
  for (unsigned t = 0; t < threads; ++t)
    pool.emplace_back([&] {
      for (size_t j; (j = next.fetch_add(1)) < jobs.size();) {
        auto& jb = jobs[j];
        auto out = run_trial_inproc(spec_of(scenarios[jb.sc], jb.alg, jb.B, jb.lossy));
        if (out.status != TrialStatus::Completed) failed++;
      }
    });
  for (auto& th : pool) th.join();
  double s = std::chrono::duration<double>(Clock::now() - t0).count();
  std::printf("primary design: %zu trials on %u threads in %.2f s (%.0f trials/s), %ld not completed\n", jobs.size(),
              threads, s, jobs.size() / s, failed.load());
  return 0;
}
