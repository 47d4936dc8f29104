#pragma once
// Host side of the allocator plugin interface (mrtb/plugin/allocator_plugin.h): finding and loading a
// plugin library (dlopen, symbol and version checks), letting it resolve its parameters, and the
// Allocator adapter the robot shell drives. No DDS; used by both runners through make_allocator.
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "mrtb/plugin/allocator_plugin.h"
#include "mrtb/robot/allocator.hpp"

namespace mrtb {

// A plugin that cannot be found, loaded, version-checked or configured: a one-line reason that names
// the file.
struct PluginError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

struct LoadedPlugin {
  std::string path;  // absolute
  const mrtb_allocator_plugin* api = nullptr;
  std::string name;     // the `algorithm` column
  std::string version;  // the plugin's own version string ("" when it declares none)
  std::string sha256;   // the content hash of the file as loaded (64 hex digits)
};

// Where `spec` (allocator.plugin as written) is: an absolute path as is; a relative path with a '/'
// against `base_dir`; a bare file name is looked for in `search_dirs` (absolute), then in the folders of
// $MRTB_PLUGIN_PATH (':'-separated), then in <folder of the running program>/../lib/mrtb/plugins, and a
// bare name without ".so" also as lib<name>.so. Throws PluginError listing the places searched.
std::string find_allocator_plugin(const std::string& spec, const std::string& base_dir,
                                  const std::vector<std::string>& search_dirs);

// dlopen()s the library once per process (cached, thread-safe, also across fork; never unloaded),
// hashes the file it maps (SHA-256, read through a descriptor; a file replaced while it is being loaded
// is refused), looks up MRTB_ALLOCATOR_ENTRY_SYMBOL and checks the ABI version and the descriptor.
// Throws PluginError.
const LoadedPlugin& load_allocator_plugin(const std::string& path);

// The plugin's validation of allocator.params: the effective set (defaults filled in). Throws
// PluginError with the plugin's reason.
std::map<std::string, std::string> resolve_plugin_params(const LoadedPlugin& p,
                                                         const std::map<std::string, std::string>& given);

// The tables' `algorithm` column of plugin `p` run with the effective `params`: the descriptor's name,
// except for the PYTHON plugin running a Python class (params python.module and python.class), which
// is named `module.Class`: two Python allocators, or a Python port and its C++ original, stay apart
// in one table and in the analysis (a built-in's and a plugin's names never contain a '.').
std::string plugin_algorithm_name(const LoadedPlugin& p, const std::map<std::string, std::string>& params);

// The adapter for one robot (make_allocator calls it for name == "plugin").
std::unique_ptr<Allocator> make_plugin_allocator(const AllocatorConfig& cfg);

// The seed of robot `rid`'s plugin stream in a trial with seed `trial_seed`: Random(1000 * seed + 100 + rid).
uint64_t plugin_stream_seed(uint64_t trial_seed, int rid);

}  // namespace mrtb
