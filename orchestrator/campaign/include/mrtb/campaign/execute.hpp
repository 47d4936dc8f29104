#pragma once
// Executing a campaign (K runs at a time, journal with group commit, retries, progress) and merging shards.
#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "mrtb/campaign/campaign.hpp"
#include "mrtb/campaign/journal.hpp"
#include "mrtb/core/output_target.hpp"
#include "mrtb/orchestrator/machine_load.hpp"
#include "mrtb/orchestrator/runner.hpp"
#include "mrtb/orchestrator/signals.hpp"

namespace mrtb::campaign {

enum class ProgressMode { Auto, Bar, Lines, None };

struct Options {
  std::string out_dir;    // empty = campaign's output.dir (+ /shard-I-of-N when sharded)
  std::string transport;  // empty = campaign's transport
  int jobs = 0;           // 0 = campaign's jobs, else number of cores
  int retries = -1;       // -1 = campaign's retries
  int shard_i = 1, shard_n = 1;
  ProgressMode progress = ProgressMode::Auto;
  double progress_interval_s = 5.0;  // plain lines: at most this often (and at every 10 %)
  double commit_interval_s = 0.05;   // group commit: sync at least this often ...
  size_t commit_max_records = 512;   // ... or when this many records are waiting
  bool keep_work_dirs = false;       // keep per-run work folders of successful runs (DDS logs)
  bool repair_journal = false;       // a damaged journal: keep its good records and go on (else refuse)
  // Test hook / alternative runners: builds one runner per worker thread (default: make_runner(transport)).
  std::function<std::unique_ptr<TrialRunner>()> runner_factory;
  // Whether each worker runs its runs in a worker process (mrtb/orchestrator/worker_process.hpp), so that
  // a crash costs one run. Default: yes for the inproc transport without a runner_factory (a DDS run's
  // processes are isolated already).
  std::optional<bool> isolate_runs;
};

struct Failure {
  std::string run_id, status, error;
  int attempts = 0;
};

struct Result {
  std::string out_dir;
  size_t total = 0;           // runs in this campaign (or shard)
  size_t done_before = 0;     // finished runs found in the journal at start
  size_t ran = 0;             // runs finished in this session
  size_t attempts = 0;        // attempts made in this session
  size_t ok = 0, failed = 0;  // final status counts (when complete)
  bool complete = false;
  uint64_t journal_cut_bytes = 0;  // a torn journal tail cut off at the start (warned on stderr)
  bool interrupted = false;
  int signal = 0;
  double seconds = 0;
  std::vector<Failure> failures;
  // Real time: the final records' verdicts (when complete), the policy, the machine at start and end.
  RealtimeSummary realtime;
  std::string realtime_policy;
  MachineLoad load_start, load_end;
  int exit_code() const { return interrupted ? 128 + (signal ? signal : 2) : (failed ? 3 : 0); }
};

// The output folder rule of campaigns and merges (docs/campaigns.md): absent, an empty folder, or an
// earlier campaign or merge folder (its journal.mrtbj is a campaign journal); never one of `inputs` (the
// campaign and scenario files, the folders merged) nor a folder holding one.
OutputTarget campaign_folder_target(const std::string& option, const std::string& what, const std::string& dir,
                                    std::vector<std::string> inputs);

// Resolves the output folder for the options.
std::string output_dir_for(const Campaign& c, const Options& o);
// That folder as a target of campaign_folder_target (checked by run_campaign before anything is written).
OutputTarget campaign_output_target(const Campaign& c, const Options& o);

// Runs (or resumes) the campaign. Throws InputError for bad options or a journal of another campaign.
Result run_campaign(const Campaign& c, const Options& o);

// Cooperative stop: mrtb::request_stop / stop_requested (mrtb/orchestrator/signals.hpp), the one
// signal design of the program; a stop ends the runs in flight and leaves the journal synced.

// The combined tables from records (one final record per run, in matrix order) and the schemas
// they refer to. Byte-identical for the same runs whatever journal(s) they came from.
struct TableTexts {
  std::array<std::string, kTables> csv;
};
struct FinalRecord {
  const RunRecord* rec = nullptr;
  const std::map<std::pair<int, int>, std::string>* schemas = nullptr;
};
TableTexts build_tables(const std::vector<FinalRecord>& in_order);

// Progress of a campaign folder from its journal alone (for `--status`; safe while it runs).
struct Status {
  JournalHeader header;
  size_t finished = 0, ok = 0, failed_attempts = 0;
  std::string damage;  // describe_damage() of the journal; empty when it is sound
};
Status journal_status(const std::string& out_dir);

// `mrtb merge`: checks that the folders (finished shards, campaigns or earlier merges) belong to one
// campaign and cover its runs exactly once (with allow_partial: at most once), then writes the combined
// tables, a manifest and a journal (unsharded, every attempt of every covered run) into out_dir, so that
// the merged folder can itself be merged again or resumed with `mrtb campaign ... --out out_dir`.
// Throws InputError with a clear message.
void merge_shards(const std::vector<std::string>& shard_dirs, const std::string& out_dir,
                  std::string* summary = nullptr, bool allow_partial = false);

constexpr const char* kJournalFile = "journal.mrtbj";
constexpr const char* kResolvedFile = "campaign_resolved.yaml";
constexpr const char* kManifestFile = "manifest.yaml";

}  // namespace mrtb::campaign
