#pragma once
// Strict YAML reading: every error names the file, the key path and the reason.
#include <yaml-cpp/yaml.h>

#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "mrtb/core/errors.hpp"

namespace mrtb::yamlx {

class Ctx {
 public:
  explicit Ctx(std::string file) : file_(std::move(file)) {}
  const std::string& file() const { return file_; }

  [[noreturn]] void fail(const std::string& key, const std::string& why) const {
    throw InputError(file_ + ": key '" + key + "': " + why);
  }
  static std::string join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }
  // The node must be a map whose keys are all in `allowed`.
  void only_keys(const YAML::Node& n, const std::string& path, const std::set<std::string>& allowed) const {
    if (!n) return;
    if (!n.IsMap()) fail(path.empty() ? "<top>" : path, "must be a mapping");
    for (auto it = n.begin(); it != n.end(); ++it) {
      std::string k = it->first.as<std::string>();
      if (!allowed.count(k)) {
        std::string known;
        for (auto& a : allowed) known += (known.empty() ? "" : ", ") + a;
        fail(join(path, k), "unknown key (allowed here: " + known + ")");
      }
    }
  }
  template <class T>
  T get(const YAML::Node& n, const std::string& path, const std::string& key, const T& def) const {
    if (!n || !n[key]) return def;
    return as<T>(n[key], join(path, key));
  }
  template <class T>
  std::optional<T> get_opt(const YAML::Node& n, const std::string& path, const std::string& key) const {
    if (!n || !n[key] || n[key].IsNull()) return std::nullopt;
    return as<T>(n[key], join(path, key));
  }
  template <class T>
  T require(const YAML::Node& n, const std::string& path, const std::string& key) const {
    if (!n || !n[key]) fail(join(path, key), "is required");
    return as<T>(n[key], join(path, key));
  }
  template <class T>
  T as(const YAML::Node& v, const std::string& key) const {
    if (!v.IsScalar()) fail(key, std::string("must be ") + type_name<T>());
    try {
      return v.as<T>();
    } catch (const YAML::Exception&) {
      fail(key, std::string("must be ") + type_name<T>() + " (got '" + v.Scalar() + "')");
    }
  }
  // The type with its article ("an integer").
  template <class T>
  static const char* type_name() {
    if constexpr (std::is_same_v<T, bool>)
      return "a boolean";
    else if constexpr (std::is_integral_v<T>)
      return "an integer";
    else if constexpr (std::is_floating_point_v<T>)
      return "a number";
    else
      return "a string";
  }
  // Numeric range checks.
  void check_range(double v, double lo, double hi, const std::string& key) const {
    if (!(v >= lo && v <= hi)) fail(key, "must be in [" + num(lo) + ", " + num(hi) + "] (got " + num(v) + ")");
  }
  void check_min(double v, double lo, const std::string& key) const {
    if (!(v >= lo)) fail(key, "must be >= " + num(lo) + " (got " + num(v) + ")");
  }
  static std::string num(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
  }

 private:
  std::string file_;
};

// Loads a YAML file; a syntax error or a missing file becomes an InputError naming the file.
YAML::Node load_file(const std::string& path);

}  // namespace mrtb::yamlx
