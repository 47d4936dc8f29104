#pragma once
// The strict command line of a testbed process (mrtb-world, mrtb-agent): `--name VALUE` or
// `--name=VALUE` options and `--name` flags, each declared once with the variable it fills. An unknown
// option, a missing or malformed value, a repeated option or a missing required option is a one-line
// error on stderr and exit status 2; --help prints the usage, --version the version line (status 0).
#include <functional>
#include <string>
#include <vector>

namespace mrtb {

class ProcessArgs {
 public:
  // `usage`: the help text's first lines (what the program is, its synopsis).
  ProcessArgs(std::string program, std::string usage, std::string version_line);
  ProcessArgs& option(const std::string& name, std::string& v, bool required = false);
  ProcessArgs& option(const std::string& name, int& v, bool required = false);
  ProcessArgs& option(const std::string& name, long& v, bool required = false);
  ProcessArgs& option(const std::string& name, double& v, bool required = false);
  ProcessArgs& flag(const std::string& name, bool& v);
  // -1: parsed, go on; otherwise the status to exit with (0 after --help / --version, 2 after an error).
  int parse(int argc, char** argv) const;
  std::string help() const;

 private:
  struct Opt {
    std::string name;
    bool is_flag = false, required = false;
    // Sets the variable from the text; false when the text is not a value of its type.
    std::function<bool(const std::string&)> set;
    std::string kind;  // "a number", "an integer", "a string"; "" for a flag
  };
  ProcessArgs& add(Opt o);
  std::string program_, usage_, version_;
  std::vector<Opt> opts_;
};

}  // namespace mrtb
