#pragma once
// Config refusals as the user sees them: the one-line InputError of loading a run config.
#include <gtest/gtest.h>

#include <string>

#include "mrtb/core/errors.hpp"
#include "mrtb/orchestrator/config.hpp"

namespace mrtb::test {

// The InputError text of loading the config, "" if it loads.
inline std::string load_error(const std::string& path) {
  try {
    (void)load_run_config(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// Loading `path` is refused in one line naming the file, the key (quoted) and the reason.
inline void expect_one_line_error(const std::string& path, const std::string& key, const std::string& reason) {
  std::string e = load_error(path);
  ASSERT_FALSE(e.empty()) << "config loaded: " << path;
  EXPECT_NE(e.find(path), std::string::npos) << e;
  EXPECT_NE(e.find("'" + key + "'"), std::string::npos) << e;
  EXPECT_NE(e.find(reason), std::string::npos) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
}

}  // namespace mrtb::test
