// Reading system_performance.csv into the scenario x condition matrices of each scenario set.
#include "mrtb/analysis/analysis.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <tuple>
#include <unordered_map>

#include "mrtb/core/csv.hpp"

namespace mrtb::analysis {

const char* metric_name(int m) {
  switch (m) {
    case kJSum: return "J_sum";
    case kJMax: return "J_max";
    case kGiniTargets: return "gini_targets";
    case kGiniSteps: return "gini_steps";
    default: return "?";
  }
}

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

struct Key {
  std::string set, alg;
  int b;
  int channel;
  bool operator<(const Key& o) const { return std::tie(set, alg, b, channel) < std::tie(o.set, o.alg, o.b, o.channel); }
};

using Values = std::array<double, kMetrics>;

template <class T>
T parse_number(const std::string& raw, const std::string& source, std::size_t line, const std::string& column) {
  const std::string s = trim(raw);
  T v{};
  const char* b = s.data();
  const char* e = s.data() + s.size();
  auto [p, ec] = std::from_chars(b, e, v);
  if (s.empty() || ec != std::errc() || p != e)
    throw AnalysisInputError(source + ": line " + std::to_string(line) + ": column '" + column + "': '" + s +
                             "' is not " + (std::is_integral_v<T> ? "an integer" : "a number"));
  return v;
}

std::string join(const std::vector<std::string>& v, const std::string& sep = ", ") {
  std::string out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (i) out += sep;
    out += v[i];
  }
  return out;
}

}  // namespace

static void resolve_channels(const Options& opt, std::vector<std::string>& labels, std::vector<double>& severity) {
  labels.clear();
  severity.clear();
  if (opt.channels.empty()) {
    if (opt.ideal_channel == opt.loss_channel)
      throw AnalysisInputError("the ideal and loss channel labels are the same ('" + opt.ideal_channel + "')");
    labels = {opt.ideal_channel, opt.loss_channel};
    severity = {0.0, 1.0};
    return;
  }
  if (opt.channels.size() < 2)
    throw AnalysisInputError("--channels: give at least two channels (the reference channel first)");
  bool any_declared = false, all_declared = true;
  for (const auto& raw : opt.channels) {
    const std::string e = trim(raw);
    const auto eq = e.rfind('=');
    std::string label = eq == std::string::npos ? e : trim(e.substr(0, eq));
    if (label.empty()) throw AnalysisInputError("--channels: empty channel label in '" + raw + "'");
    if (std::find(labels.begin(), labels.end(), label) != labels.end())
      throw AnalysisInputError("--channels: channel '" + label + "' listed twice");
    double sev = static_cast<double>(labels.size());
    if (eq != std::string::npos) {
      const std::string v = trim(e.substr(eq + 1));
      const char* b = v.data();
      auto [p, ec] = std::from_chars(b, b + v.size(), sev);
      if (v.empty() || ec != std::errc() || p != b + v.size() || !std::isfinite(sev))
        throw AnalysisInputError("--channels: severity of '" + label + "': '" + v + "' is not a number");
      any_declared = true;
    } else {
      all_declared = false;
    }
    labels.push_back(label);
    severity.push_back(sev);
  }
  if (any_declared && !all_declared)
    throw AnalysisInputError("--channels: declare a severity for every channel (LABEL=SEVERITY) or for none");
  for (std::size_t i = 1; i < severity.size(); ++i)
    if (!(severity[i] > severity[i - 1]))
      throw AnalysisInputError("--channels: severities must increase along the list ('" + labels[i] + "' has " +
                               std::to_string(severity[i]) + " after '" + labels[i - 1] + "' with " +
                               std::to_string(severity[i - 1]) + ")");
}

// The sweep figures' axis options need a sweep, and a logarithmic axis positive severities.
static void check_axis(const Options& opt, const std::vector<std::string>& labels, const std::vector<double>& severity) {
  if ((!opt.axis_label.empty() || opt.axis_log) && labels.size() < 3)
    throw AnalysisInputError(std::string(opt.axis_log ? "--axis-log" : "--axis-label") +
                             ": applies to a channel sweep (three or more --channels)");
  if (opt.axis_log && !(severity.front() > 0.0))
    throw AnalysisInputError("--axis-log: channel '" + labels.front() + "' has severity " +
                             std::to_string(severity.front()) + "; a logarithmic axis needs every severity > 0");
}

