#pragma once
// Exact text forms shared by the testbed's files (the trial description, outcome.yaml): doubles as hex
// floats, cell lists as YAML flow sequences.
#include <yaml-cpp/yaml.h>

#include <string>
#include <vector>

#include "mrtb/core/cell.hpp"

namespace mrtb {

// Exact text form of a double (hex float, "%a"), and its parse.
std::string hexd(double v);
double parse_hexd(const std::string& s);

// Cell lists as YAML flow sequences of [x, y] (trial files and outcome files).
void emit_cells(YAML::Emitter& o, const std::vector<Cell>& v);
std::vector<Cell> read_cells(const YAML::Node& n);

}  // namespace mrtb
