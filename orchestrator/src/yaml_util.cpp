#include "mrtb/orchestrator/yaml_util.hpp"

#include <filesystem>

namespace mrtb::yamlx {

YAML::Node load_file(const std::string& path) {
  if (!std::filesystem::exists(path)) throw InputError(path + ": file not found");
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::ParserException& e) {
    throw InputError(path + ":" + std::to_string(e.mark.line + 1) + ": YAML syntax error: " + e.msg);
  } catch (const YAML::Exception& e) {
    throw InputError(path + ": cannot read YAML: " + e.what());
  }
}

}  // namespace mrtb::yamlx
