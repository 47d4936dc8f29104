#pragma once
// A fresh private scratch folder for a benchmark: mkdtemp (mode 0700, never an existing path) under
// $TMPDIR or /tmp (std::filesystem::temp_directory_path), so no fixed shared path is used.
#include <stdlib.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace mrtb::bench {

inline std::string make_scratch_dir(const std::string& prefix) {
  const std::string t = (std::filesystem::temp_directory_path() / (prefix + "-XXXXXX")).string();
  std::vector<char> buf(t.begin(), t.end());
  buf.push_back('\0');
  if (!::mkdtemp(buf.data())) throw std::runtime_error("cannot make a scratch folder from " + t);
  return buf.data();
}

}  // namespace mrtb::bench
