#pragma once
// The `channel:` section of a config: a loss model chosen by `model:` plus delay and protection.
#include <yaml-cpp/yaml.h>

#include "mrtb/description/yaml_util.hpp"
#include "mrtb/netem/channel.hpp"

namespace mrtb {

netem::ChannelConfig parse_channel(const yamlx::Ctx& ctx, const YAML::Node& n, const std::string& path,
                                   int robot_count);
void emit_channel(YAML::Emitter& out, const netem::ChannelConfig& c);
// Short label used in campaign factor columns and run ids: "ideal", "bernoulli_0.25", ...
std::string channel_label(const netem::ChannelConfig& c);

}  // namespace mrtb
