// What the output-safety tests (test_output_safety.cpp, test_writers.cpp) share: the study's scenario
// file and a whole-file write (the read is test_util.hpp's read_file_or_empty).
#pragma once

#include <filesystem>
#include <fstream>
#include <string>

namespace mrtb::test::safety {

inline const std::string kScenarios = std::string(MRTB_SOURCE_DIR) + "/configs/scenarios/known_visit_10target_300.csv";

inline void write(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

}  // namespace mrtb::test::safety
