#include "mrtb/sim/tables.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "mrtb/core/csv.hpp"
#include "mrtb/core/errors.hpp"
#include "mrtb/core/format.hpp"
#include "mrtb/core/output_target.hpp"

namespace mrtb {

void Table::add_row(const Row& row) {
  std::vector<std::string> vals(columns_.size());
  for (auto& [k, v] : row) {
    auto it = std::find(columns_.begin(), columns_.end(), k);
    size_t idx;
    if (it == columns_.end()) {
      columns_.push_back(k);
      for (auto& r : rows_) r.emplace_back();
      vals.emplace_back();
      idx = columns_.size() - 1;
    } else {
      idx = size_t(it - columns_.begin());
    }
    vals[idx] = v;
  }
  rows_.push_back(std::move(vals));
}

void Table::append(const Table& o) {
  for (size_t i = 0; i < o.rows_.size(); ++i) {
    Row r;
    for (size_t c = 0; c < o.columns_.size(); ++c) r.emplace_back(o.columns_[c], o.rows_[i][c]);
    add_row(r);
  }
}

std::string Table::get(size_t i, const std::string& col) const {
  auto it = std::find(columns_.begin(), columns_.end(), col);
  if (it == columns_.end()) return "";
  return rows_[i][size_t(it - columns_.begin())];
}

void Table::write_csv(std::ostream& out) const {
  for (size_t c = 0; c < columns_.size(); ++c) out << (c ? "," : "") << csv_quote(columns_[c]);
  out << "\n";
  for (auto& r : rows_) {
    for (size_t c = 0; c < r.size(); ++c) out << (c ? "," : "") << csv_quote(r[c]);
    out << "\n";
  }
}

Table Table::read_csv(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path + ": cannot open table");
  return from_csv(f, path);
}

Table Table::from_csv(std::istream& in, const std::string& name) {
  Table t;
  std::size_t line = 0;
  if (!read_csv_record(in, t.columns_, line)) throw InputError(name + ": empty table (no header)");
  std::vector<std::string> v;
  while (read_csv_record(in, v, line)) {
    if (v.size() == 1 && v[0].empty()) continue;  // blank line
    if (v.size() > t.columns_.size())
      throw InputError(name + ":" + std::to_string(line) + ": more fields than header columns");
    v.resize(t.columns_.size());
    t.rows_.push_back(v);
  }
  return t;
}

void TrialTables::append(const TrialTables& o) {
  trial_summary.append(o.trial_summary);
  system_performance.append(o.system_performance);
  robot_performance.append(o.robot_performance);
  target_performance.append(o.target_performance);
  link_performance.append(o.link_performance);
  drop_trace.append(o.drop_trace);
}

double steps_gini(const TrialOutcome& out) {
  std::vector<double> v;
  for (auto& c : out.truth->credit()) v.push_back(double(c.steps_total));
  return gini(v);
}

