#include "mrtb/core/csv.hpp"

#include <sstream>

namespace mrtb {

std::string csv_quote(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

bool read_csv_record(std::istream& in, std::vector<std::string>& fields, std::size_t& line) {
  fields.clear();
  std::string cur;
  bool quoted = false, any = false;
  int ch;
  while ((ch = in.get()) != EOF) {
    any = true;
    const char c = char(ch);
    if (quoted) {
      if (c == '"') {
        if (in.peek() == '"') {
          in.get();
          cur += '"';
        } else
          quoted = false;
      } else {
        if (c == '\n') ++line;
        cur += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      fields.push_back(std::move(cur));
      cur.clear();
    } else if (c == '\n') {
      ++line;
      break;
    } else if (c != '\r') {
      cur += c;
    }
  }
  if (!any) return false;
  fields.push_back(std::move(cur));
  return true;
}

std::vector<std::string> split_csv_line(const std::string& record) {
  std::istringstream in(record);
  std::vector<std::string> f;
  std::size_t line = 0;
  if (!read_csv_record(in, f, line)) f.assign(1, "");
  return f;
}

}  // namespace mrtb
