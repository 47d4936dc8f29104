// What the output-safety tests (test_output_safety.cpp, test_writers.cpp) share: the study's scenario
// file and whole-file read and write.
#pragma once

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace mrtb::test::safety {

inline const std::string kScenarios = std::string(MRTB_SOURCE_DIR) + "/configs/scenarios/known_visit_10target_300.csv";

inline std::string read(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}
inline void write(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

}  // namespace mrtb::test::safety
