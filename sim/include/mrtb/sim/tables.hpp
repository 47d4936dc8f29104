#pragma once
// The four output tables (model.md §12) with the reference's column names and definitions, plus the Gini
// of steps per robot and the run's status and seed.
#include <array>
#include <cstdio>
#include <iosfwd>
#include <string>
#include <utility>
#include <vector>

#include "mrtb/sim/trial.hpp"

namespace mrtb {

using Row = std::vector<std::pair<std::string, std::string>>;

// A CSV table whose header is the union of row keys in first-seen order (model.md §12).
class Table {
 public:
  void add_row(const Row& row);
  void append(const Table& other);
  const std::vector<std::string>& columns() const { return columns_; }
  const std::vector<std::vector<std::string>>& rows() const { return rows_; }
  size_t size() const { return rows_.size(); }
  void write_csv(std::ostream& out) const;
  // Value of column `col` in row i ("" if absent).
  std::string get(size_t i, const std::string& col) const;
  static Table read_csv(const std::string& path);  // throws InputError
  // The same from CSV text (`name` in messages).
  static Table from_csv(std::istream& in, const std::string& name);

 private:
  std::vector<std::string> columns_;
  std::vector<std::vector<std::string>> rows_;  // aligned with columns_ (padded when read)
};

struct RunMeta {
  std::string comm_model;  // "ideal", "bernoulli", ...
  std::string comm_level;  // reference label: "1.0", "0.25", ...
  std::string condition_id;
  std::string scenario_file;
  Row extra;  // appended to every row of all four tables (e.g. campaign factors)
};

struct TrialTables {
  Table trial_summary, system_performance, robot_performance, target_performance;
  Table link_performance;  // one row per (trial, sender, receiver), sender != receiver
  Table drop_trace;        // one row per (message, receiver) fate; empty unless channel.trace is on
  void append(const TrialTables& o);
  // The tables in write_tables' order.
  std::array<Table*, 6> all() {
    return {&trial_summary, &system_performance, &robot_performance, &target_performance, &link_performance,
            &drop_trace};
  }
};

// TrialTables as bytes (each table's CSV text, a length-prefixed field) and back: how a worker process
// returns the rows of a trial it ran. Decoding throws std::runtime_error on malformed bytes.
std::string encode_trial_tables(TrialTables& t);
TrialTables decode_trial_tables(const std::string& bytes);

// Appends one trial's rows to the four tables.
void append_trial(TrialTables& t, const TrialSpec& spec, const TrialOutcome& out, const RunMeta& meta);

// One table written to a CSV file as its rows come (memory flat in the row count): the file holds what
// Table::write_csv of every row appended would. finish() syncs it (and pads the earlier rows if a
// column appeared after them); `keep_empty`: a table without rows still gets its (empty) header line.
class TableFile {
 public:
  explicit TableFile(std::string path);
  ~TableFile();
  TableFile(const TableFile&) = delete;
  TableFile& operator=(const TableFile&) = delete;
  void append(const Table& rows);
  void finish(bool keep_empty);

 private:
  void put_row(const std::vector<std::string>& vals);
  std::string path_, line_;
  std::vector<std::string> columns_;
  std::FILE* f_ = nullptr;
  size_t rows_ = 0;
  bool grew_ = false;
};

// A run's tables in DIR (new files), appended one trial at a time: trial_summary.csv, system_performance.csv,
// robot_performance.csv, target_performance.csv, link_performance.csv and (when it has rows)
// drop_trace.csv.
class TableFiles {
 public:
  explicit TableFiles(const std::string& dir);
  void append(const TrialTables& one_trial);
  void finish();

 private:
  std::array<TableFile, 6> files_;
};
// The same tables of `t` at once (into DIR, made if absent).
void write_tables(const TrialTables& t, const std::string& dir);

// Writes `text` to `path` through a temporary file in the same folder, renamed into place. `durable`
// (results, run records): the file and its folder are fsynced, so the file survives a machine crash;
// `kScratch` (false) is for a trial's scratch files between testbed processes (trial inputs, outcome,
// timing, statistics), which a crash re-creates by re-running the trial: renamed atomically, not synced.
inline constexpr bool kScratch = false;
void write_file_atomic(const std::string& path, const std::string& text, bool durable = true);

double steps_gini(const TrialOutcome& out);

}  // namespace mrtb