namespace {

// The columns the analysis reads, by position in the header.
struct Columns {
  std::size_t set, alg, b, ch, id, js, jm, gt, gs;
  bool has_status = false;
  std::size_t status = 0;
  bool has_realtime = false;  // the real-time verdict column (held | missed) of real-time rows
  std::size_t realtime = 0;
  // A campaign with allocator specs: the level's label (what the rows are keyed by instead of the
  // algorithm, which two specs may share) and its bundle binding (none: a bound-free baseline).
  bool has_label = false, has_bundle = false;
  std::size_t label = 0, bundle = 0;
  std::size_t count = 0;  // fields in the header
};

Columns read_header(std::istream& in, std::size_t& line, const std::string& source) {
  std::vector<std::string> fields;
  if (!mrtb::read_csv_record(in, fields, line)) throw AnalysisInputError(source + ": empty file (no header row)");
  std::unordered_map<std::string, std::size_t> colpos;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    std::string name = trim(fields[i]);
    if (i == 0 && name.size() >= 3 && name.compare(0, 3, "\xEF\xBB\xBF") == 0) name = name.substr(3);  // BOM
    colpos.emplace(name, i);
  }
  const std::vector<std::string> required = {
      "scenario_set",       "algorithm",        "bundle_length",   "channel",
      "trial_id",           "total_team_steps", "max_robot_steps", "workload_gini_targets_found",
      "workload_gini_steps"};
  std::vector<std::string> missing;
  for (const auto& r : required)
    if (!colpos.count(r)) missing.push_back(r);
  if (!missing.empty()) throw AnalysisInputError(source + ": missing required column(s): " + join(missing));
  Columns c{colpos["scenario_set"],       colpos["algorithm"],
            colpos["bundle_length"],      colpos["channel"],
            colpos["trial_id"],           colpos["total_team_steps"],
            colpos["max_robot_steps"],    colpos["workload_gini_targets_found"],
            colpos["workload_gini_steps"]};
  c.has_status = colpos.count("status") > 0;
  c.status = c.has_status ? colpos["status"] : 0;
  c.has_realtime = colpos.count("realtime") > 0;
  c.realtime = c.has_realtime ? colpos["realtime"] : 0;
  c.has_label = colpos.count("allocator_label") > 0;
  c.label = c.has_label ? colpos["allocator_label"] : 0;
  c.has_bundle = colpos.count("bundle") > 0;
  c.bundle = c.has_bundle ? colpos["bundle"] : 0;
  c.count = fields.size();
  return c;
}

// The usable rows by condition and scenario id, with what the checks and the orders need.
struct Rows {
  std::map<Key, std::map<long long, Values>> cond;
  std::set<std::tuple<std::string, std::string, int, int, long long>> excluded_keys;
  std::set<std::tuple<std::string, std::string, int, int, long long>> missed_keys;  // missed real time
  std::vector<std::string> alg_order, set_order;  // in order of first appearance
  std::set<int> bset;
  // Bound-free rows (bundle = none), by (set, allocator, channel) and scenario id; their allocators in
  // order of first appearance. They are baselines, not conditions of the B matrix.
  std::map<std::tuple<std::string, std::string, int>, std::map<long long, Values>> baseline;
  std::vector<std::string> baseline_order;
};

