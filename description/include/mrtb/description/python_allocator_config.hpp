#pragma once
// allocator.name: python (docs/python.md): the PYTHON allocator plugin (libmrtb_python.so) with the
// config's allocator.module, allocator.class and allocator.path handed to it as the reserved params
// python.module, python.class and python.path. The config then reads as a plugin config (name: plugin),
// which is also how config_used.yaml records it. A campaign's base.allocator gives module/class/path
// without a name (its `plugin` level runs the class).
#include <yaml-cpp/yaml.h>

#include <map>
#include <string>

#include "mrtb/description/yaml_util.hpp"
#include "mrtb/robot/allocator.hpp"

namespace mrtb {

inline constexpr const char* kPythonAllocatorName = "python";
// The PYTHON plugin's bare name, looked up on the plugin search path.
inline constexpr const char* kPythonPluginName = "mrtb_python";

// Turns the python allocator section `n` (at key path `path`, "allocator" in a run config) into the plugin spec and the params it is resolved with;
// sets a.name python to plugin. Fails through ctx on a missing module or class or a reserved param key.
void python_allocator_params(const yamlx::Ctx& ctx, const YAML::Node& n, const std::string& base_dir,
                             const std::string& path, std::string& plugin_spec, std::map<std::string, std::string>& given, AllocatorConfig& a);
// The config key a PYTHON plugin's refusal names: allocator.module (import), allocator.class, or
// allocator.params (the class's own resolve_params); under `path` for another section.
std::string python_param_key(const std::string& reason, const std::string& path = "allocator");

}  // namespace mrtb
