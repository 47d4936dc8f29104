#pragma once
// The campaign journal: one append-only file per output folder.
//
//   line 1: MRTB-CAMPAIGN-JOURNAL 1 fingerprint=<hex16> total=<runs in matrix> shard=<I>/<N>
//           [shard_sets=<scenarios per set, comma-separated>] [plugin_sha256=<hex64>]
//           [spec_plugins=<label>:<hex64>,...] campaign=<name>
//   (shard_sets: in a sharded journal, what its shard of whole scenarios is cut by)
//   (plugin_sha256: base.allocator's plugin's content hash, in campaigns that name a plugin there)
//   (spec_plugins: each allocator spec level that loads a plugin, by label, with its plugin's hash)
//   then framed records:  '#' <payload bytes> ' ' <checksum64 of payload, 16 hex>  '\n' <payload> '\n'
//
// A payload is a list of length-prefixed fields ("<len>:<bytes>", put_field in mrtb/core/format.hpp).
// Kinds:
//   S  schema:  S, table index (0..kTables-1), schema id, header line of that table (CSV)
//   R  run:     R, run index, attempt, status, error, run id, seconds, then for each table
//               schema id (-1 = no rows) and the rows as CSV text (already quoted, newline-terminated)
// A record is written before any record that refers to it (schemas before runs).
//
// Damage. A bad stretch (a frame that is incomplete, fails its checksum, or verifies but does not make
// sense: unknown kind, a run referring to a schema id no earlier record defines) is skipped up to the
// next frame that verifies (resync), so every later good record is still read. A bad stretch with no
// good frame after it is a torn tail (a kill mid-write): the writer truncates it away (and says how many
// bytes it cut: JournalWriter::cut_bytes, a warning of `mrtb campaign`). Any
// other bad stretch is damage: it is listed with its byte offset, and the writer refuses to append
// unless asked to repair (rewrite the journal with only the good records; the original is kept as
// <journal>.damaged).
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace mrtb::campaign {

// trial_summary, system_performance, robot_performance, target_performance, link_performance, drop_trace
// (the tables of TrialTables, in write_tables' order; drop_trace.csv is written only when it has rows).
constexpr int kTables = 6;
extern const char* const kTableFiles[kTables];

struct JournalHeader {
  std::string fingerprint;
  size_t total = 0;
  int shard_i = 1, shard_n = 1;
  std::string campaign;
  std::string plugin_sha256;  // empty without a plugin
  // A sharded journal's scenario counts per set (shard_sets=300,25,25): its shard holds whole scenarios
  // (in_shard in campaign.hpp). Empty in an unsharded journal, and in a sharded one of an mrtb before
  // shards held whole scenarios (its shard held the runs whose index mod N == I - 1).
  std::vector<size_t> shard_sets;
  // The allocator spec levels that load a plugin, in factor order: label and the plugin's SHA-256 (both
  // written); `path` is the file this process loads (not written: absolute paths differ between machines),
  // named when a resume finds another build.
  struct SpecPlugin {
    std::string label, sha256, path;
  };
  std::vector<SpecPlugin> spec_plugins;
  // The shard of N (1-based) that holds run `index` under this journal's way of cutting shards.
  int shard_holding(size_t index) const;
  // Whether this journal's shard holds run `index`.
  bool holds(size_t index) const { return shard_n <= 1 || shard_holding(index) == shard_i; }
  std::string line() const;
  // False if the line is not a journal header; `why` (if given) then says what is wrong with it.
  static bool parse(const std::string& line, JournalHeader& h, std::string* why = nullptr);
};

// The spec plugins whose build differs between the headers `was` and `now`, one "'label' (path):
// sha256 A <was_where>, B <now_where>" per level (the path `now`'s, if it has one), joined by "; "; ""
// when none differs.
std::string changed_spec_plugins(const JournalHeader& was, const JournalHeader& now, const std::string& was_where,
                                 const std::string& now_where);

// A stretch of a journal that was skipped while reading (see "Damage" above).
struct JournalDamage {
  uint64_t offset = 0;  // byte offset of its first byte (where a frame should start)
  uint64_t length = 0;  // bytes up to the next frame that verifies
  std::string what;     // why the frame at `offset` was not accepted
};

struct RunRecord {
  size_t index = 0;
  int attempt = 1;
  std::string status;  // ok | event_cap | stagnation | error
  std::string error;
  std::string run_id;
  double seconds = 0;
  std::array<int, kTables> schema{-1, -1, -1, -1, -1, -1};
  std::array<std::string, kTables> rows;
};

struct JournalContents {
  JournalHeader header;
  bool has_header = false;
  std::map<std::pair<int, int>, std::string> schemas;  // (table, id) -> header line
  std::vector<RunRecord> records;                      // in file order
  uint64_t valid_end = 0;                              // bytes up to the last good record
  uint64_t file_size = 0;
  size_t header_bytes = 0;                            // the header line, with its newline
  std::vector<std::pair<uint64_t, uint64_t>> frames;  // (offset, length) of every accepted frame
  std::vector<JournalDamage> damage;                  // bad stretches followed by good frames
  size_t records_after_damage = 0;                    // accepted frames after the first damage
};

// One line: where the damage is, what is wrong, what was kept and what to do (`--repair`).
std::string describe_damage(const std::string& path, const JournalContents& jc);

// Reads a journal (throws InputError if it cannot be opened or the header is not a journal header).
JournalContents read_journal(const std::string& path);

std::string encode_schema(int table, int id, const std::string& header_line);
std::string encode_run(const RunRecord& r);
std::string frame(const std::string& payload);

// Append side: opens (creating with `header` if absent), checks the header, truncates a torn tail and
// holds an exclusive lock for the life of the object.
class JournalWriter {
 public:
  // Throws InputError when the file belongs to another campaign / shard, is locked by another process,
  // is a folder, or is damaged (see above) and `repair` is false. With `repair`, a damaged journal is
  // rewritten with only its good records (the original is kept as <path>.damaged) and `existing`
  // describes the repaired file.
  JournalWriter(const std::string& path, const JournalHeader& header, JournalContents& existing, bool repair = false);
  ~JournalWriter();
  JournalWriter(const JournalWriter&) = delete;
  JournalWriter& operator=(const JournalWriter&) = delete;
  // Writes the bytes and makes them durable (write + fdatasync).
  void append_sync(const std::string& bytes);
  const std::string& path() const { return path_; }
  // The torn tail cut off when the journal was opened: its byte offset and length (0: none).
  uint64_t cut_offset() const { return cut_offset_; }
  uint64_t cut_bytes() const { return cut_bytes_; }

 private:
  std::string path_;
  int fd_ = -1;
  uint64_t cut_offset_ = 0, cut_bytes_ = 0;
};

}  // namespace mrtb::campaign
