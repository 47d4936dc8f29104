#pragma once
// Strict YAML reading: every error names the file, the line (when the value came from the file), the
// key path and the reason.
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
  // `root`: the document the key paths start from; an error's line is that of the value at its key path.
  explicit Ctx(std::string file, YAML::Node root = {}) : file_(std::move(file)), root_(std::move(root)) {}
  const std::string& file() const { return file_; }
  void set_root(const YAML::Node& root) { root_ = root; }

  [[noreturn]] void fail(const std::string& key, const std::string& why) const { fail(node_at(key), key, why); }
  // The same, at the line of node `at` ("c.yaml:7: key 'mission.robots': ..."); a node that did not come
  // from the file (a value the program set) has no line.
  [[noreturn]] void fail(const YAML::Node& at, const std::string& key, const std::string& why) const {
    throw InputError(where(at) + ": key '" + key + "': " + why);
  }
  static bool has_line(const YAML::Node& at) { return at.IsDefined() && !at.Mark().is_null(); }
  std::string where(const YAML::Node& at) const {
    return has_line(at) ? file_ + ":" + std::to_string(at.Mark().line + 1) : file_;
  }
  // The node at key path `key` ("testbed.hosts[0].address", "mission.robots ('x.csv')") under the root,
  // or an undefined node when there is none.
  YAML::Node node_at(const std::string& key) const {
    if (!root_.IsDefined()) return {};
    // Node::reset rebinds (operator= would assign into the document); only existing entries are read.
    YAML::Node n;
    n.reset(root_);
    std::string k = key.substr(0, key.find(' '));
    for (size_t a = 0; a <= k.size();) {
      size_t b = k.find('.', a);
      if (b == std::string::npos) b = k.size();
      std::string part = k.substr(a, b - a);
      std::vector<long> idx;
      for (size_t br; (br = part.rfind('[')) != std::string::npos && part.back() == ']';) {
        try {
          idx.insert(idx.begin(), std::stol(part.substr(br + 1, part.size() - br - 2)));
        } catch (...) {
          return {};
        }
        part.resize(br);
      }
      if (!part.empty()) {
        if (!n.IsMap()) return {};
        bool found = false;
        for (auto it = n.begin(); it != n.end() && !found; ++it)
          if (it->first.IsScalar() && it->first.Scalar() == part) {
            n.reset(it->second);
            found = true;
          }
        if (!found) return {};
      }
      for (long i : idx) {
        if (!n.IsSequence() || i < 0 || size_t(i) >= n.size()) return {};
        const YAML::Node& seq = n;
        YAML::Node e = seq[size_t(i)];
        n.reset(e);
      }
      a = b + 1;
    }
    return n;
  }
  static std::string join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }
  // The node must be a map whose keys are all in `allowed`.
  void only_keys(const YAML::Node& n, const std::string& path, const std::set<std::string>& allowed) const {
    if (!n) return;
    if (!n.IsMap()) fail(n, path.empty() ? "<top>" : path, "must be a mapping");
    for (auto it = n.begin(); it != n.end(); ++it) {
      std::string k = it->first.as<std::string>();
      if (!allowed.count(k)) {
        std::string known;
        for (auto& a : allowed) known += (known.empty() ? "" : ", ") + a;
        fail(it->first, join(path, k), "unknown key (allowed here: " + known + ")");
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
    if (!n || !n[key]) fail(n, join(path, key), "is required");
    return as<T>(n[key], join(path, key));
  }
  template <class T>
  T as(const YAML::Node& v, const std::string& key) const {
    if (!v.IsScalar()) fail(v, key, std::string("must be ") + type_name<T>());
    try {
      return v.as<T>();
    } catch (const YAML::Exception&) {
      fail(v, key, std::string("must be ") + type_name<T>() + " (got '" + v.Scalar() + "')");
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
  // Numeric range checks; `at`, the value's node, gives the line.
  void check_range(double v, double lo, double hi, const std::string& key, const YAML::Node& at = {}) const {
    if (!(v >= lo && v <= hi))
      fail(has_line(at) ? at : node_at(key), key, "must be in [" + num(lo) + ", " + num(hi) + "] (got " + num(v) + ")");
  }
  void check_min(double v, double lo, const std::string& key, const YAML::Node& at = {}) const {
    if (!(v >= lo)) fail(has_line(at) ? at : node_at(key), key, "must be >= " + num(lo) + " (got " + num(v) + ")");
  }
  static std::string num(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
  }

 private:
  std::string file_;
  YAML::Node root_;
};

// Loads a YAML file; a syntax error or a missing file becomes an InputError naming the file.
YAML::Node load_file(const std::string& path);
// The file's text (a missing or unreadable file is an InputError naming it), and YAML text read as
// load_file reads a file's, errors naming `file`.
std::string read_file(const std::string& path);
YAML::Node load_text(const std::string& text, const std::string& file);

}  // namespace mrtb::yamlx