// One data row into `rows` (or into the counts of rows ignored or excluded).
void read_row(const std::vector<std::string>& fields, std::size_t start_line, const std::string& source,
              const Columns& col, const Options& opt, Dataset& d, Rows& rows) {
  ++d.stats.rows_total;
  if (fields.size() != col.count)
    throw AnalysisInputError(source + ": line " + std::to_string(start_line) + ": " + std::to_string(fields.size()) +
                             " fields, header has " + std::to_string(col.count));
  if (!opt.only_allocators.empty() &&
      std::find(opt.only_allocators.begin(), opt.only_allocators.end(),
                trim(fields[col.has_label ? col.label : col.alg])) == opt.only_allocators.end()) {
    --d.stats.rows_total;  // not this reading's allocator: as if the row were not there
    return;
  }
  const std::string ch = trim(fields[col.ch]);
  const auto chit = std::find(d.channel_labels.begin(), d.channel_labels.end(), ch);
  if (chit == d.channel_labels.end()) {
    ++d.stats.ignored_channel[ch];
    return;
  }
  const int channel = static_cast<int>(chit - d.channel_labels.begin());
  Key k{trim(fields[col.set]), trim(fields[col.has_label ? col.label : col.alg]),
        parse_number<int>(fields[col.b], source, start_line, "bundle_length"), channel};
  const auto id = parse_number<long long>(fields[col.id], source, start_line, "trial_id");
  if (k.set.empty()) throw AnalysisInputError(source + ": line " + std::to_string(start_line) + ": empty scenario_set");
  if (k.alg.empty()) throw AnalysisInputError(source + ": line " + std::to_string(start_line) + ": empty algorithm");
  if (k.b < 1)
    throw AnalysisInputError(source + ": line " + std::to_string(start_line) + ": bundle_length " +
                             std::to_string(k.b) + " < 1");
  if (col.has_status) {
    const std::string st = trim(fields[col.status]);
    if (st != "ok") {
      ++d.stats.excluded_status[st];
      rows.excluded_keys.emplace(k.set, k.alg, k.b, k.channel, id);
      return;
    }
  }
  if (col.has_realtime && !opt.keep_missed && trim(fields[col.realtime]) == "missed") {
    ++d.stats.excluded_missed;
    rows.missed_keys.emplace(k.set, k.alg, k.b, k.channel, id);
    return;
  }
  Values v{};
  v[kJSum] = static_cast<double>(parse_number<long long>(fields[col.js], source, start_line, "total_team_steps"));
  v[kJMax] = static_cast<double>(parse_number<long long>(fields[col.jm], source, start_line, "max_robot_steps"));
  v[kGiniTargets] = parse_number<double>(fields[col.gt], source, start_line, "workload_gini_targets_found");
  v[kGiniSteps] = parse_number<double>(fields[col.gs], source, start_line, "workload_gini_steps");
  const bool bound_free = col.has_bundle && trim(fields[col.bundle]) == "none";
  auto& m = bound_free ? rows.baseline[{k.set, k.alg, k.channel}] : rows.cond[k];
  if (!m.emplace(id, v).second)
    throw AnalysisInputError(source + ": line " + std::to_string(start_line) + ": duplicate row for scenario set " +
                             k.set + ", allocator " + k.alg + ", B = " + std::to_string(k.b) + ", channel " + ch +
                             ", trial_id " + std::to_string(id));
  auto& order = bound_free ? rows.baseline_order : rows.alg_order;
  if (std::find(order.begin(), order.end(), k.alg) == order.end()) order.push_back(k.alg);
  ++d.stats.rows_used;
  if (bound_free) return;  // a baseline: its set, B and allocator are not conditions of the matrix
  if (std::find(rows.set_order.begin(), rows.set_order.end(), k.set) == rows.set_order.end())
    rows.set_order.push_back(k.set);
  rows.bset.insert(k.b);
}

