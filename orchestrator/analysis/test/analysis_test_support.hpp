#pragma once
// Internal to the analysis tests: designed result tables, fast options and small file helpers.
#include "mrtb/analysis/analysis.hpp"

#include <unistd.h>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace analysis_test {

namespace fs = std::filesystem;
using namespace mrtb::analysis;

inline const std::vector<int> kB = {1, 2, 3, 5, 8, 12};
inline const std::vector<std::string> kAlgs = {"ACBBA", "PI", "HIPC"};

struct Value {
  long long jsum, jmax;
};
using ValueFn = std::function<Value(const std::string& set, const std::string& alg, int b, bool loss, int id)>;
using SkipFn = std::function<bool(const std::string& set, const std::string& alg, int b, bool loss, int id)>;

// A system_performance table: extra unknown columns (one quoted, with ',' and ';'), a status column.
inline std::string make_csv(const std::vector<std::pair<std::string, int>>& sets, const ValueFn& f, const SkipFn& skip = {},
                     const std::vector<int>& bs = kB, const std::vector<std::string>& algs = kAlgs) {
  std::ostringstream o;
  o << "scenario_set,algorithm,bundle_length,channel,comm_level,trial_id,total_team_steps,max_robot_steps,"
       "messages_sent_by_topic,workload_gini_targets_found,workload_gini_steps,status\n";
  for (const auto& [set, n] : sets)
    for (const auto& a : algs)
      for (int b : bs)
        for (bool loss : {false, true})
          for (int id = 0; id < n; ++id) {
            if (skip && skip(set, a, b, loss, id)) continue;
            const Value v = f(set, a, b, loss, id);
            o << set << ',' << a << ',' << b << ',' << (loss ? "bernoulli_0.25" : "ideal") << ','
              << (loss ? "0.25" : "1.0") << ',' << id << ',' << v.jsum << ',' << v.jmax << ','
              << "\"alloc:3;pos:7, quoted\"" << ',' << 0.01 * ((id + b) % 7) << ',' << 0.02 * ((id * 3 + b) % 5)
              << ",ok\n";
          }
  return o.str();
}

inline Options fast_options() {
  Options o;
  o.resamples = 400;
  o.reps = 5;
  o.folds = 10;
  o.quiet = true;
  o.figures = false;
  return o;
}

inline Dataset parse(const std::string& csv, const Options& opt) {
  std::istringstream in(csv);
  return parse_dataset(in, "system_performance.csv", opt);
}

inline std::string error_of(const std::string& csv, const Options& opt = fast_options()) {
  try {
    parse(csv, opt);
  } catch (const AnalysisInputError& e) {
    return e.what();
  }
  return "<no error>";
}

// Ideal J_sum decreasing in B (reference 12); under loss the lowest mean is at B = 2.
inline const double kIdealMean[] = {100, 90, 85, 80, 75, 70};
inline const double kLossMean[] = {120, 100, 105, 110, 115, 130};
inline Value designed(const std::string&, const std::string&, int b, bool loss, int id) {
  const std::size_t bi = static_cast<std::size_t>(std::find(kB.begin(), kB.end(), b) - kB.begin());
  // Multiplicative scenario effect (5 + noise), mean 5 over each block of 5 ids: every ratio of two
  // conditions' means is the same on any subset of scenarios (exact held-out values in cross-fitting).
  const long long scen = 5 + id % 5 - 2;
  const long long base = static_cast<long long>(loss ? kLossMean[bi] : kIdealMean[bi]);
  return {base * scen, (base / 4) * scen};
}

inline const ReferenceRow& ref(const Results& r, const std::string& set, const std::string& a, int o, int c) {
  for (const auto& x : r.references)
    if (x.set == set && x.allocator == a && x.objective == o && x.channel == c) return x;
  throw std::runtime_error("no reference row");
}

struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() /
           ("mrtb_analysis_test_" + std::to_string(getpid()) + "_" + std::to_string(counter()++));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  static int& counter() {
    static int c = 0;
    return c;
  }
};

inline std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

}  // namespace analysis_test
