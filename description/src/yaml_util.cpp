#include "mrtb/description/yaml_util.hpp"

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

namespace mrtb::yamlx {

namespace {

// yaml-cpp keeps both pairs of a mapping that repeats a key, and lookups see only the first: a repeated
// key is refused, naming the file, its line and the key's path.
void check_duplicate_keys(const YAML::Node& n, const std::string& file, const std::string& path) {
  if (n.IsMap()) {
    std::map<std::string, int> seen;  // key -> line (1-based)
    for (auto it = n.begin(); it != n.end(); ++it) {
      const std::string k = it->first.IsScalar() ? it->first.Scalar() : std::string("<complex key>");
      const std::string kp = Ctx::join(path, k);
      const int line = it->first.Mark().line + 1;
      auto [pos, fresh] = seen.emplace(k, line);
      if (!fresh)
        throw InputError(file + ":" + std::to_string(line) + ": key '" + kp + "' appears twice (first on line " +
                         std::to_string(pos->second) + "); remove one of them");
      check_duplicate_keys(it->second, file, kp);
    }
  } else if (n.IsSequence()) {
    for (size_t i = 0; i < n.size(); ++i) check_duplicate_keys(n[i], file, path + "[" + std::to_string(i) + "]");
  }
}

}  // namespace

YAML::Node load_text(const std::string& text, const std::string& file) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw InputError(file + ":" + std::to_string(e.mark.line + 1) + ": YAML syntax error: " + e.msg);
  } catch (const YAML::Exception& e) {
    throw InputError(file + ": cannot read YAML: " + e.what());
  }
  check_duplicate_keys(root, file, "");
  return root;
}

std::string read_file(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError(path + ": file not found");
  if (std::filesystem::is_directory(path, ec)) throw InputError(path + ": is a folder, not a YAML file");
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  if (!in) throw InputError(path + ": cannot read YAML: cannot read the file");
  return text.str();
}

YAML::Node load_file(const std::string& path) { return load_text(read_file(path), path); }

}  // namespace mrtb::yamlx
