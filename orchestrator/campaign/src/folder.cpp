// A campaign output folder: the output-folder rule, the combined tables, the manifest entries a
// campaign and a merge share, and a folder's progress from its journal.
#include "folder.hpp"

#include "mrtb/core/csv.hpp"

#include <algorithm>
#include <filesystem>
#include <sstream>
#include <unordered_map>

#include "mrtb/core/format.hpp"
#include "mrtb/orchestrator/run_folder.hpp"

namespace mrtb::campaign {

namespace fs = std::filesystem;

std::string output_dir_for(const Campaign& c, const Options& o) {
  if (!o.out_dir.empty()) return o.out_dir;
  if (o.shard_n > 1)
    return (fs::path(c.output_dir) / ("shard-" + std::to_string(o.shard_i) + "-of-" + std::to_string(o.shard_n)))
        .string();
  return c.output_dir;
}

namespace {

// An earlier campaign or merge folder: it has a journal (not a link). Whether that is a campaign
// journal, and this campaign's, the journal's reader decides before anything is written, naming what
// is wrong with it.
std::string why_not_campaign_folder(const fs::path& dir) {
  std::error_code ec;
  const auto st = fs::symlink_status(dir / kJournalFile, ec);
  if (fs::exists(st) && !fs::is_symlink(st)) return "";
  return std::string("it is a folder that is not empty and not a campaign output folder (") +
         (fs::exists(st) ? std::string("its ") + kJournalFile + " is a symbolic link"
                         : "no " + std::string(kJournalFile)) +
         "); refusing to write into it (choose another folder, or empty it)";
}

}  // namespace

OutputTarget campaign_folder_target(const std::string& option, const std::string& what, const std::string& dir,
                                    std::vector<std::string> inputs) {
  OutputTarget t;
  t.option = option;
  t.what = what;
  t.path = dir;
  t.inputs = std::move(inputs);
  t.earlier = [](const fs::path& f, bool) { return why_not_campaign_folder(f); };
  return t;
}

OutputTarget campaign_output_target(const Campaign& c, const Options& o) {
  std::vector<std::string> inputs{c.source_file};
  for (auto& set : c.sets)
    if (!set.generated) inputs.push_back(set.path);
  return campaign_folder_target(o.out_dir.empty() ? c.source_file + ": key 'output.dir'" : std::string("--out"),
                                "campaign output folder", output_dir_for(c, o), inputs);
}

TableTexts build_tables(const std::vector<FinalRecord>& recs) {
  TableTexts out;
  for (int t = 0; t < kTables; ++t) {
    // Distinct schemas in order of first use.
    std::vector<const std::string*> order;
    std::unordered_map<std::string, size_t> pos;
    std::vector<size_t> sch_of(recs.size(), size_t(-1));
    size_t bytes = 0;
    for (size_t i = 0; i < recs.size(); ++i) {
      int sid = recs[i].rec->schema[size_t(t)];
      if (sid < 0) continue;
      const std::string& line = recs[i].schemas->at({t, sid});
      auto it = pos.find(line);
      if (it == pos.end()) {
        it = pos.emplace(line, order.size()).first;
        order.push_back(&it->first);
      }
      sch_of[i] = it->second;
      bytes += recs[i].rec->rows[size_t(t)].size();
    }
    std::string& csv = out.csv[size_t(t)];
    if (order.empty()) {
      csv = "\n";
      continue;
    }
    if (order.size() == 1) {
      csv.reserve(order[0]->size() + 1 + bytes);
      csv += *order[0];
      csv += '\n';
      for (size_t i = 0; i < recs.size(); ++i)
        if (sch_of[i] != size_t(-1)) csv += recs[i].rec->rows[size_t(t)];
      continue;
    }
    // Union of columns in first-seen order (what Table::add_row does), rows padded with empty fields.
    std::vector<std::string> cols;
    std::vector<std::vector<size_t>> map(order.size());
    for (size_t s = 0; s < order.size(); ++s) {
      for (auto& col : split_csv_line(*order[s])) {
        auto it = std::find(cols.begin(), cols.end(), col);
        size_t k = size_t(it - cols.begin());
        if (it == cols.end()) cols.push_back(col);
        map[s].push_back(k);
      }
    }
    for (size_t k = 0; k < cols.size(); ++k) csv += (k ? "," : "") + csv_quote(cols[k]);
    csv += '\n';
    for (size_t i = 0; i < recs.size(); ++i) {
      if (sch_of[i] == size_t(-1)) continue;
      const auto& m = map[sch_of[i]];
      std::istringstream rows(recs[i].rec->rows[size_t(t)]);
      std::vector<std::string> rec;
      std::size_t line = 0;
      while (read_csv_record(rows, rec, line)) {
        std::vector<std::string> vals(cols.size());
        for (size_t f = 0; f < rec.size() && f < m.size(); ++f) vals[m[f]] = std::move(rec[f]);
        for (size_t k = 0; k < vals.size(); ++k) {
          if (k) csv += ',';
          csv += csv_quote(vals[k]);
        }
        csv += '\n';
      }
    }
  }
  return out;
}

// Final record per run index: the last record of that index.
std::vector<const RunRecord*> last_records(const JournalContents& jc, size_t total) {
  std::vector<const RunRecord*> last(total, nullptr);
  for (auto& r : jc.records)
    if (r.index < total) last[r.index] = &r;
  return last;
}

// What built and ran a manifest's folder: mrtb version, git commit, Cyclone DDS version, host.
void emit_provenance(YAML::Emitter& m) {
  m << YAML::Key << "mrtb_version" << YAML::Value << mrtb_version();
  m << YAML::Key << "git_commit" << YAML::Value << mrtb_git_commit();
  m << YAML::Key << "cyclonedds_version" << YAML::Value << cyclonedds_version();
  m << YAML::Key << "host" << YAML::Value << host_name();
}

void emit_failures(YAML::Emitter& m, const std::vector<Failure>& failures) {
  m << YAML::Key << "failures" << YAML::Value << YAML::BeginSeq;
  for (auto& f : failures) {
    m << YAML::BeginMap << YAML::Key << "run_id" << YAML::Value << f.run_id << YAML::Key << "status" << YAML::Value
      << f.status << YAML::Key << "attempts" << YAML::Value << f.attempts << YAML::Key << "error" << YAML::Value
      << f.error << YAML::EndMap;
  }
  m << YAML::EndSeq;
}

// As write_tables: every table, except drop_trace.csv when it has no rows.
std::vector<std::string> write_tables_texts(const TableTexts& tt, const std::string& dir) {
  std::vector<std::string> names;
  for (int t = 0; t < kTables; ++t) {
    if (t == kTables - 1 && tt.csv[size_t(t)] == "\n") continue;  // drop_trace without rows
    write_file_atomic((fs::path(dir) / kTableFiles[t]).string(), tt.csv[size_t(t)]);
    names.push_back(kTableFiles[t]);
  }
  return names;
}

// The real-time verdicts of final records, from their trial_summary row's realtime / realtime_reason.
RealtimeSummary realtime_summary_of(const std::vector<FinalRecord>& order) {
  RealtimeSummary s;
  for (auto& fr : order) {
    const RunRecord& r = *fr.rec;
    if (r.schema[0] < 0) continue;
    auto hit = fr.schemas->find({0, r.schema[0]});
    if (hit == fr.schemas->end()) continue;
    std::istringstream hs(hit->second), rs(r.rows[0]);
    std::vector<std::string> cols, vals;
    std::size_t line = 0;
    if (!read_csv_record(hs, cols, line) || !read_csv_record(rs, vals, line)) continue;
    auto col = [&](const char* name) -> std::string {
      auto it = std::find(cols.begin(), cols.end(), name);
      const size_t k = size_t(it - cols.begin());
      return it == cols.end() || k >= vals.size() ? std::string() : vals[k];
    };
    s.add(r.run_id, col("realtime"), col("realtime_reason"));
  }
  return s;
}

// A manifest's `realtime:` entry (only when real-time runs are among its final records).
void emit_realtime(YAML::Emitter& m, const std::string& policy, const RealtimeSummary& rt) {
  if (rt.trials == 0) return;
  m << YAML::Key << "realtime" << YAML::Value << YAML::BeginMap;
  m << YAML::Key << "policy" << YAML::Value << policy;
  m << YAML::Key << "trials" << YAML::Value << rt.trials;
  m << YAML::Key << "held" << YAML::Value << rt.held;
  m << YAML::Key << "missed" << YAML::Value << rt.trials - rt.held;
  m << YAML::Key << "missed_on" << YAML::Value << YAML::BeginMap;
  for (auto& [name, n] : rt.missed_on) m << YAML::Key << name << YAML::Value << n;
  m << YAML::EndMap;
  m << YAML::Key << "worst" << YAML::Value << YAML::DoubleQuoted << rt.worst;
  m << YAML::EndMap;
}

size_t attempts_of(const std::vector<int>& natt) {
  size_t n = 0;
  for (int v : natt) n += size_t(v);
  return n;
}

// A whole journal: the header, then for each record (in the given order) the schemas it uses (renumbered
// per table in order of first use, one record per distinct header line) and the record itself.
std::string journal_text_of(const JournalHeader& h, const std::vector<FinalRecord>& recs) {
  std::string out = h.line();
  std::array<std::unordered_map<std::string, int>, kTables> ids;
  for (auto& fr : recs) {
    RunRecord r = *fr.rec;
    for (int t = 0; t < kTables; ++t) {
      int& sid = r.schema[size_t(t)];
      if (sid < 0) continue;
      const std::string& line = fr.schemas->at({t, sid});
      auto it = ids[size_t(t)].find(line);
      if (it == ids[size_t(t)].end()) {
        it = ids[size_t(t)].emplace(line, int(ids[size_t(t)].size())).first;
        out += encode_schema(t, it->second, line);
      }
      sid = it->second;
    }
    out += encode_run(r);
  }
  return out;
}

Status journal_status(const std::string& out_dir) {
  fs::path p = fs::path(out_dir) / kJournalFile;
  if (!fs::exists(p))
    throw InputError(out_dir + ": no " + kJournalFile + " (not a campaign output folder, or not started)");
  JournalContents jc = read_journal(p.string());
  Status s;
  s.header = jc.header;
  s.damage = describe_damage(p.string(), jc);
  std::vector<char> ok(jc.header.total, 0), seen(jc.header.total, 0);
  for (auto& r : jc.records) {
    if (r.index >= jc.header.total) continue;
    seen[r.index] = 1;
    if (r.status == "ok")
      ok[r.index] = 1;
    else
      ++s.failed_attempts;
  }
  for (size_t i = 0; i < ok.size(); ++i) {
    s.finished += seen[i];
    s.ok += ok[i];
  }
  return s;
}

void write_campaign_manifest(const Campaign& c, const Options& o, const Result& res, const ManifestRun& run,
                             const std::string& out) {
  const std::string& transport = run.transport;
  const int jobs = run.jobs, retries = run.retries;
  const std::string& started_at = run.started_at;
  const size_t total_attempts = run.total_attempts;
  const std::vector<std::string>& table_names = run.table_names;
  YAML::Emitter m;
  m << YAML::BeginMap;
  m << YAML::Key << "campaign" << YAML::Value << c.name;
  m << YAML::Key << "campaign_file" << YAML::Value << fs::absolute(c.source_file).lexically_normal().string();
  m << YAML::Key << "fingerprint" << YAML::Value << c.fingerprint;
  m << YAML::Key << "complete" << YAML::Value << true;
  emit_provenance(m);
  if (!c.plugin_path.empty()) emit_allocator_plugin(m, c.plugin_path, c.sets.front().cfg.allocator.params);
  m << YAML::Key << "transport" << YAML::Value << transport;
  m << YAML::Key << "jobs" << YAML::Value << jobs;
  m << YAML::Key << "retries" << YAML::Value << retries;
  m << YAML::Key << "shard" << YAML::Value << (std::to_string(o.shard_i) + "/" + std::to_string(o.shard_n));
  m << YAML::Key << "started" << YAML::Value << started_at;
  m << YAML::Key << "finished" << YAML::Value << now_iso8601();
  m << YAML::Key << "seeds" << YAML::Value << YAML::BeginMap;
  m << YAML::Key << "bases" << YAML::Value << YAML::Flow << c.seeds;
  m << YAML::Key << "mode" << YAML::Value
    << (c.sets.front().cfg.seed.mode == SeedMode::PerTrial ? "per_trial (seed = base + trial_id)"
                                                           : "run_trials (seed = base + 1009 trial_id)");
  m << YAML::EndMap;
  m << YAML::Key << "counts" << YAML::Value << YAML::BeginMap;
  m << YAML::Key << "runs" << YAML::Value << res.total;
  m << YAML::Key << "ok" << YAML::Value << res.ok;
  m << YAML::Key << "failed" << YAML::Value << res.failed;
  m << YAML::Key << "attempts" << YAML::Value << total_attempts;
  m << YAML::Key << "from_earlier_sessions" << YAML::Value << res.done_before;
  m << YAML::Key << "ran_this_session" << YAML::Value << res.ran;
  m << YAML::Key << "attempts_this_session" << YAML::Value << res.attempts;
  m << YAML::EndMap;
  m << YAML::Key << "session_seconds" << YAML::Value << res.seconds;
  emit_machine(m, res.load_start, res.load_end);
  emit_realtime(m, res.realtime_policy, res.realtime);
  emit_failures(m, res.failures);
  m << YAML::Key << "tables" << YAML::Value << YAML::Flow << table_names;
  m << YAML::Key << "resolved" << YAML::Value << YAML::Load(c.resolved);
  m << YAML::EndMap;
  write_file_atomic((fs::path(out) / kManifestFile).string(), std::string(m.c_str()) + "\n");
}

}  // namespace mrtb::campaign
