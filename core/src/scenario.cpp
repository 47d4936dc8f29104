#include "mrtb/core/scenario.hpp"

#include <algorithm>
#include <cerrno>
#include <cfenv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "mrtb/core/csv.hpp"
#include "mrtb/core/errors.hpp"
#include "mrtb/core/pyrandom.hpp"

namespace mrtb {

std::vector<Cell> edge_even_starts(int G, int N) {
  std::vector<Cell> starts;
  if (N == 1) {
    starts.push_back({0, (G - 1) / 2});
    return starts;
  }
  for (int i = 0; i < N; ++i) {
    double v = double(i) * double(G - 1) / double(N - 1);
    starts.push_back({0, int(std::nearbyint(v))});  // default rounding mode: half to even
  }
  return starts;
}

namespace {
std::string trim(const std::string& s) {
  size_t a = s.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return "";
  size_t b = s.find_last_not_of(" \t\r\n");
  return s.substr(a, b - a + 1);
}

// Python int(): optional sign, digits, surrounding whitespace allowed.
bool parse_int(const std::string& raw, int& out) {
  std::string s = trim(raw);
  if (s.empty()) return false;
  size_t i = (s[0] == '+' || s[0] == '-') ? 1 : 0;
  if (i == s.size()) return false;
  for (size_t j = i; j < s.size(); ++j)
    if (!std::isdigit(static_cast<unsigned char>(s[j])) && s[j] != '_') return false;
  try {
    std::string digits;
    for (char c : s)
      if (c != '_') digits += c;
    long v = std::stol(digits);
    if (v < -2147483647L || v > 2147483647L) return false;
    out = int(v);
  } catch (...) {
    return false;
  }
  return true;
}
}  // namespace

ScenarioReader::ScenarioReader(std::istream& in, std::string name, int grid_side, const std::vector<Cell>& starts)
    : in_(in), name_(std::move(name)), G_(grid_side), starts_(starts.begin(), starts.end()) {}

InputError ScenarioReader::fail(int line, const std::string& why) const {
  return InputError(name_ + ":" + std::to_string(line) + ": " + why);
}

// The line of the row that first had `id` (0: none yet), and now `line` has it. Ids below a bound that
// grows with the rows read are kept in a vector (four bytes an id), others in a map.
int ScenarioReader::seen(int id, int line) {
  if (size_t(id) < first_line_.size() || size_t(id) < 2 * size_t(rows_) + 1024) {
    if (size_t(id) >= first_line_.size()) first_line_.resize(std::max(size_t(id) + 1, 2 * first_line_.size()), 0);
    int& f = first_line_[size_t(id)];
    if (f) return f;
    f = line;
    return 0;
  }
  auto [it, fresh] = sparse_.emplace(id, line);
  return fresh ? 0 : it->second;
}

bool ScenarioReader::next(Scenario& sc) {
  std::string raw;
  while (std::getline(in_, raw)) {
    ++lineno_;
    std::string t = trim(raw);
    if (t.empty() || t[0] == '#') continue;
    auto fields = split_csv_line(raw);
    if (header_.empty()) {
      if (fields.size() > size_t(kMaxScenarioColumns))
        throw fail(lineno_, "header has " + std::to_string(fields.size()) + " columns, more than " +
                                std::to_string(kMaxScenarioColumns) + " (at most " +
                                std::to_string(kMaxScenarioTargets) + " targets, two columns each)");
      header_ = fields;
      for (auto& h : header_) h = trim(h);
      if (std::find(header_.begin(), header_.end(), "target1_x") == header_.end())
        throw fail(lineno_, "header has no target1_x column");
      continue;
    }
    std::map<std::string, std::string> row;
    for (size_t i = 0; i < header_.size(); ++i) row[header_[i]] = i < fields.size() ? fields[i] : "";
    if (fields.size() != header_.size())
      throw fail(lineno_,
                 "row has " + std::to_string(fields.size()) + " fields, header has " + std::to_string(header_.size()) +
                     (fields.size() < header_.size() ? " (a short row: pad missing targets with empty fields)" : ""));
    if (rows_ >= kMaxScenarioFileRows)
      throw fail(lineno_, "more than " + std::to_string(kMaxScenarioFileRows) + " scenario rows");
    sc = Scenario{};
    std::string id_col = row.count("trial_id") ? "trial_id" : (row.count("episode") ? "episode" : "");
    if (!id_col.empty()) {
      if (!parse_int(row[id_col], sc.trial_id))
        throw fail(lineno_, id_col + " '" + row[id_col] + "' is not an integer");
      if (sc.trial_id < 0) throw fail(lineno_, id_col + " " + std::to_string(sc.trial_id) + " is negative");
    } else {
      sc.trial_id = rows_;
    }
    for (int k = 1;; ++k) {
      std::string cx = "target" + std::to_string(k) + "_x", cy = "target" + std::to_string(k) + "_y";
      auto itx = row.find(cx);
      if (itx == row.end() || trim(itx->second).empty()) break;
      Cell c;
      if (!parse_int(itx->second, c.x)) throw fail(lineno_, cx + " '" + itx->second + "' is not an integer");
      auto ity = row.find(cy);
      if (ity == row.end()) throw fail(lineno_, "column " + cy + " is missing");
      if (!parse_int(ity->second, c.y)) throw fail(lineno_, cy + " '" + ity->second + "' is not an integer");
      if (c.x < 0 || c.y < 0 || c.x >= G_ || c.y >= G_)
        throw fail(lineno_, "target " + std::to_string(k) + " " + to_string(c) + " is out of bounds for grid " +
                                std::to_string(G_));
      if (std::find(sc.targets.begin(), sc.targets.end(), c) != sc.targets.end())
        throw fail(lineno_, "target " + std::to_string(k) + " " + to_string(c) + " is a duplicate");
      if (starts_.count(c))
        throw fail(lineno_, "target " + std::to_string(k) + " " + to_string(c) + " is on a robot start cell");
      sc.targets.push_back(c);
    }
    if (sc.targets.empty()) throw fail(lineno_, "trial " + std::to_string(sc.trial_id) + " has no target");
    if (const int first = seen(sc.trial_id, lineno_))
      throw fail(lineno_, (id_col.empty() ? std::string("trial_id") : id_col) + " " + std::to_string(sc.trial_id) +
                              " is a duplicate (first on line " + std::to_string(first) +
                              "); every row needs its own id");
    ++rows_;
    return true;
  }
  if (header_.empty()) throw fail(lineno_, "no header row");
  if (rows_ == 0) throw fail(lineno_, "no scenario rows");
  return false;
}

namespace {

std::vector<Scenario> read_all(ScenarioReader& r, std::optional<int> max_trials) {
  std::vector<Scenario> out;
  for (Scenario sc; (!max_trials || int(out.size()) < *max_trials) && r.next(sc);) out.push_back(std::move(sc));
  return out;
}

}  // namespace

std::vector<Scenario> parse_scenarios(const std::string& text, const std::string& name, int G,
                                      const std::vector<Cell>& starts, std::optional<int> max_trials) {
  std::istringstream in(text);
  ScenarioReader r(in, name, G, starts);
  return read_all(r, max_trials);
}

std::ifstream open_scenario_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw InputError("cannot open " + path + ": it is a folder, not a scenario file");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError("cannot open " + path + ": " + std::strerror(errno));
  return f;
}

