#include "mrtb/testbed/cli.hpp"

#include <iostream>

#include "mrtb/testbed/runner.hpp"

namespace mrtb::dds {

void add_dds_commands(CLI::App& app) {
  register_dds_runner();
  auto run_id = std::make_shared<std::string>();
  auto* ps = app.add_subcommand("dds-ps", "List live DDS testbed processes (mrtb-world / mrtb-agent)");
  ps->add_option("--run-id", *run_id, "Only the processes of this run (16 hex digits)");
  ps->callback([run_id] {
    for (auto& l : find_testbed_processes(*run_id)) std::cout << l << "\n";
  });
}

}  // namespace mrtb::dds
