// Linked into every test program (cmake/testing.cmake): when the program's tests have all passed, the
// scratch folders it made (test::scratch_dir) are removed; after a failure, or with
// MRTB_TEST_KEEP_SCRATCH=1 (to look at a passing test's files), they stay and their paths are printed.
// Without it every suite run left a few hundred folders in the temporary directory.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>

#include "support/test_util.hpp"

namespace {

class ScratchCleanup : public ::testing::Environment {
 public:
  void TearDown() override {
    auto& made = mrtb::test::scratch_roots();
    if (made.owner != ::getpid()) return;  // none made by this process
    const char* keep_env = std::getenv("MRTB_TEST_KEEP_SCRATCH");
    const bool keep = !::testing::UnitTest::GetInstance()->Passed() || (keep_env && std::string(keep_env) == "1");
    for (const auto& root : made.roots) {
      if (keep) {
        std::fprintf(stderr, "scratch folder kept: %s\n", root.c_str());
        continue;
      }
      std::error_code ec;  // a folder already gone is fine
      std::filesystem::remove_all(root, ec);
    }
  }
};

[[maybe_unused]] ::testing::Environment* const kScratchCleanup =
    ::testing::AddGlobalTestEnvironment(new ScratchCleanup);

}  // namespace