std::vector<Scenario> load_scenarios(const std::string& path, int G, const std::vector<Cell>& starts,
                                     std::optional<int> max_trials) {
  std::ifstream f = open_scenario_file(path);
  ScenarioReader r(f, path, G, starts);
  return read_all(r, max_trials);
}

std::vector<Scenario> generate_scenarios(int G, int count, int K, int N, uint64_t seed) {
  auto starts = edge_even_starts(G, N);
  std::set<Cell> start_set(starts.begin(), starts.end());
  std::vector<Cell> eligible;
  for (int y = 0; y < G; ++y)
    for (int x = 0; x < G; ++x)
      if (!start_set.count({x, y})) eligible.push_back({x, y});
  if (K > int(eligible.size())) throw InputError("generator: more targets than eligible cells");
  PyRandom rng(seed);
  std::vector<Scenario> out;
  for (int t = 0; t < count; ++t) {
    Scenario sc;
    sc.trial_id = t;
    for (int j : rng.sample_indices(int(eligible.size()), K)) sc.targets.push_back(eligible[size_t(j)]);
    out.push_back(std::move(sc));
  }
  return out;
}

void write_scenarios_csv(std::ostream& out, const std::vector<Scenario>& scenarios, const std::string& comment) {
  if (!comment.empty()) out << "# " << comment << "\n";
  size_t K = 0;
  for (auto& s : scenarios) K = std::max(K, s.targets.size());
  out << "trial_id";
  for (size_t k = 1; k <= K; ++k) out << ",target" << k << "_x,target" << k << "_y";
  out << "\n";
  for (auto& s : scenarios) {
    out << s.trial_id;
    for (size_t k = 0; k < K; ++k) {
      if (k < s.targets.size())
        out << "," << s.targets[k].x << "," << s.targets[k].y;
      else
        out << ",,";
    }
    out << "\n";
  }
}

std::string encode_scenario(const Scenario& s) {
  std::string out = std::to_string(s.trial_id);
  for (const Cell& c : s.targets) out += " " + std::to_string(c.x) + " " + std::to_string(c.y);
  return out;
}

Scenario decode_scenario(const std::string& text) {
  std::istringstream in(text);
  Scenario s;
  if (!(in >> s.trial_id)) throw std::invalid_argument("decode_scenario: no trial id in '" + text + "'");
  int x = 0, y = 0;
  while (in >> x) {
    if (!(in >> y)) throw std::invalid_argument("decode_scenario: a target without its y in '" + text + "'");
    s.targets.push_back(Cell{x, y});
  }
  if (!in.eof()) throw std::invalid_argument("decode_scenario: not a number in '" + text + "'");
  return s;
}

}  // namespace mrtb
