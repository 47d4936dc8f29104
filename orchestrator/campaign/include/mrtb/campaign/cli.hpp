#pragma once
// `mrtb campaign CAMPAIGN.yaml` and `mrtb merge SHARD_DIR... --out DIR`.
#include <CLI/CLI.hpp>

namespace mrtb::campaign {
void add_campaign_commands(CLI::App& app);
}  // namespace mrtb::campaign
