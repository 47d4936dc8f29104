#pragma once
// The archives that walk a config struct's field list (its `Serialize(A*)`, mrtb/core/name_value.hpp):
// KeyLister (the keys of a section), YamlLoader (strict load of one YAML mapping) and YamlDumper (every
// field written, doubles in their shortest exact form). A section is one or more field lists read from
// or written to one mapping: load_section / dump_section.
#include <yaml-cpp/yaml.h>

#include <optional>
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
template <class T>
struct IsOptional : std::false_type {};
template <class T>
struct IsOptional<std::optional<T>> : std::true_type {};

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
  // A field absent from the mapping keeps its value; an optional field given as null is unset.
  template <class T>
  void Visit(const NameValue<T>& nv, Bound b = {}) {
    if (!n_ || !n_[nv.name]) return;
    const std::string key = yamlx::Ctx::join(path_, nv.name);
    const YAML::Node v = n_[nv.name];
    if constexpr (IsOptional<T>::value) {
      if (v.IsNull()) {
        nv.value->reset();
        return;
      }
      typename T::value_type x{};
      read(v, key, b, x);
      *nv.value = x;
    } else {
      read(v, key, b, *nv.value);
    }
  }

 private:
  template <class T>
  void read(const YAML::Node& v, const std::string& key, const Bound& b, T& out) const {
    if constexpr (kIsEnum<T>) {
      const std::string s = ctx_.as<std::string>(v, key);
      const auto names = names_of(T{});
      std::string known;
      for (size_t i = 0; i < names.size(); ++i) {
        if (s == names[i].second) {
          out = names[i].first;
          return;
        }
        known += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + std::string(names[i].second);
      }
      ctx_.fail(v, key, "must be " + known + " (got '" + s + "')");
    } else if constexpr (std::is_same_v<T, std::vector<double>>) {
      if (!v.IsSequence() || v.size() == 0) ctx_.fail(v, key, "must be a non-empty list of numbers");
      out.clear();
      for (auto e : v) out.push_back(checked(ctx_.as<double>(e, key), b, key, e));
    } else if constexpr (std::is_unsigned_v<T> && !std::is_same_v<T, bool>) {
      // Read signed, so that a negative value is refused by its bound rather than wrapped around.
      const long long x = checked(ctx_.as<long long>(v, key), b.lo < 0 ? Bound{0, b.hi, false} : b, key, v);
      out = T(x);
    } else if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
      out = checked(ctx_.as<T>(v, key), b, key, v);
    } else {
      out = ctx_.as<T>(v, key);
    }
  }
  template <class T>
  T checked(T v, const Bound& b, const std::string& key, const YAML::Node& at) const {
    auto text = [](double x) {
      if constexpr (std::is_integral_v<T>) return std::to_string((long long)x);
      return yamlx::Ctx::num(x);
    };
    const double d = double(v);
    if (b.interval && !(d >= b.lo && d <= b.hi))
      ctx_.fail(at, key, "must be in [" + text(b.lo) + ", " + text(b.hi) + "] (got " + text(d) + ")");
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
  // An unset optional field is left out.
  template <class T>
  void Visit(const NameValue<T>& nv, Bound = {}) {
    if constexpr (IsOptional<T>::value) {
      if (!*nv.value) return;
      o_ << YAML::Key << nv.name << YAML::Value;
      write(**nv.value);
    } else {
      o_ << YAML::Key << nv.name << YAML::Value;
      write(*nv.value);
    }
  }

 private:
  template <class T>
  void write(const T& v) {
    if constexpr (kIsEnum<T>)
      o_ << enum_name(v);
    else if constexpr (std::is_same_v<T, std::vector<double>>) {
      o_ << YAML::Flow << YAML::BeginSeq;
      for (double x : v) o_ << py_repr(x);
      o_ << YAML::EndSeq;
    } else if constexpr (std::is_floating_point_v<T>)
      o_ << py_repr(v);
    else
      o_ << v;
  }
  YAML::Emitter& o_;
};

// The keys of a section's field lists, plus `own`: the keys its loader reads itself (lists of
// structs, maps of plugin params).
template <class Lists>
std::set<std::string> section_keys(Lists&& lists, const std::set<std::string>& own = {}) {
  KeyLister keys;
  lists(&keys);
  keys.keys.insert(own.begin(), own.end());
  return keys.keys;
}

// Section `path` of mapping `n`: `lists(archive*)` visits the section's field lists in order. Unknown
// keys (neither in the field lists nor in `own`) are refused first, naming the keys allowed; then each
// present field is read and checked. The caller reads the `own` keys.
template <class Lists>
void load_section(const yamlx::Ctx& ctx, const YAML::Node& n, const std::string& path, Lists&& lists,
                  const std::set<std::string>& own = {}) {
  ctx.only_keys(n, path, section_keys(lists, own));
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
