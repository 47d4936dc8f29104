#pragma once
// CSV as the project reads and writes it (RFC 4180 quoting: "..." with "" for a quote).
#include <cstddef>
#include <istream>
#include <string>
#include <vector>

namespace mrtb {

// A field as written: quoted only when it holds a comma, a quote or a line break.
std::string csv_quote(const std::string& field);
// Reads one record; a quoted field may span lines. `line` counts the physical lines consumed.
// Returns false at the end of the input. A '\r' outside quotes is dropped.
bool read_csv_record(std::istream& in, std::vector<std::string>& fields, std::size_t& line);
// The fields of one record held in a string.
std::vector<std::string> split_csv_line(const std::string& record);

}  // namespace mrtb
