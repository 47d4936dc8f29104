// Peak memory of `mrtb run --transport inproc` against the number of trials: the run's tables go to
// disk as each trial finishes, so the peak resident set should not grow with the trial count. Runs the
// tool as a user would (a child process, its peak RSS from wait4), each count on a scenario file of
// that many rows that it generates (so the figures include holding the scenarios).
//
//   mrtb-bench-run-memory [--trials 1000,10000,50000] [--mrtb PATH] [--reference PATH]
// --reference: also run that build of mrtb (e.g. an older one) at every count, print its peak RSS and
// whether its five tables are byte-identical to this one's.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "support/test_util.hpp"
#include "scratch_dir.hpp"

namespace fs = std::filesystem;

namespace {

struct Child {
  int status = -1;
  long max_rss_kb = 0;
  double seconds = 0;
};

// Runs args (stdout and stderr to `log`) and waits for it; its peak resident set from wait4.
Child run(const std::vector<std::string>& args, const std::string& log) {
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = mrtb::test::spawn_logged(args, log);
  Child c;
  struct rusage ru {};
  int st = 0;
  if (pid > 0 && ::wait4(pid, &st, 0, &ru) == pid) {
    c.status = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    c.max_rss_kb = ru.ru_maxrss;
  }
  c.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return c;
}

std::string read(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

bool same_tables(const fs::path& a, const fs::path& b) {
  for (const char* t : {"trial_summary.csv", "system_performance.csv", "robot_performance.csv",
                        "target_performance.csv", "link_performance.csv"})
    if (!fs::exists(a / t) || read(a / t) != read(b / t)) return false;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> counts = {1000, 10000, 50000};
  std::string mrtb = std::string(MRTB_BIN_DIR) + "/mrtb", reference;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--trials") {
      counts.clear();
      std::stringstream ss(v);
      for (std::string x; std::getline(ss, x, ',');) counts.push_back(std::stoi(x));
    } else if (k == "--mrtb") {
      mrtb = v;
    } else if (k == "--reference") {
      reference = v;
    } else {
      std::cerr << "usage: mrtb-bench-run-memory [--trials N,N,...] [--mrtb PATH] [--reference PATH]\n";
      return 2;
    }
  }
  const fs::path dir = mrtb::bench::make_scratch_dir("mrtb-bench-run-memory");
  const std::string log = (dir / "log.txt").string();
  std::printf("mrtb run --transport inproc (HIPC B=3, Bernoulli 0.25, 19x19, 4 robots, 10 targets, no event log)\n");
  std::printf("%8s %12s %10s", "trials", "peak RSS MB", "seconds");
  if (!reference.empty()) std::printf(" %14s %10s %s", "reference MB", "seconds", "tables");
  std::printf("\n");
  std::vector<std::pair<int, long>> peaks;
  int rc = 0;
  for (int n : counts) {
    // The scenarios (the study's grid, robots and ten targets) and a config without event logs.
    if (run({mrtb, "scenarios", "generate", "--count", std::to_string(n), "--seed", "1", "--out",
             (dir / "s.csv").string(), "--force"},
            log)
            .status != 0) {
      std::cerr << "scenarios generate failed: " << read(log);
      rc = 1;
      break;
    }
    std::ofstream(dir / "c.yaml") << "mission: {grid_size: 19, robots: 4, scenario_file: s.csv}\n"
                                     "allocator: {name: hipc, bundle_length: 3}\n"
                                     "channel: {model: bernoulli, p: 0.25}\n"
                                     "output: {event_log: false}\n";
    auto one = [&](const std::string& bin, const std::string& out) {
      return run(
          {bin, "run", (dir / "c.yaml").string(), "--transport", "inproc", "--quiet", "--out", (dir / out).string()},
          log);
    };
    const Child c = one(mrtb, "out");
    if (c.status != 0) {
      std::cerr << "mrtb run failed (" << c.status << "): " << read(log);
      rc = 1;
      break;
    }
    std::printf("%8d %12.1f %10.2f", n, double(c.max_rss_kb) / 1024.0, c.seconds);
    peaks.emplace_back(n, c.max_rss_kb);
    if (!reference.empty()) {
      const Child r = one(reference, "ref");
      std::printf(" %14.1f %10.2f %s", double(r.max_rss_kb) / 1024.0, r.seconds,
                  r.status != 0                           ? "reference failed"
                  : same_tables(dir / "out", dir / "ref") ? "identical"
                                                          : "DIFFER");
      if (r.status == 0 && !same_tables(dir / "out", dir / "ref")) rc = 1;
      fs::remove_all(dir / "ref");
    }
    std::printf("\n");
    std::fflush(stdout);
    fs::remove_all(dir / "out");
  }
  if (peaks.size() >= 2 && peaks.back().first != peaks.front().first)
    std::printf("growth: %lld bytes per trial between %d and %d trials\n",
                std::llround(double(peaks.back().second - peaks.front().second) * 1024.0 /
                             double(peaks.back().first - peaks.front().first)),
                peaks.front().first, peaks.back().first);
  fs::remove_all(dir);
  return rc;
}