namespace {
std::string b(bool v) { return v ? "True" : "False"; }
std::string i(long v) { return std::to_string(v); }
std::string f(double v) { return py_repr(v); }
std::string cell(Cell c) { return to_string(c); }
// Joins list items: `sep` before every item but the first (items are never empty).
void append_item(std::string& list, const char* sep, const std::string& item) {
  if (!list.empty()) list += sep;
  list += item;
}
// The columns every per-trial table starts with.
Row common_columns(const TrialSpec& spec, const TrialOutcome& out, const RunMeta& meta) {
  return Row{{"trial_id", i(spec.scenario.trial_id)},
             {"trial_mode", "known_visit"},
             {"algorithm", out.algorithm},
             {"comm_model", meta.comm_model},
             {"comm_level", meta.comm_level},
             {"grid_size", i(spec.grid_side)},
             {"grid_cells", i(long(spec.grid_side) * spec.grid_side)},
             {"robot_count", i(spec.robots)},
             {"target_count", i(long(spec.scenario.targets.size()))},
             {"condition_id", meta.condition_id},
             {"scenario_file", meta.scenario_file}};
}

// The columns every per-trial table ends with.
Row tail_columns(const TrialSpec& spec, const TrialOutcome& out, const RunMeta& meta) {
  Row tail{{"bundle_length", i(spec.allocator.bundle_length)},
           {"seed", std::to_string(spec.seed)},
           {"status", status_name(out.status)},
           {"error", out.error},
           {"collisions", i(out.collisions)}};  // both clocks: the world's one occupancy rule
  // Real time only: the clock, its scale and figures (docs/testbed.md "Real time"); in a table mixing
  // both clocks virtual rows leave them empty.
  if (out.realtime) {
    const RealtimeFigures& rt = *out.realtime;
    const RealtimeVerdict v = realtime_verdict(rt);
    Row r{{"clock", "realtime"},
          {"realtime_scale", f(rt.scale)},
          {"timer_lateness_p50", f(rt.lateness_p50)},
          {"timer_lateness_p99", f(rt.lateness_p99)},
          {"timer_lateness_max", f(rt.lateness_max)},
          {"timer_lateness_ms_p99", f(rt.lateness_ms_p99)},
          {"dds_latency_ms_p50", f(rt.latency_ms_p50)},
          {"dds_latency_ms_p99", f(rt.latency_ms_p99)},
          {"late_samples", i(rt.late_samples)},
          {"late_tolerance_ms", f(rt.late_tolerance_ms())},
          {"delivery_lateness_ms_p99", f(rt.delivery_lateness_ms_p99)},
          {"realtime", v.name()},
          {"realtime_reason", v.reason()}};
    tail.insert(tail.end(), r.begin(), r.end());
  }
  for (auto& kv : meta.extra) tail.push_back(kv);
  return tail;
}

// The team figures of a trial that the summary and the system-performance rows report.
struct TeamFigures {
  std::string ft;  // final target completion time, "" when some target is not completed
  int completed = 0;
  bool all = false;
  long stall_total = 0, tcr = 0, pr = 0, cpe = 0, bq = 0, mql = 0;
  double bqt = 0;
  std::string locs, starts, ends, found, steps_by, targets_by;
  long jsum = 0, jmax = 0, revisits_total = 0, dup = 0;
  std::vector<double> tf, ucc;  // per robot: targets found, unique cells contributed
};

TeamFigures team_figures(const TrialSpec& spec, const TrialOutcome& out) {
  const WorldTruth& w = *out.truth;
  TeamFigures g;
  std::optional<double> final_time;
  for (auto& tr : w.targets())
    if (tr.completed())
      final_time = std::max(final_time.value_or(*tr.first_completion_time), *tr.first_completion_time);
  g.ft = final_time ? f(*final_time) : "";
  g.completed = w.completed_count();
  g.all = w.all_completed();
  for (auto& c : out.shell) {
    g.stall_total += c.stall_recovery_count;
    g.tcr += c.task_cell_replans;
    g.pr += c.path_replans;
    g.cpe += c.collision_prevention_events;
    g.bq += c.blocked_task_quarantines;
    g.bqt += c.blocked_task_quarantine_time_s;
    g.mql = std::max<long>(g.mql, c.maximum_quarantine_level);
  }
  for (auto& tr : w.targets()) append_item(g.locs, ";", cell(tr.cell));
  for (int r = 0; r < spec.robots; ++r) {
    const auto& cr = w.credit()[size_t(r)];
    append_item(g.starts, ";", cell(w.starts()[size_t(r)]));
    append_item(g.ends, ";", cell(w.position(r)));
    append_item(g.found, ";", robot_name(r) + ":" + i(cr.targets_found));
    append_item(g.steps_by, "/", i(cr.steps_total));
    append_item(g.targets_by, "/", i(cr.targets_found));
    g.jsum += cr.steps_total;
    g.jmax = std::max<long>(g.jmax, cr.steps_total);
    g.revisits_total += cr.task_cell_revisits;
    g.tf.push_back(cr.targets_found);
    g.ucc.push_back(cr.unique_cells_contributed);
  }
  for (auto& tr : w.targets()) g.dup += tr.duplicate_visits();
  return g;
}

Row summary_row(const Row& common, const Row& tail, const TeamFigures& g, const TrialOutcome& out) {
  Row ts = common;
  ts.insert(ts.end(), {{"target_locations", g.locs},
                       {"completed_target_count", i(g.completed)},
                       {"all_targets_visited", b(g.all)},
                       {"final_target_completion_time_s", g.ft},
                       {"final_target_completion_sim_time_s", g.ft},
                       {"targets_found_by_robot", g.found},
                       {"robot_start_locations", g.starts},
                       {"robot_end_locations", g.ends},
                       {"events_processed", i(out.events)},
                       {"stall_recoveries_total", i(g.stall_total)}});
  ts.insert(ts.end(), tail.begin(), tail.end());
  return ts;
}

// Messages sent per topic name ("topic:count;..."); every plugin category counts as "plugin".
std::string sent_by_topic(const BusCounters& bus) {
  std::string by_topic;
  std::map<std::string, long> topics;
  for (int c = 0; c < kCategoryCount && c < int(bus.sent_by_category.size()); ++c)
    if (bus.sent_by_category[size_t(c)] > 0) topics[category_name(Category(c))] += bus.sent_by_category[size_t(c)];
  for (auto& [k, v] : topics) append_item(by_topic, ";", k + ":" + i(v));
  return by_topic;
}

// `head`: the blocked-goal rule schedules, so the quarantine columns are present.
Row performance_row(const Row& common, const Row& tail, const TeamFigures& g, const TrialOutcome& out, bool head) {
  const WorldTruth& w = *out.truth;
  const auto& bus = out.bus;
  const long denom = bus.unprotected_delivered + bus.dropped_total;
  const int completed = g.completed;
  Row sp = common;
  sp.insert(sp.end(), {{"completed_target_count", i(completed)},
                       {"all_targets_visited", b(g.all)},
                       {"final_target_completion_time_s", g.ft},
                       {"final_target_completion_sim_time_s", g.ft},
                       {"duplicate_target_visits", i(g.dup)},
                       {"target_conflicts", i(g.dup)},
                       {"task_cell_revisits_total", i(g.revisits_total)},
                       {"total_team_steps", i(g.jsum)},
                       {"max_robot_steps", i(g.jmax)},
                       {"unique_cells_visited", i(w.unique_cells_visited())},
                       {"system_revisits", i(w.system_revisits())},
                       {"task_cell_replans_total", i(g.tcr)},
                       {"path_replans_total", i(g.pr)},
                       {"collision_prevention_events", i(g.cpe)}});
  if (head)
    sp.insert(sp.end(), {{"blocked_task_quarantines_total", i(g.bq)},
                         {"blocked_task_quarantine_time_s_total", f(g.bqt)},
                         {"maximum_quarantine_level", i(g.mql)}});
  sp.insert(sp.end(),
            {{"events_processed", i(out.events)},
             {"stall_recoveries_total", i(g.stall_total)},
             {"messages_sent_total", i(bus.sent_total)},
             {"messages_delivered_total", i(bus.delivered_total)},
             {"messages_dropped_total", i(bus.dropped_total)},
             {"protected_messages_sent_total", i(bus.protected_sent)},
             {"unprotected_messages_sent_total", i(bus.unprotected_sent)},
             {"core_messages_sent_total", i(bus.core_sent)},
             {"allocation_messages_sent_total", i(bus.allocation_sent)},
             {"message_drop_fraction", f(denom ? double(bus.dropped_total) / double(denom) : 0.0)},
             {"messages_per_completed_target", f(completed ? double(bus.sent_total) / completed : 0.0)},
             {"allocation_messages_per_completed_target", f(completed ? double(bus.allocation_sent) / completed : 0.0)},
             {"messages_sent_by_topic", sent_by_topic(bus)},
             {"workload_gini_targets_found", f(gini(g.tf))},
             {"workload_gini_unique_cells_contributed", f(gini(g.ucc))},
             {"workload_gini_steps", f(steps_gini(out))},
             {"steps_by_robot", g.steps_by},
             {"targets_by_robot", g.targets_by}});
  sp.insert(sp.end(), tail.begin(), tail.end());
  return sp;
}

void add_robot_rows(Table& t, const Row& common, const Row& tail, const TrialSpec& spec, const TrialOutcome& out,
                    bool head) {
  const WorldTruth& w = *out.truth;
  const auto& bus = out.bus;
  for (int r = 0; r < spec.robots; ++r) {
    const auto& cr = w.credit()[size_t(r)];
    const ShellCounters sc = r < int(out.shell.size()) ? out.shell[size_t(r)] : ShellCounters{};
    Row rp = common;
    rp.insert(rp.end(), {{"robot_id", robot_name(r)},
                         {"steps_total", i(cr.steps_total)},
                         {"targets_found", i(cr.targets_found)},
                         {"task_cell_revisits", i(cr.task_cell_revisits)},
                         {"unique_cells_contributed", i(cr.unique_cells_contributed)},
                         {"system_revisits_by_robot", i(cr.system_revisits_by_robot)},
                         {"task_cell_replans", i(sc.task_cell_replans)},
                         {"path_replans", i(sc.path_replans)},
                         {"collision_prevention_events", i(sc.collision_prevention_events)}});
    if (head)
      rp.insert(rp.end(), {{"blocked_task_quarantines", i(sc.blocked_task_quarantines)},
                           {"blocked_task_quarantine_time_s", f(sc.blocked_task_quarantine_time_s)},
                           {"maximum_quarantine_level", i(sc.maximum_quarantine_level)}});
    rp.insert(rp.end(), {{"stall_recoveries", i(sc.stall_recovery_count)},
                         {"messages_sent", i(bus.sent_by_robot[size_t(r)])},
                         {"core_messages_sent", i(bus.core_sent_by_robot[size_t(r)])},
                         {"allocation_messages_sent", i(bus.allocation_sent_by_robot[size_t(r)])},
                         {"messages_delivered_to_robot", i(bus.delivered_to[size_t(r)])},
                         {"messages_dropped_to_robot", i(bus.dropped_to[size_t(r)])}});
    rp.insert(rp.end(), tail.begin(), tail.end());
    t.add_row(rp);
  }
}

void add_target_rows(Table& t, const Row& common, const Row& tail, const TrialOutcome& out) {
  for (auto& tr : out.truth->targets()) {
    Row tp = common;
    std::string when = tr.completed() ? f(*tr.first_completion_time) : "";
    std::string who = tr.first_finder >= 0 ? robot_name(tr.first_finder) : "";
    tp.insert(tp.end(), {{"target_index", i(tr.index)},
                         {"target_x", i(tr.cell.x)},
                         {"target_y", i(tr.cell.y)},
                         {"first_completion_time_s", when},
                         {"first_completion_sim_time_s", when},
                         {"first_found_by_robot", who},
                         {"first_finder_robot_id", who},
                         {"total_visits", i(tr.total_visits)},
                         {"duplicate_visits", i(tr.duplicate_visits())},
                         {"completed", b(tr.completed())}});
    tp.insert(tp.end(), tail.begin(), tail.end());
    t.add_row(tp);
  }
}

// Per directed link (netem): sent counts every publish of s (one per receiver r), delivered counts the
// deliveries pumped before the trial ended, dropped the channel's drops. Real time adds the link's
// delivery figures (RealtimeFigures::links; absent from virtual-time rows), named link_* apart from
// the trial's own figures that every real-time row ends with.
void add_link_rows(Table& t, const Row& common, const Row& tail, const TrialSpec& spec, const TrialOutcome& out) {
  const BusCounters& bus = out.bus;
  const int n = spec.robots;
  for (int s = 0; s < n; ++s)
    for (int r = 0; r < n; ++r) {
      if (s == r) continue;
      const size_t li = size_t(s * n + r);
      Row lp = common;
      lp.insert(lp.end(),
                {{"sender_id", robot_name(s)},
                 {"receiver_id", robot_name(r)},
                 {"messages_sent", i(li < bus.link_sent.size() ? bus.link_sent[li] : 0)},
                 {"messages_delivered", i(li < bus.link_delivered.size() ? bus.link_delivered[li] : 0)},
                 {"messages_dropped", i(li < bus.link_dropped.size() ? bus.link_dropped[li] : 0)},
                 {"bytes_sent", i(li < bus.link_bytes.size() ? bus.link_bytes[li] : 0)},
                 {"messages_queue_dropped", i(li < bus.link_queue_dropped.size() ? bus.link_queue_dropped[li] : 0)},
                 {"rate_delay_s_total",
                  f(li < bus.link_rate_delay_us.size() ? double(bus.link_rate_delay_us[li]) * 1e-6 : 0.0)}});
      if (out.realtime) {
        LinkDelivery d;  // a link the figures do not list delivered nothing
        d.sender = s;
        d.receiver = r;
        for (const LinkDelivery& x : out.realtime->links)
          if (x.sender == s && x.receiver == r) d = x;
        lp.insert(lp.end(), {{"link_delivery_samples", i(d.samples)},
                             {"link_late_samples", i(d.late)},
                             {"link_lateness_ms_p50", f(d.lateness_ms_p50)},
                             {"link_lateness_ms_p99", f(d.lateness_ms_p99)},
                             {"link_lateness_ms_max", f(d.lateness_ms_max)},
                             {"link_emulated_delay_s_mean", f(d.emulated_delay_s_mean)},
                             {"link_achieved_delay_s_mean", f(d.achieved_delay_s_mean)},
                             {"link_achieved_delay_s_max", f(d.achieved_delay_s_max)}});
      }
      lp.insert(lp.end(), tail.begin(), tail.end());
      t.add_row(lp);
    }
}

void add_drop_rows(Table& t, const TrialSpec& spec, const TrialOutcome& out, const RunMeta& meta) {
  for (auto& e : out.channel_trace)
    t.add_row({{"trial_id", i(spec.scenario.trial_id)},
               {"algorithm", out.algorithm},
               {"condition_id", meta.condition_id},
               {"seed", std::to_string(spec.seed)},
               {"time_s", f(e.time)},
               {"sender_id", robot_name(e.sender)},
               {"receiver_id", robot_name(e.receiver)},
               {"msg_seq", i(long(e.msg_seq))},
               {"category", netem::category_label(e.category)},
               {"protected", b(e.is_protected)},
               {"fate", e.delivered ? "delivered" : "dropped"},
               {"delay_s", f(e.delivered ? e.delay : 0.0)},
               {"stream_draws", i(long(e.stream_draws))}});
}

}  // namespace

