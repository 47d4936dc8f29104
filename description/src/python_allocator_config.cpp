#include "mrtb/description/python_allocator_config.hpp"

#include <filesystem>

namespace mrtb {

namespace fs = std::filesystem;

void python_allocator_params(const yamlx::Ctx& ctx, const YAML::Node& n, const std::string& base_dir,
                             const std::string& p, std::string& plugin_spec, std::map<std::string, std::string>& given,
                             AllocatorConfig& a) {
  if (!plugin_spec.empty())
    ctx.fail(p + ".plugin", "not with " + p + ".module (a Python allocator runs the PYTHON plugin)");
  for (auto& [k, v] : given)
    if (k.rfind("python.", 0) == 0) ctx.fail(p + ".params." + k, "the python. prefix is reserved");
  given["python.module"] = ctx.require<std::string>(n, p, "module");
  given["python.class"] = ctx.require<std::string>(n, p, "class");
  fs::path d(ctx.get<std::string>(n, p, "path", "."));
  given["python.path"] = fs::absolute(d.is_absolute() ? d : fs::path(base_dir) / d).lexically_normal().string();
  if (given["python.path"].size() > 1 && given["python.path"].back() == '/') given["python.path"].pop_back();
  if (!fs::is_directory(given["python.path"])) ctx.fail(p + ".path", given["python.path"] + ": no such folder");
  plugin_spec = kPythonPluginName;
  if (a.name == kPythonAllocatorName) a.name = kPluginAllocatorName;
}

std::string python_param_key(const std::string& reason, const std::string& p) {
  if (reason.find("rejected its params: python.module") != std::string::npos) return p + ".module";
  if (reason.find("rejected its params: python.class") != std::string::npos) return p + ".class";
  return p + ".params";
}

}  // namespace mrtb
