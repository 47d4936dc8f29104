#pragma once
// Subcommands of the `mrtb` tool. Each adds itself to the CLI11 app.
#include <CLI/CLI.hpp>

namespace mrtb::cli {
void add_run_command(CLI::App& app);
void add_scenarios_command(CLI::App& app);
void add_oracle_command(CLI::App& app);
void add_replay_command(CLI::App& app);  // mrtb replay (docs/observing.md)
void add_view_command(CLI::App& app);    // mrtb view
}  // namespace mrtb::cli

namespace mrtb::cli {
// Exit status a subcommand wants the process to end with (0 unless set).
int& exit_status();
}  // namespace mrtb::cli