void append_trial(TrialTables& t, const TrialSpec& spec, const TrialOutcome& out, const RunMeta& meta) {
  const bool head = spec.shell.blocked_goal_rule == BlockedGoalRule::Schedule;
  const Row common = common_columns(spec, out, meta);
  const Row tail = tail_columns(spec, out, meta);
  const TeamFigures g = team_figures(spec, out);
  t.trial_summary.add_row(summary_row(common, tail, g, out));
  t.system_performance.add_row(performance_row(common, tail, g, out, head));
  add_robot_rows(t.robot_performance, common, tail, spec, out, head);
  add_target_rows(t.target_performance, common, tail, out);
  add_link_rows(t.link_performance, common, tail, spec, out);
  add_drop_rows(t.drop_trace, spec, out, meta);
}

// Written to a temporary sibling, fsync'ed, renamed over the target, then the folder fsync'ed: after
// a crash the file is either the old one or the whole new one. The folder is never created: a folder
// that is gone (a trial's work folder removed after the trial) stays gone.
void write_file_atomic(const std::string& path, const std::string& text, bool durable) {
  namespace fs = std::filesystem;
  const fs::path p(path);
  fs::path tmp = p;
  tmp += ".tmp." + std::to_string(::getpid());
  ::unlink(tmp.c_str());  // one left by a killed process that had this pid
  write_new_file(tmp, text, durable);
  if (::rename(tmp.c_str(), p.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    throw std::runtime_error("cannot write " + path + ": " + std::strerror(e));
  }
  if (durable) sync_folder(p.has_parent_path() ? p.parent_path() : fs::path("."));
}

// ---------------- tables written as the trials finish ----------------

TableFile::TableFile(std::string path) : path_(std::move(path)) {}

TableFile::~TableFile() {
  if (f_) std::fclose(f_);
}

void TableFile::put_row(const std::vector<std::string>& vals) {
  for (size_t c = 0; c < vals.size(); ++c) {
    if (c) line_ += ',';
    line_ += csv_quote(vals[c]);
  }
  line_ += '\n';
}

void TableFile::append(const Table& t) {
  if (t.size() == 0) return;
  // Columns new to the file come last, in the order the trial's table has them (Table's first-seen order).
  std::vector<size_t> to(t.columns().size());
  for (size_t c = 0; c < t.columns().size(); ++c) {
    auto it = std::find(columns_.begin(), columns_.end(), t.columns()[c]);
    if (it == columns_.end()) {
      columns_.push_back(t.columns()[c]);
      it = columns_.end() - 1;
      if (rows_ > 0) grew_ = true;  // rows written without it: padded at finish()
    }
    to[c] = size_t(it - columns_.begin());
  }
  line_.clear();
  if (!f_) {
    f_ = std::fopen(path_.c_str(), "wbx");  // a new file (x: O_EXCL)
    if (!f_) throw std::runtime_error("cannot write " + path_ + ": " + std::strerror(errno));
    put_row(columns_);
  }
  std::vector<std::string> vals;
  for (auto& r : t.rows()) {
    vals.assign(columns_.size(), std::string());
    for (size_t c = 0; c < r.size(); ++c) vals[to[c]] = r[c];
    put_row(vals);
    ++rows_;
  }
  if (std::fwrite(line_.data(), 1, line_.size(), f_) != line_.size())
    throw std::runtime_error("write failed: " + path_ + ": " + std::strerror(errno));
}

void TableFile::finish(bool keep_empty) {
  if (!f_) {
    if (keep_empty) write_new_file(path_, "\n", true);  // a table without rows: its empty header line
    return;
  }
  if (std::fflush(f_) != 0 || ::fsync(::fileno(f_)) != 0)
    throw std::runtime_error("write failed: " + path_ + ": " + std::strerror(errno));
  std::fclose(f_);
  f_ = nullptr;
  if (!grew_) return;
  // A column appeared after rows were written: the header is rewritten and the earlier rows padded
  // with empty fields (as one Table of every row would have them), one record at a time.
  const std::string tmp = path_ + ".pad";
  {
    std::ifstream in(path_, std::ios::binary);
    std::FILE* out = std::fopen(tmp.c_str(), "wbx");
    if (!out) throw std::runtime_error("cannot write " + tmp + ": " + std::strerror(errno));
    std::vector<std::string> rec;
    size_t line = 0;
    read_csv_record(in, rec, line);  // the old header
    line_.clear();
    put_row(columns_);
    while (read_csv_record(in, rec, line)) {
      rec.resize(columns_.size());
      put_row(rec);
      if (line_.size() > (1 << 20)) {
        std::fwrite(line_.data(), 1, line_.size(), out);
        line_.clear();
      }
    }
    const bool ok = std::fwrite(line_.data(), 1, line_.size(), out) == line_.size() && std::fflush(out) == 0 &&
                    ::fsync(::fileno(out)) == 0;
    std::fclose(out);
    if (!ok) throw std::runtime_error("write failed: " + tmp + ": " + std::strerror(errno));
  }
  if (::rename(tmp.c_str(), path_.c_str()) != 0)
    throw std::runtime_error("cannot write " + path_ + ": " + std::strerror(errno));
}

TableFiles::TableFiles(const std::string& dir)
    : files_{TableFile(dir + "/trial_summary.csv"),     TableFile(dir + "/system_performance.csv"),
             TableFile(dir + "/robot_performance.csv"), TableFile(dir + "/target_performance.csv"),
             TableFile(dir + "/link_performance.csv"),  TableFile(dir + "/drop_trace.csv")} {}

void TableFiles::append(const TrialTables& t) {
  files_[0].append(t.trial_summary);
  files_[1].append(t.system_performance);
  files_[2].append(t.robot_performance);
  files_[3].append(t.target_performance);
  files_[4].append(t.link_performance);
  files_[5].append(t.drop_trace);
}

void TableFiles::finish() {
  for (size_t i = 0; i < files_.size(); ++i) files_[i].finish(i + 1 < files_.size());  // drop_trace only with rows
}

std::string encode_trial_tables(TrialTables& t) {
  std::string out;
  std::ostringstream ss;
  for (Table* tab : t.all()) {
    ss.str("");
    if (tab->size() > 0) tab->write_csv(ss);
    put_field(out, ss.str());
  }
  return out;
}

TrialTables decode_trial_tables(const std::string& bytes) {
  TrialTables t;
  const char* p = bytes.data();
  const char* end = p + bytes.size();
  std::string text;
  for (Table* tab : t.all()) {
    if (!get_field(p, end, text)) throw std::runtime_error("malformed trial tables");
    if (text.empty()) continue;
    std::istringstream in(text);
    *tab = Table::from_csv(in, "a worker process's table");
  }
  if (p != end) throw std::runtime_error("malformed trial tables");
  return t;
}

void write_tables(const TrialTables& t, const std::string& dir) {
  std::filesystem::create_directories(dir);
  TableFiles f(dir);
  f.append(t);
  f.finish();
}

}  // namespace mrtb
