#pragma once
// `mrtb` hooks of the DDS testbed: registers the "dds" transport and adds `mrtb dds-ps`.
#include <CLI/CLI.hpp>

namespace mrtb::dds {
void add_dds_commands(CLI::App& app);
}  // namespace mrtb::dds
