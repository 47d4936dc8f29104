// mrtb: the testbed's command-line tool.
#include <CLI/CLI.hpp>

#include <iostream>

#include "mrtb/analysis/cli.hpp"
#include "mrtb/campaign/cli.hpp"
#include "mrtb/core/errors.hpp"
#include "mrtb/core/fatal_signal.hpp"
#include "mrtb/orchestrator/commands.hpp"
#include "mrtb/orchestrator/runner.hpp"
#include "mrtb/testbed/cli.hpp"

int main(int argc, char** argv) {
  mrtb::install_fatal_signal_report("mrtb");
  CLI::App app{"mrtb: a DDS multi-robot task-allocation testbed (version " + mrtb::mrtb_version() + ", " +
               mrtb::mrtb_git_commit() + ")"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "mrtb " + mrtb::mrtb_version() + " (" + mrtb::mrtb_git_commit() + ")");  // as mrtb-world / mrtb-agent
  mrtb::cli::add_run_command(app);
  mrtb::cli::add_scenarios_command(app);
  mrtb::cli::add_oracle_command(app);
  mrtb::cli::add_replay_command(app);
  mrtb::cli::add_view_command(app);
  mrtb::analysis::add_analyze_command(app);
  mrtb::dds::add_dds_commands(app);
  mrtb::campaign::add_campaign_commands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int rc = app.exit(e);  // prints help or the parse error
    return rc == 0 ? 0 : 2;
  } catch (const mrtb::InputError& e) {
    std::cerr << "mrtb: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "mrtb: error: " << e.what() << "\n";
    return 1;
  }
  return mrtb::cli::exit_status();
}
