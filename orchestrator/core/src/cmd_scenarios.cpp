// `mrtb scenarios generate|check`: the scenario generator (model.md §3) and validator (model.md §3).
#include <fstream>
#include <iostream>
#include <sstream>

#include "mrtb/core/errors.hpp"
#include "mrtb/core/output_target.hpp"
#include "mrtb/core/scenario.hpp"
#include "mrtb/orchestrator/commands.hpp"
#include "mrtb/orchestrator/config.hpp"
#include "mrtb/sim/tables.hpp"

namespace mrtb::cli {

void add_scenarios_command(CLI::App& app) {
  auto* sub = app.add_subcommand("scenarios", "Generate or check scenario files");
  sub->require_subcommand(1);
  struct Gen {
    int grid = 19, robots = 4, targets = 10, count = 300;
    uint64_t seed = 0;
    std::string out;
    bool comment = false, force = false;
  };
  auto g = std::make_shared<Gen>();
  auto* gen = sub->add_subcommand("generate", "Generate paired scenarios (reference generator, Python-compatible RNG)");
  gen->add_option("--grid", g->grid, "Grid side")->capture_default_str();
  gen->add_option("--robots", g->robots, "Robots (edge_even starts are excluded)")->capture_default_str();
  gen->add_option("--targets", g->targets, "Targets per scenario")->capture_default_str();
  gen->add_option("--count", g->count, "Number of scenarios")->capture_default_str();
  gen->add_option("--seed", g->seed, "Generator seed")->capture_default_str();
  gen->add_option("--out", g->out, "Output CSV (default: standard output)");
  gen->add_flag("--force", g->force, "Replace an existing --out file (a regular file only)");
  gen->add_flag("--comment", g->comment, "Write the '# grid_size=...' metadata line");
  gen->callback([g, gen] {
    const OutputTarget out = file_target("--out", "scenario file", g->out, g->force);
    const bool to_file = gen->count("--out") > 0;
    if (to_file) check_writable(out);
    if (g->grid < 2 || g->grid > kMaxGridSide)
      throw InputError("--grid: must be in [2, " + std::to_string(kMaxGridSide) + "] (got " + std::to_string(g->grid) +
                       ")");
    if (g->robots < 1 || g->robots > g->grid || g->robots > kMaxRobots)
      throw InputError("--robots: must be in [1, min(grid side, " + std::to_string(kMaxRobots) + ")]");
    if (g->targets < 1 || g->targets > kMaxScenarioTargets)
      throw InputError("--targets: must be in [1, " + std::to_string(kMaxScenarioTargets) + "]");
    if (g->targets > g->grid * g->grid - g->robots) throw InputError("--targets: more targets than free cells");
    if (g->count < 1 || g->count > kMaxScenarioRows)
      throw InputError("--count: must be in [1, " + std::to_string(kMaxScenarioRows) + "]");
    auto sc = generate_scenarios(g->grid, g->count, g->targets, g->robots, g->seed);
    std::ostringstream ss;
    std::string comment;
    if (g->comment)
      comment = "grid_size=" + std::to_string(g->grid) + ", num_targets=" + std::to_string(g->targets) +
                ", num_robots=" + std::to_string(g->robots) + ", layout=edge_even, seed=" + std::to_string(g->seed);
    write_scenarios_csv(ss, sc, comment);
    if (!to_file)
      std::cout << ss.str();
    else {
      write_output_file(out, ss.str());
      std::cerr << "wrote " << sc.size() << " scenarios to " << g->out << "\n";
    }
  });
  struct Chk {
    std::string file;
    int grid = 19, robots = 4;
  };
  auto c = std::make_shared<Chk>();
  auto* chk = sub->add_subcommand("check", "Validate a scenario file");
  chk->add_option("file", c->file, "Scenario CSV")->required();
  chk->add_option("--grid", c->grid, "Grid side")->capture_default_str();
  chk->add_option("--robots", c->robots, "Robots")->capture_default_str();
  chk->callback([c] {
    if (c->grid < 2 || c->grid > kMaxGridSide)
      throw InputError("--grid: must be in [2, " + std::to_string(kMaxGridSide) + "] (got " + std::to_string(c->grid) +
                       ")");
    if (c->robots < 1 || c->robots > c->grid || c->robots > kMaxRobots)
      throw InputError("--robots: must be in [1, min(grid side, " + std::to_string(kMaxRobots) + ")]");
    auto sc = load_scenarios(c->file, c->grid, edge_even_starts(c->grid, c->robots));
    std::cout << c->file << ": " << sc.size() << " valid scenarios\n";
  });
}

}  // namespace mrtb::cli