// Warnings for the rows left out; errors when no row, a channel or the B = 1 baseline is missing.
void check_rows(Dataset& d, const Rows& rows, const std::string& source) {
  const int nch = d.nch();
  for (const auto& [label, count] : d.stats.ignored_channel)
    d.warnings.push_back("ignored " + std::to_string(count) + " row(s) with channel '" + label + "' " +
                         (nch == 2 ? "(neither the ideal channel '" + d.channel_labels[0] + "' nor the loss channel '" +
                                         d.channel_labels[1] + "')"
                                   : std::string("(not among the channels of --channels)")));
  for (const auto& [st, count] : d.stats.excluded_status)
    d.warnings.push_back("excluded " + std::to_string(count) + " row(s) with status '" + st + "' (only 'ok' is used)");
  if (d.stats.excluded_missed)
    d.warnings.push_back("excluded " + std::to_string(d.stats.excluded_missed) +
                         " real-time trial(s) that missed real time (realtime = missed; --keep-missed keeps them)");

  if (d.stats.rows_used == 0) {
    std::string why = source + ": no usable rows (" + std::to_string(d.stats.rows_total) + " data rows";
    std::size_t st = 0, chn = 0;
    for (auto& [_, c] : d.stats.excluded_status) st += c;
    st += d.stats.excluded_missed;
    for (auto& [_, c] : d.stats.ignored_channel) chn += c;
    why += ", " + std::to_string(st) + " excluded by status, " + std::to_string(chn) + " with other channels)";
    throw AnalysisInputError(why);
  }
  if (rows.cond.empty())
    throw AnalysisInputError(source + ": only bound-free rows (bundle = none): Q(B) needs an allocator run at the B levels");
  // Channels present at all?
  for (int c = 0; c < nch; ++c) {
    bool any = false;
    for (const auto& [k, _] : rows.cond) any = any || k.channel == c;
    if (!any) {
      std::vector<std::string> seen;
      for (const auto& [label, _] : d.stats.ignored_channel) seen.push_back("'" + label + "'");
      throw AnalysisInputError(source + ": no usable rows with channel '" +
                               d.channel_labels[static_cast<std::size_t>(c)] + "'" +
                               (seen.empty() ? std::string() : " (other channel labels present: " + join(seen) + ")"));
    }
  }
  if (!rows.bset.count(1)) {
    std::vector<std::string> bs;
    for (int b : rows.bset) bs.push_back(std::to_string(b));
    throw AnalysisInputError(
        source + ": missing the B = 1 baseline: no rows with bundle_length 1 (B present: " + join(bs) + ")");
  }
}

// Set order: primary, listed sensitivity sets, other sets.
std::vector<std::string> set_order(Dataset& d, const Rows& rows, const Options& opt, const std::string& source) {
  const auto& present = rows.set_order;
  std::string primary = opt.primary_set;
  if (std::find(present.begin(), present.end(), primary) == present.end()) {
    if (opt.primary_set_named || present.empty())
      throw AnalysisInputError(source + ": the primary scenario set '" + primary +
                               "' is absent (sets present: " + join(present) + ")");
    primary = present.front();
  }
  std::vector<std::string> sets = {primary};
  for (const auto& s : opt.sensitivity_sets) {
    if (s == primary || std::find(sets.begin(), sets.end(), s) != sets.end()) continue;
    if (std::find(present.begin(), present.end(), s) == present.end()) {
      if (opt.sensitivity_sets_named)
        d.warnings.push_back("sensitivity scenario set '" + s + "' is absent from " + source + "; skipped");
    } else
      sets.push_back(s);
  }
  for (const auto& s : present)
    if (std::find(sets.begin(), sets.end(), s) == sets.end()) sets.push_back(s);
  return sets;
}

// One scenario set: every condition present and paired (or, with --drop-unpaired, the scenarios
// missing from some condition dropped), as a scenario x condition matrix.
class SetBuilder {
 public:
  SetBuilder(Dataset& d, Rows& rows, const Options& opt, const std::string& source, const std::string& set)
      : d_(d), rows_(rows), opt_(opt), source_(source), s_(set) {}

  SetData build() {
    collect_ids();
    pair();
    return matrix();
  }

 private:
  template <class F>
  void each_condition(F&& f) const {
    for (const auto& a : d_.allocators)
      for (int b : d_.bs)
        for (int c = 0; c < d_.nch(); ++c) f(a, b, c);
  }
  std::string chan_label(int c) const { return d_.channel_labels[static_cast<std::size_t>(c)]; }

