#include "mrtb/description/args.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <set>
#include <stdexcept>

namespace mrtb {

namespace {
template <class T>
bool parse_integer(const std::string& s, T& v) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const long long x = std::strtoll(s.c_str(), &end, 10);
  if (errno != 0 || *end != '\0' || x < (long long)std::numeric_limits<T>::min() ||
      x > (long long)std::numeric_limits<T>::max())
    return false;
  v = T(x);
  return true;
}
}  // namespace

ProcessArgs::ProcessArgs(std::string program, std::string usage, std::string version_line)
    : program_(std::move(program)), usage_(std::move(usage)), version_(std::move(version_line)) {}

ProcessArgs& ProcessArgs::add(Opt o) {
  for (auto& e : opts_)
    if (e.name == o.name) throw std::logic_error("option " + o.name + " declared twice");
  opts_.push_back(std::move(o));
  return *this;
}

ProcessArgs& ProcessArgs::option(const std::string& name, std::string& v, bool required) {
  return add({name, false, required,
              [&v](const std::string& s) {
                v = s;
                return true;
              },
              "a string"});
}
ProcessArgs& ProcessArgs::option(const std::string& name, int& v, bool required) {
  return add({name, false, required, [&v](const std::string& s) { return parse_integer(s, v); }, "an integer"});
}
ProcessArgs& ProcessArgs::option(const std::string& name, long& v, bool required) {
  return add({name, false, required, [&v](const std::string& s) { return parse_integer(s, v); }, "an integer"});
}
ProcessArgs& ProcessArgs::option(const std::string& name, double& v, bool required) {
  return add({name, false, required,
              [&v](const std::string& s) {
                char* end = nullptr;
                const double x = std::strtod(s.c_str(), &end);
                if (s.empty() || *end != '\0' || !std::isfinite(x)) return false;
                v = x;
                return true;
              },
              "a number"});
}
ProcessArgs& ProcessArgs::flag(const std::string& name, bool& v) {
  return add({name, true, false,
              [&v](const std::string&) {
                v = true;
                return true;
              },
              ""});
}

std::string ProcessArgs::help() const {
  std::string h = usage_ + "\n\nOptions:\n  --help\n  --version\n";
  for (auto& o : opts_) h += "  " + o.name + (o.is_flag ? "" : " VALUE") + (o.required ? "  (required)" : "") + "\n";
  return h;
}

int ProcessArgs::parse(int argc, char** argv) const {
  auto fail = [&](const std::string& why) {
    std::fprintf(stderr, "%s: %s (see %s --help)\n", program_.c_str(), why.c_str(), program_.c_str());
    return 2;
  };
  std::set<std::string> seen;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::fputs(help().c_str(), stdout);
      return 0;
    }
    if (a == "--version") {
      std::printf("%s\n", version_.c_str());
      return 0;
    }
    std::string value;
    bool has_value = false;
    if (auto eq = a.find('='); a.rfind("--", 0) == 0 && eq != std::string::npos) {
      value = a.substr(eq + 1);
      a = a.substr(0, eq);
      has_value = true;
    }
    const Opt* opt = nullptr;
    for (auto& o : opts_)
      if (o.name == a) opt = &o;
    if (!opt) return fail(a.rfind("-", 0) == 0 ? "unknown option " + a : "unexpected argument '" + a + "'");
    if (!seen.insert(opt->name).second) return fail(opt->name + " given twice");
    if (opt->is_flag) {
      if (has_value) return fail(opt->name + " takes no value");
      opt->set("");
      continue;
    }
    if (!has_value) {
      if (i + 1 >= argc) return fail(opt->name + " needs a value");
      value = argv[++i];
    }
    if (!opt->set(value)) return fail(opt->name + " must be " + opt->kind + " (got '" + value + "')");
  }
  for (auto& o : opts_)
    if (o.required && !seen.count(o.name)) return fail(o.name + " is required");
  return -1;
}

}  // namespace mrtb
