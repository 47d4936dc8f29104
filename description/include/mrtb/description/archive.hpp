#pragma once
// The archives that walk a config struct's field list (its `Serialize(A*)`, mrtb/core/name_value.hpp):
// KeyLister (the keys of a section), YamlLoader (strict load of one YAML mapping) and YamlDumper (every
// field written, doubles in their shortest exact form). A section is one or more field lists read from
// or written to one mapping: load_section / dump_section.
#include <yaml-cpp/yaml.h>

#include <set>
#include <string>
#include <type_traits>
#include <vector>

#include "mrtb/core/format.hpp"
#include "mrtb/core/name_value.hpp"
#include "mrtb/description/yaml_util.hpp"

namespace mrtb::archive {

template <class T>
inline constexpr bool kIsEnum = std::is_enum_v<T>;

// The name of `v` in its enum's names_of table ("?" if absent).
template <class E>
const char* enum_name(E v) {
  for (auto& [e, n] : names_of(E{}))
    if (e == v) return n;
  return "?";
}

class KeyLister {
 public:
  template <class T>
  void Visit(const NameValue<T>& nv, Bound = {}) {
    keys.insert(nv.name);
  }
  std::set<std::string> keys;
};

class YamlLoader {
 public:
  // Reads the fields of mapping `n` (absent: every field keeps its value) at key path `path`.
  YamlLoader(const yamlx::Ctx& ctx, const YAML::Node& n, std::string path) : ctx_(ctx), n_(n), path_(std::move(path)) {}
  template <class T>
  void Visit(const NameValue<T>& nv, Bound b = {}) {
    if (!n_ || !n_[nv.name]) return;
    const std::string key = yamlx::Ctx::join(path_, nv.name);
    const YAML::Node v = n_[nv.name];
    if constexpr (kIsEnum<T>) {
      const std::string s = ctx_.as<std::string>(v, key);
      std::string known;
      for (auto& [e, name] : names_of(T{})) {
        if (s == name) {
          *nv.value = e;
          return;
        }
        known += (known.empty() ? "" : " or ") + std::string(name);
      }
      ctx_.fail(v, key, "must be " + known + " (got '" + s + "')");
    } else if constexpr (std::is_same_v<T, std::vector<double>>) {
      if (!v.IsSequence() || v.size() == 0) ctx_.fail(v, key, "must be a non-empty list of numbers");
      nv.value->clear();
      for (auto e : v) nv.value->push_back(checked(ctx_.as<double>(e, key), b, key, e));
    } else if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
      *nv.value = checked(ctx_.as<T>(v, key), b, key, v);
    } else {
      *nv.value = ctx_.as<T>(v, key);
    }
  }

 private:
  template <class T>
  T checked(T v, const Bound& b, const std::string& key, const YAML::Node& at) const {
    auto text = [](double x) {
      if constexpr (std::is_integral_v<T>) return std::to_string((long long)x);
      return yamlx::Ctx::num(x);
    };
    const double d = double(v);
    if (b.lo_open ? !(d > b.lo) : !(d >= b.lo))
      ctx_.fail(at, key, std::string("must be ") + (b.lo_open ? "> " : ">= ") + text(b.lo) + " (got " + text(d) + ")");
    if (!(d <= b.hi)) ctx_.fail(at, key, "must be <= " + text(b.hi) + " (got " + text(d) + ")");
    return v;
  }
  const yamlx::Ctx& ctx_;
  YAML::Node n_;
  std::string path_;
};

class YamlDumper {
 public:
  explicit YamlDumper(YAML::Emitter& o) : o_(o) {}
  template <class T>
  void Visit(const NameValue<T>& nv, Bound = {}) {
    o_ << YAML::Key << nv.name << YAML::Value;
    if constexpr (kIsEnum<T>)
      o_ << enum_name(*nv.value);
    else if constexpr (std::is_same_v<T, std::vector<double>>) {
      o_ << YAML::Flow << YAML::BeginSeq;
      for (double x : *nv.value) o_ << py_repr(x);
      o_ << YAML::EndSeq;
    } else if constexpr (std::is_floating_point_v<T>)
      o_ << py_repr(*nv.value);
    else
      o_ << *nv.value;
  }

 private:
  YAML::Emitter& o_;
};

// Section `path` of mapping `n`: `lists(archive*)` visits the section's field lists in order. Unknown
// keys are refused first (naming the keys allowed), then each present key is read and checked.
template <class Lists>
void load_section(const yamlx::Ctx& ctx, const YAML::Node& n, const std::string& path, Lists&& lists) {
  KeyLister keys;
  lists(&keys);
  ctx.only_keys(n, path, keys.keys);
  YamlLoader loader(ctx, n, path);
  lists(&loader);
}
// The section's mapping, every field written in field-list order.
template <class Lists>
void dump_section(YAML::Emitter& o, Lists&& lists) {
  o << YAML::BeginMap;
  YamlDumper d(o);
  lists(&d);
  o << YAML::EndMap;
}

}  // namespace mrtb::archive