  // Every (allocator, B, channel) must be present; the scenario ids of any of them.
  void collect_ids() {
    std::vector<std::string> missing_conds;
    each_condition([&](const std::string& a, int b, int c) {
      auto it = rows_.cond.find(Key{s_, a, b, c});
      if (it == rows_.cond.end())
        missing_conds.push_back("allocator " + a + ", B = " + std::to_string(b) + ", channel " + chan_label(c));
      else
        for (const auto& [id, _] : it->second) ids_.insert(id);
    });
    if (missing_conds.empty()) return;
    std::string msg = source_ + ": scenario set '" + s_ + "': " + std::to_string(missing_conds.size()) +
                      " condition(s) missing (no usable rows): ";
    for (std::size_t i = 0; i < missing_conds.size() && i < 12; ++i) {
      if (i) msg += "; ";
      msg += missing_conds[i];
    }
    if (missing_conds.size() > 12) msg += "; ...";
    throw AnalysisInputError(msg);
  }

  // Pairing: every condition has the same scenario ids.
  void pair() {
    std::vector<std::string> unpaired;
    std::size_t unpaired_count = 0;
    each_condition([&](const std::string& a, int b, int c) {
      const auto& m = rows_.cond.at(Key{s_, a, b, c});
      if (m.size() == ids_.size()) return;
      for (long long id : ids_) {
        if (m.count(id)) continue;
        ++unpaired_count;
        if (unpaired.size() < 8) {
          std::string e = "scenario id " + std::to_string(id) + " absent from allocator " + a +
                          ", B = " + std::to_string(b) + ", channel " + chan_label(c);
          if (rows_.excluded_keys.count({s_, a, b, c, id})) e += " (its row was excluded by status)";
          if (rows_.missed_keys.count({s_, a, b, c, id})) e += " (its trial missed real time)";
          unpaired.push_back(e);
        }
      }
    });
    if (unpaired_count && opt_.drop_unpaired) {
      drop_unpaired(unpaired_count, unpaired.front());
      unpaired_count = 0;
    }
    if (unpaired_count) {
      std::string msg =
          source_ + ": scenario set '" + s_ + "': unpaired scenarios (" + std::to_string(unpaired_count) +
          " missing scenario row(s); every condition must have the same scenario ids): " + join(unpaired, "; ");
      if (unpaired_count > unpaired.size()) msg += "; ...";
      throw AnalysisInputError(msg);
    }
  }

  // Keeps only the scenarios present in every condition of the set.
  void drop_unpaired(std::size_t unpaired_count, const std::string& example) {
    std::set<long long> keep = ids_, dropped;
    each_condition([&](const std::string& a, int b, int c) {
      const auto& m = rows_.cond.at(Key{s_, a, b, c});
      for (long long id : ids_)
        if (!m.count(id) && keep.erase(id)) dropped.insert(id);
    });
    std::string list;
    for (long long id : dropped) list += (list.empty() ? "" : ", ") + std::to_string(id);
    d_.warnings.push_back("--drop-unpaired: scenario set '" + s_ + "': dropped " + std::to_string(dropped.size()) +
                          " scenario(s) missing from some condition (" + std::to_string(unpaired_count) +
                          " missing row(s), e.g. " + example + "): ids " + list);
    each_condition([&](const std::string& a, int b, int c) {
      auto& m = rows_.cond.at(Key{s_, a, b, c});
      for (long long id : dropped) m.erase(id);
    });
    ids_ = std::move(keep);
  }

  SetData matrix() const {
    SetData sd;
    sd.name = s_;
    sd.ids.assign(ids_.begin(), ids_.end());
    sd.y.resize(static_cast<Eigen::Index>(sd.ids.size()), static_cast<Eigen::Index>(d_.ncols()));
    for (std::size_t a = 0; a < d_.allocators.size(); ++a)
      for (std::size_t bi = 0; bi < d_.bs.size(); ++bi)
        for (int c = 0; c < d_.nch(); ++c) {
          const auto& m = rows_.cond.at(Key{s_, d_.allocators[a], d_.bs[bi], c});
          Eigen::Index row = 0;
          for (const auto& [id, v] : m) {  // ascending id == sd.ids order
            for (int mm = 0; mm < kMetrics; ++mm)
              sd.y(row, static_cast<Eigen::Index>(d_.col(a, c, mm, bi))) = v[static_cast<std::size_t>(mm)];
            ++row;
          }
        }
    return sd;
  }

