// `mrtb oracle`: replay the stored reference trials and print the match count per condition.
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "mrtb/core/errors.hpp"
#include "mrtb/orchestrator/commands.hpp"
#include "mrtb/orchestrator/oracle.hpp"

namespace mrtb::cli {
namespace {

namespace fs = std::filesystem;

// A data file shipped with mrtb (REL is relative to the source tree, e.g. "data/reference/x.csv"):
// the installed copy beside the executable (PREFIX/bin/mrtb -> PREFIX/share/mrtb/REL) first, then the
// source tree the executable was built from. Empty when neither exists.
std::string shipped_file(const std::string& rel) {
  std::vector<fs::path> candidates;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) candidates.push_back(exe.parent_path().parent_path() / "share" / "mrtb" / rel);
#ifdef MRTB_SOURCE_DIR
  candidates.push_back(fs::path(MRTB_SOURCE_DIR) / rel);
#endif
  for (const auto& c : candidates)
    if (fs::is_regular_file(c, ec)) return c.string();
  return {};
}

std::string require_file(const std::string& given, const std::string& rel, const char* option) {
  if (!given.empty()) return given;
  std::string f = shipped_file(rel);
  if (f.empty())
    throw InputError(std::string(option) + ": the shipped " + rel +
                     " was found neither under PREFIX/share/mrtb nor in the source tree; name the file");
  return f;
}

}  // namespace

void add_oracle_command(CLI::App& app) {
  struct O {
    std::string reference, scenarios;
    std::vector<std::string> allocators{"acbba", "pi", "hipc"};
    std::vector<int> bundles{1, 2, 3, 5, 8, 12};
    std::vector<std::string> channels{"ideal", "bernoulli"};
    std::string trials = "0-299";
    std::string hipc = "study";
    int show = 3;
  };
  auto o = std::make_shared<O>();
  auto* sub =
      app.add_subcommand("oracle", "Compare in-process runs with the stored reference trials (model.md §15, 14)");
  sub->add_option("--reference", o->reference,
                  "Stored reference trials CSV (default: the shipped data/reference/reference_horizon_trials.csv)");
  sub->add_option("--scenarios", o->scenarios,
                  "Study scenario CSV (default: the shipped configs/scenarios/known_visit_10target_300.csv)");
  sub->add_option("--allocator", o->allocators, "Allocators (acbba pi hipc)")->capture_default_str();
  sub->add_option("--bundle", o->bundles, "Bundle lengths B")->capture_default_str();
  sub->add_option("--channel", o->channels, "Channels (ideal bernoulli)")->capture_default_str();
  sub->add_option("--trials", o->trials, "Trial range FIRST-LAST (inclusive)")->capture_default_str();
  sub->add_option("--hipc-stall", o->hipc, "HIPC stall recovery: study (per-trial provenance), mark_peers, reset_only")
      ->capture_default_str();
  sub->add_option("--show", o->show, "Mismatching trials to show per condition")->capture_default_str();
  sub->callback([o] {
    OracleOptions opt;
    opt.reference_csv = require_file(o->reference, "data/reference/reference_horizon_trials.csv", "--reference");
    opt.scenario_csv = require_file(o->scenarios, "configs/scenarios/known_visit_10target_300.csv", "--scenarios");
    opt.allocators = o->allocators;
    opt.bundles = o->bundles;
    opt.channels = o->channels;
    auto dash = o->trials.find('-');
    try {
      if (dash == std::string::npos)
        opt.first_trial = opt.last_trial = std::stoi(o->trials);
      else {
        opt.first_trial = std::stoi(o->trials.substr(0, dash));
        opt.last_trial = std::stoi(o->trials.substr(dash + 1));
      }
    } catch (...) {
      throw InputError("--trials: expected FIRST-LAST (got '" + o->trials + "')");
    }
    if (o->hipc == "study")
      opt.hipc_stall = HipcStallMode::Study;
    else if (o->hipc == "mark_peers")
      opt.hipc_stall = HipcStallMode::MarkPeers;
    else if (o->hipc == "reset_only")
      opt.hipc_stall = HipcStallMode::ResetOnly;
    else
      throw InputError("--hipc-stall: must be study, mark_peers or reset_only");
    auto res = run_oracle(opt);
    int total = 0, matched = 0;
    std::printf("%-6s %3s %-10s %9s\n", "alg", "B", "channel", "matched");
    for (auto& c : res) {
      std::printf("%-6s %3d %-10s %4d/%-4d%s\n", c.allocator.c_str(), c.bundle, c.channel.c_str(), c.matched,
                  c.compared, c.matched == c.compared ? "" : "  MISMATCH");
      int shown = 0;
      for (auto& m : c.mismatches) {
        if (shown++ >= o->show) break;
        std::printf("    trial %d:", m.trial_id);
        for (auto& d : m.diffs) std::printf(" [%s]", d.c_str());
        std::printf("\n");
      }
      if (int(c.mismatches.size()) > o->show) {
        std::printf("    mismatching trials:");
        for (auto& m : c.mismatches) std::printf(" %d", m.trial_id);
        std::printf("\n");
      }
      total += c.compared;
      matched += c.matched;
    }
    std::printf("total: %d/%d trials match\n", matched, total);
    if (matched != total) exit_status() = 1;
  });
}

}  // namespace mrtb::cli
