#pragma once
// Internal to the campaign library: what a campaign run (execute.cpp) and a merge (merge.cpp) both
// write into an output folder (folder.cpp).
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "mrtb/campaign/execute.hpp"

namespace mrtb::campaign {

// Final record per run index: the last record of that index.
std::vector<const RunRecord*> last_records(const JournalContents& jc, size_t total);
// What built and ran a manifest's folder: mrtb version, git commit, Cyclone DDS version, host.
void emit_provenance(YAML::Emitter& m);
// A manifest's `failures:` list.
void emit_failures(YAML::Emitter& m, const std::vector<Failure>& failures);
// As write_tables: every table, except drop_trace.csv when it has no rows. Returns the file names.
std::vector<std::string> write_tables_texts(const TableTexts& tt, const std::string& dir);
// The real-time verdicts of final records, from their trial_summary row's realtime / realtime_reason.
RealtimeSummary realtime_summary_of(const std::vector<FinalRecord>& order);
// A manifest's `realtime:` entry (only when real-time runs are among its final records).
void emit_realtime(YAML::Emitter& m, const std::string& policy, const RealtimeSummary& rt);
// The sum of the attempt counts.
size_t attempts_of(const std::vector<int>& natt);
// A whole journal: the header, then for each record (in the given order) the schemas it uses (renumbered
// per table in order of first use, one record per distinct header line) and the record itself.
std::string journal_text_of(const JournalHeader& h, const std::vector<FinalRecord>& recs);

// The manifest of a complete campaign (or shard) folder: provenance, counts, failures, tables.
struct ManifestRun {
  const std::string& transport;
  int jobs, retries;
  const std::string& started_at;
  size_t total_attempts;
  const std::vector<std::string>& table_names;
};
void write_campaign_manifest(const Campaign& c, const Options& o, const Result& res, const ManifestRun& run,
                             const std::string& out);

}  // namespace mrtb::campaign