  Dataset& d_;
  Rows& rows_;
  const Options& opt_;
  const std::string& source_;
  const std::string& s_;
  std::set<long long> ids_;
};

// The bound-free allocators' means per analysed set and channel, on the set's scenarios (the ids of
// its matrix); a baseline missing some of them is warned about and averaged over those it has.
void baselines(Dataset& d, const Rows& rows) {
  for (const auto& sd : d.sets)
    for (const auto& a : rows.baseline_order)
      for (int c = 0; c < d.nch(); ++c) {
        auto it = rows.baseline.find({sd.name, a, c});
        if (it == rows.baseline.end()) continue;
        BaselineRow b;
        b.set = sd.name;
        b.allocator = a;
        b.channel = c;
        Values sum{};
        b.y = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(sd.n()), kMetrics + 1);
        for (std::size_t i = 0; i < sd.n(); ++i) {
          auto v = it->second.find(sd.ids[i]);
          if (v == it->second.end()) continue;
          ++b.n;
          const auto row = static_cast<Eigen::Index>(i);
          for (int m = 0; m < kMetrics; ++m) {
            sum[static_cast<std::size_t>(m)] += v->second[static_cast<std::size_t>(m)];
            b.y(row, m) = v->second[static_cast<std::size_t>(m)];
          }
          b.y(row, kMetrics) = 1.0;
        }
        if (b.n < sd.n())
          d.warnings.push_back("baseline " + a + " (bound-free), scenario set '" + sd.name + "', channel " +
                               d.channel_labels[static_cast<std::size_t>(c)] + ": " + std::to_string(b.n) + " of " +
                               std::to_string(sd.n()) + " scenarios");
        if (b.n == 0) continue;
        for (int m = 0; m < kMetrics; ++m)
          b.mean[static_cast<std::size_t>(m)] = sum[static_cast<std::size_t>(m)] / static_cast<double>(b.n);
        d.baselines.push_back(b);
      }
}

}  // namespace

Dataset parse_dataset(std::istream& in, const std::string& source, const Options& opt) {
  Dataset d;
  resolve_channels(opt, d.channel_labels, d.severity);
  check_axis(opt, d.channel_labels, d.severity);
  d.source = source;
  d.ideal_label = d.channel_labels[0];
  d.loss_label = d.channel_labels[1];

  std::size_t line = 0;
  const Columns col = read_header(in, line, source);
  Rows rows;
  std::vector<std::string> fields;
  while (true) {
    const std::size_t start_line = line + 1;
    if (!mrtb::read_csv_record(in, fields, line)) break;
    if (fields.size() == 1 && trim(fields[0]).empty()) continue;  // blank line
    read_row(fields, start_line, source, col, opt, d, rows);
  }
  check_rows(d, rows, source);
  d.bs.assign(rows.bset.begin(), rows.bset.end());
  for (const char* known : {"ACBBA", "PI", "HIPC"})
    if (std::find(rows.alg_order.begin(), rows.alg_order.end(), known) != rows.alg_order.end())
      d.allocators.push_back(known);
  for (const auto& a : rows.alg_order)
    if (std::find(d.allocators.begin(), d.allocators.end(), a) == d.allocators.end()) d.allocators.push_back(a);

  for (const auto& s : set_order(d, rows, opt, source)) {
    SetData sd = SetBuilder(d, rows, opt, source, s).build();
    if (sd.n() < 2)
      d.warnings.push_back("scenario set '" + s + "' has only " + std::to_string(sd.n()) +
                           " scenario; its intervals are degenerate");
    d.sets.push_back(std::move(sd));
  }
  baselines(d, rows);
  return d;
}

Dataset load_dataset(const Options& opt) {
  const auto file = opt.results_dir / "system_performance.csv";
  if (!std::filesystem::is_directory(opt.results_dir))
    throw AnalysisInputError("results directory " + opt.results_dir.string() + " does not exist");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw AnalysisInputError("cannot open " + file.string() + " (missing system_performance.csv?)");
  return parse_dataset(in, file.string(), opt);
}

}  // namespace mrtb::analysis
