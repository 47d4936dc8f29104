#include "mrtb/description/text_forms.hpp"

#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace mrtb {

std::string hexd(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%a", v);
  return b;
}

double parse_hexd(const std::string& s) {
  char* end = nullptr;
  double v = std::strtod(s.c_str(), &end);
  if (s.empty() || !end || *end) throw std::runtime_error("bad number '" + s + "'");
  return v;
}

void emit_cells(YAML::Emitter& o, const std::vector<Cell>& v) {
  o << YAML::Flow << YAML::BeginSeq;
  for (auto c : v) o << YAML::Flow << YAML::BeginSeq << c.x << c.y << YAML::EndSeq;
  o << YAML::EndSeq;
}

std::vector<Cell> read_cells(const YAML::Node& n) {
  std::vector<Cell> v;
  for (auto e : n) v.push_back(Cell{e[0].as<int>(), e[1].as<int>()});
  return v;
}

}  // namespace mrtb
