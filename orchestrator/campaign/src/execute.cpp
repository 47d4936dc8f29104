#include "mrtb/campaign/execute.hpp"

#include "progress.hpp"

#include "mrtb/core/csv.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <thread>
#include <unordered_map>

#include "mrtb/core/errors.hpp"
#include "mrtb/core/format.hpp"
#include "mrtb/orchestrator/run_folder.hpp"
#include "mrtb/orchestrator/runner.hpp"
#include "mrtb/orchestrator/worker_process.hpp"
#include "mrtb/robot/allocator.hpp"
#include "mrtb/sim/event_log.hpp"
#include "mrtb/sim/tables.hpp"

namespace mrtb::campaign {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

struct QueueItem {
  std::string bytes;
  bool is_run = false;
  size_t index = 0;
  bool final = false;
  bool ok = false;
};

}  // namespace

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

namespace {

// One attempt of a run as the journal records it: what a worker (a thread, or a worker process)
// computes, filed by the campaign process.
struct Attempt {
  std::string status, error;
  double seconds = 0;
  std::array<std::string, kTables> headers, rows;  // headers[t] empty: table t has no rows
};

// The attempt's rows from its outcome (completed for the tables, with the run's factor columns).
Attempt attempt_of(TrialOutcome& outc, const TrialSpec& spec, const RunMeta& meta, double seconds) {
  complete_outcome(outc, spec);
  TrialTables tabs;
  append_trial(tabs, spec, outc, meta);
  Attempt a;
  a.status = status_name(outc.status);
  a.error = outc.error;
  a.seconds = seconds;
  const auto tl = tabs.all();
  static_assert(kTables == tl.size(), "one journal table per table of TrialTables");
  std::ostringstream ss;
  for (int t = 0; t < kTables; ++t) {
    if (tl[t]->size() == 0) continue;
    ss.str("");
    ss.clear();
    tl[t]->write_csv(ss);
    std::string text = ss.str();
    const auto nl = text.find('\n');
    a.headers[size_t(t)] = text.substr(0, nl);
    a.rows[size_t(t)] = text.substr(nl + 1);
  }
  return a;
}

// An Attempt as bytes (a worker process's reply), in the journal's field encoding.
std::string encode_attempt(const Attempt& a) {
  std::string out;
  char sec[32];
  std::snprintf(sec, sizeof sec, "%.6f", a.seconds);
  put_field(out, a.status);
  put_field(out, a.error);
  put_field(out, sec);
  for (int t = 0; t < kTables; ++t) {
    put_field(out, a.headers[size_t(t)]);
    put_field(out, a.rows[size_t(t)]);
  }
  return out;
}

// The Attempts of a reply (encode_attempt's, concatenated).
std::vector<Attempt> decode_attempts(const std::string& s) {
  std::vector<Attempt> out;
  const char* p = s.data();
  const char* end = p + s.size();
  while (p != end) {
    Attempt a;
    std::string sec;
    bool ok = get_field(p, end, a.status) && get_field(p, end, a.error) && get_field(p, end, sec);
    for (int t = 0; ok && t < kTables; ++t)
      ok = get_field(p, end, a.headers[size_t(t)]) && get_field(p, end, a.rows[size_t(t)]);
    if (!ok) throw std::runtime_error("a worker process's reply is malformed");
    a.seconds = std::atof(sec.c_str());
    out.push_back(std::move(a));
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

// The manifest of a complete campaign (or shard) folder: provenance, counts, failures, tables.
struct ManifestRun {
  const std::string& transport;
  int jobs, retries;
  const std::string& started_at;
  size_t total_attempts;
  const std::vector<std::string>& table_names;
};

void write_manifest(const Campaign& c, const Options& o, const Result& res, const ManifestRun& run,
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

}  // namespace

Result run_campaign(const Campaign& c, const Options& o) {
  const auto t_start = Clock::now();
  const std::string started_at = now_iso8601();
  Result res;
  res.load_start = machine_load();
  res.realtime_policy = realtime_policy_name(c.sets.front().cfg.testbed.realtime_policy);
  if (o.shard_n < 1 || o.shard_i < 1 || o.shard_i > o.shard_n)
    throw InputError("--shard: must be I/N with 1 <= I <= N (got " + std::to_string(o.shard_i) + "/" +
                     std::to_string(o.shard_n) + ")");
  const std::string transport = o.transport.empty() ? c.transport : o.transport;
  if (const std::string e = transport_error(transport); !e.empty()) throw InputError("--transport: " + e);
  if (transport != "dds")
    for (auto& k : c.clocks)
      if (k.clock == "realtime")
        throw InputError(c.source_file + ": key 'factors.clocks': level '" + k.name +
                         "' needs the dds transport (robots are processes on their own clocks), not " + transport);
  if (o.jobs < 0 || o.jobs > kMaxJobs)
    throw InputError("--jobs: must be in [0, " + std::to_string(kMaxJobs) + "] (0 = number of cores; got " +
                     std::to_string(o.jobs) + ")");
  if (o.retries > kMaxRetries)
    throw InputError("--retries: must be in [0, " + std::to_string(kMaxRetries) + "] (got " +
                     std::to_string(o.retries) + ")");
  const int cores = int(std::clamp(std::thread::hardware_concurrency(), 1u, unsigned(kMaxJobs)));
  int jobs = o.jobs > 0 ? o.jobs : (c.jobs > 0 ? c.jobs : cores);
  const int retries = o.retries >= 0 ? o.retries : c.retries;
  const std::string out = fs::absolute(output_dir_for(c, o)).lexically_normal().string();
  res.out_dir = out;

  // One runner per worker, built before anything is written (an unavailable transport fails here).
  std::vector<std::unique_ptr<TrialRunner>> runners;
  for (int w = 0; w < jobs; ++w) {
    try {
      runners.push_back(o.runner_factory ? o.runner_factory() : make_runner(transport));
    } catch (const std::invalid_argument& e) {
      throw InputError(std::string(e.what()) + (transport == "dds" ? " (use --transport inproc)" : ""));
    }
  }
  // What the machine must provide (testbed.hosts): every condition shares the base's testbed.
  if (!c.runs.empty()) runners.front()->preflight(run_config(c, c.runs.front()));

  check_writable(campaign_output_target(c, o));
  fs::create_directories(out);
  JournalHeader hdr{c.fingerprint, c.size(), o.shard_i, o.shard_n, c.name, c.plugin_sha256};
  JournalContents existing;
  JournalWriter journal((fs::path(out) / kJournalFile).string(), hdr, existing, o.repair_journal);
  res.journal_cut_bytes = journal.cut_bytes();
  if (journal.cut_bytes() > 0)
    std::cerr << "mrtb campaign: warning: " << journal.path() << ": cut " << journal.cut_bytes()
              << " byte(s) of a torn last record at byte offset " << journal.cut_offset()
              << " (written when an earlier session ended; the run it held, if any, is run again)\n";
  write_file_atomic((fs::path(out) / kResolvedFile).string(), c.resolved);

  // What the journal already holds.
  std::vector<int> attempts(c.size(), 0);
  std::vector<char> done(c.size(), 0);
  for (auto& r : existing.records) {
    if (r.index >= c.size()) continue;
    ++attempts[r.index];
    if (r.status == "ok" || attempts[r.index] >= retries + 1)
      done[r.index] = 1;
    else
      done[r.index] = 0;
  }
  std::vector<size_t> pending;
  size_t in_shard_total = 0;
  for (size_t i = 0; i < c.size(); ++i) {
    if (!in_shard(i, o.shard_i, o.shard_n)) continue;
    ++in_shard_total;
    if (done[i])
      ++res.done_before;
    else
      pending.push_back(i);
  }
  res.total = in_shard_total;

  // Schema registry (seeded from the journal).
  std::mutex qmu;
  std::condition_variable qcv;
  std::vector<QueueItem> queue;
  std::array<std::unordered_map<std::string, int>, kTables> schema_ids;
  std::array<int, kTables> next_schema{};
  for (auto& [k, line] : existing.schemas) {
    schema_ids[size_t(k.first)].emplace(line, k.second);
    next_schema[size_t(k.first)] = std::max(next_schema[size_t(k.first)], k.second + 1);
  }
  existing.records.clear();

  std::atomic<size_t> next{0}, synced_final{0}, synced_attempts{0}, failed_final{0}, in_flight_workers{0};
  std::atomic<bool> writer_quit{false};
  std::exception_ptr writer_error, worker_error;
  std::mutex err_mu;

  // One attempt of run `idx`: the trial and its tables (in a worker thread, or in a worker process).
  // testbed.realtime_policy: fail makes a missed trial a failed attempt (retried as any failed attempt);
  // retry makes it a failed attempt while retries are left, and keeps the last attempt flagged.
  auto execute = [&](TrialRunner& runner, size_t idx, int attempt, const std::string& work) {
    const Run& run = c.runs[idx];
    const RunConfig& rc = run_config(c, run);
    const TrialSpec spec = run_spec(c, run);
    const auto t0 = Clock::now();
    TrialOutcome outc;
    try {
      outc = runner.run(rc, spec, work);
    } catch (const std::exception& e) {
      outc = failed_outcome(spec, std::string("runner threw: ") + e.what());
    }
    if (rc.testbed.realtime_policy == RealtimePolicy::Fail)
      fail_missed_realtime(outc);
    else if (rc.testbed.realtime_policy == RealtimePolicy::Retry && attempt < retries + 1)
      fail_missed_realtime(outc, "testbed.realtime_policy: retry, attempt " + std::to_string(attempt) + " of " +
                                     std::to_string(retries + 1) + ", run again");
    return attempt_of(outc, spec, run_meta_for(c, run), since(t0));
  };
  // In-process runs execute in worker processes (one per job, reused): a crash of one run (a plugin's
  // segfault) is that run's failure, not the campaign's end. A worker process answers a batch of
  // attempts ("<run index> <attempt> <work folder>" lines) with their encoded Attempts: one message each way per
  // batch, and the next batch is queued before the job's thread files a reply, so the worker never
  // waits for it. Their fork servers are started here, before this process has other threads.
  const int nworkers = int(std::min<size_t>(size_t(jobs), std::max<size_t>(pending.size(), 1)));
  std::vector<std::unique_ptr<WorkerProcess>> procs;
  if (o.isolate_runs.value_or(transport == "inproc" && !o.runner_factory) && !pending.empty())
    for (int w = 0; w < nworkers; ++w) {
      TrialRunner& runner = *runners[size_t(w)];
      procs.push_back(std::make_unique<WorkerProcess>([&execute, &runner](const std::string& req) {
        std::string rep;
        std::istringstream lines(req);
        std::string line;
        while (std::getline(lines, line)) {
          const size_t sp = line.find(' '), sp2 = line.find(' ', sp + 1);
          rep += encode_attempt(execute(runner, std::stoull(line.substr(0, sp)),
                                        std::stoi(line.substr(sp + 1, sp2 - sp - 1)), line.substr(sp2 + 1)));
        }
        return rep;
      }));
      procs.back()->start();
    }

  std::thread writer([&] {
    std::vector<QueueItem> batch;
    std::string buf;
    auto last_sync = Clock::now();
    for (;;) {
      {
        std::unique_lock<std::mutex> lk(qmu);
        qcv.wait_for(lk, std::chrono::duration<double>(o.commit_interval_s),
                     [&] { return writer_quit.load() || queue.size() >= o.commit_max_records; });
        const bool due =
            since(last_sync) >= o.commit_interval_s || queue.size() >= o.commit_max_records || writer_quit.load();
        if (!due) continue;
        batch.swap(queue);
      }
      if (!batch.empty()) {
        buf.clear();
        for (auto& it : batch) buf += it.bytes;
        try {
          journal.append_sync(buf);
        } catch (...) {
          std::lock_guard<std::mutex> g(err_mu);
          writer_error = std::current_exception();
          request_stop(0);
          return;
        }
        for (auto& it : batch) {
          if (!it.is_run) continue;
          synced_attempts.fetch_add(1);
          if (it.final) {
            synced_final.fetch_add(1);
            if (!it.ok) failed_final.fetch_add(1);
          }
        }
        batch.clear();
      }
      last_sync = Clock::now();
      if (writer_quit.load()) {
        std::lock_guard<std::mutex> lk(qmu);
        if (queue.empty()) return;
      }
    }
  });

  auto worker = [&](int w) {
    TrialRunner& runner = *runners[size_t(w)];
    WorkerProcess* proc = procs.empty() ? nullptr : procs[size_t(w)].get();
    struct Job {
      size_t idx;
      int attempt;
      std::string work;
    };
    struct Batch {
      std::vector<Job> jobs;
      Clock::time_point t0;
    };
    std::deque<Batch> started;  // in order; with a worker process: submitted to it
    auto job_for = [&](size_t idx, int attempt) {
      Job j{idx, attempt, ""};
      if (transport != "inproc" || run_config(c, c.runs[idx]).records_events()) {
        const std::string name = std::to_string(idx) + "-a" + std::to_string(attempt);
        make_real_folders(out, fs::path("work") / name);
        j.work = (fs::path(out) / "work" / name).string();
      }
      return j;
    };
    auto start_batch = [&](std::vector<Job> jobs) {
      if (proc) {
        std::string req;
        for (auto& j : jobs) req += std::to_string(j.idx) + " " + std::to_string(j.attempt) + " " + j.work + "\n";
        proc->submit(std::move(req));
      }
      started.push_back(Batch{std::move(jobs), Clock::now()});
    };
    // Runs per batch (in a worker process: up to 8, fewer as the runs left get few, so that every job
    // keeps some) and batches started ahead.
    const size_t depth = proc ? 2 : 1;
    auto batch_size = [&]() -> size_t {
      if (!proc) return 1;
      const size_t taken = next.load(), left = pending.size() > taken ? pending.size() - taken : 0;
      return std::clamp<size_t>(left / (size_t(jobs) * 4), 1, 8);
    };
    // Files one attempt: the journal record, the event log and picture, the work folder; a failed
    // attempt with retries left is run again (returned).
    auto file = [&](const Job& job, Attempt a, bool keep_work) -> std::optional<Job> {
      const Run& run = c.runs[job.idx];
      const RunConfig& cfg = run_config(c, run);
      const bool ok = a.status == status_name(TrialStatus::Completed);
      if (!ok && stop_requested()) return std::nullopt;  // interrupted: not a failure; re-run on resume
      RunRecord rec;
      rec.index = job.idx;
      rec.attempt = job.attempt;
      rec.status = a.status;
      rec.error = a.error;
      rec.run_id = run.id;
      rec.seconds = a.seconds;
      rec.rows = std::move(a.rows);
      const bool final = ok || job.attempt >= retries + 1;
      {
        std::lock_guard<std::mutex> lk(qmu);
        for (int t = 0; t < kTables; ++t) {
          if (a.headers[size_t(t)].empty()) continue;
          auto& ids = schema_ids[size_t(t)];
          auto it = ids.find(a.headers[size_t(t)]);
          if (it == ids.end()) {
            int id = next_schema[size_t(t)]++;
            it = ids.emplace(a.headers[size_t(t)], id).first;
            queue.push_back({encode_schema(t, id, a.headers[size_t(t)]), false, 0, false, false});
          }
          rec.schema[size_t(t)] = it->second;
        }
      }
      QueueItem qi{encode_run(rec), true, job.idx, final, ok};
      bool wake;
      {
        std::lock_guard<std::mutex> lk(qmu);
        queue.push_back(std::move(qi));
        wake = queue.size() >= o.commit_max_records;
      }
      if (wake) qcv.notify_one();
      const std::string& work = job.work;
      const fs::path src = work.empty() ? fs::path() : fs::path(work) / kEventLogFile;  // the run's event log
      // output.plots: the run's picture, from its final attempt's log.
      if (cfg.plots && final && !work.empty() && fs::exists(src)) {
        const fs::path png = fs::path(out) / "plots" / (run.id + ".png");
        make_real_folders(out, fs::path("plots") / fs::path(run.id).parent_path());
        draw_trial_picture(src.string(), png.string());
      }
      // output.event_log: keep the run's log (all runs, or a failed run's final attempt).
      if (!work.empty() && (cfg.event_log == EventLogMode::On || (cfg.event_log == EventLogMode::Failed && !ok && final))) {
        const fs::path dst = fs::path(out) / "event_logs" / (run.id + ".csv");
        std::error_code ec;
        if (fs::exists(src, ec)) {
          make_real_folders(out, fs::path("event_logs") / fs::path(run.id).parent_path());
          fs::rename(src, dst, ec);
          if (ec) fs::copy_file(src, dst, fs::copy_options::overwrite_existing, ec);
        }
      }
      if (!work.empty() && (ok || transport == "inproc") && !keep_work && !o.keep_work_dirs) {
        std::error_code ec;
        fs::remove_all(work, ec);
      }
      if (final || stop_requested()) return std::nullopt;
      return job_for(job.idx, job.attempt + 1);
    };
    // The attempt of a run whose worker process died on it (or threw): a failure with how it died and,
    // when it wrote one, its fatal-signal report kept as work/<run>-a<attempt>/crash.log.
    auto died_on = [&](Job& job, const WorkerProcess::Reply& rep, Clock::time_point t0, bool& keep_work) {
      const std::string name = std::to_string(job.idx) + "-a" + std::to_string(job.attempt);
      if (job.work.empty()) job.work = (fs::path(out) / "work" / name).string();
      const std::string why = worker_failure(rep, job.work, "work/" + name);
      keep_work = !rep.report.empty();
      const TrialSpec spec = run_spec(c, c.runs[job.idx]);
      TrialOutcome failed = failed_outcome(spec, why);
      return attempt_of(failed, spec, run_meta_for(c, c.runs[job.idx]), since(t0));
    };
    try {
      for (;;) {
        while (started.size() < depth && !stop_requested()) {
          const size_t batch = batch_size();
          const size_t k = next.fetch_add(batch);
          if (k >= pending.size()) break;
          std::vector<Job> jobs;
          for (size_t i = k; i < std::min(pending.size(), k + batch); ++i)
            jobs.push_back(job_for(pending[i], attempts[pending[i]] + 1));
          start_batch(std::move(jobs));
        }
        if (started.empty()) break;
        Batch b = std::move(started.front());
        started.pop_front();
        std::vector<Attempt> as;
        bool keep_work = false;
        if (!proc) {
          as.push_back(execute(runner, b.jobs[0].idx, b.jobs[0].attempt, b.jobs[0].work));
        } else {
          const WorkerProcess::Reply rep = proc->collect();
          if (rep.ok) {
            as = decode_attempts(rep.data);
            if (as.size() != b.jobs.size()) throw std::runtime_error("a worker process's reply is malformed");
          } else if (b.jobs.size() > 1) {
            // Which run it died on is not known: run the batch's runs again one by one (they are
            // deterministic; the one that crashes is that run's failure).
            for (auto& j : b.jobs) start_batch({j});
            continue;
          } else {
            as.push_back(died_on(b.jobs[0], rep, b.t0, keep_work));
          }
        }
        std::vector<Job> retry;
        for (size_t i = 0; i < b.jobs.size(); ++i)
          if (auto r = file(b.jobs[i], std::move(as[i]), keep_work)) retry.push_back(std::move(*r));
        for (auto& r : retry) start_batch({std::move(r)});  // retries, after the batches queued
      }
    } catch (...) {
      std::lock_guard<std::mutex> g(err_mu);
      if (!worker_error) worker_error = std::current_exception();
      request_stop(0);
    }
    if (proc) procs[size_t(w)].reset();  // its worker process and fork server end
    in_flight_workers.fetch_sub(1);
  };

  ProgressDisplay progress(o.progress, c.name, res.total, res.done_before, o.progress_interval_s);

  in_flight_workers.store(size_t(nworkers));
  std::vector<std::thread> workers;
  for (int w = 0; w < nworkers; ++w) workers.emplace_back(worker, w);
  while (in_flight_workers.load() > 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(progress.mode() == ProgressMode::Bar ? 200 : 100));
    progress.update(synced_final.load(), failed_final.load(), false);
  }
  for (auto& t : workers) t.join();
  {
    std::lock_guard<std::mutex> lk(qmu);
    writer_quit.store(true);
  }
  qcv.notify_one();
  writer.join();
  progress.update(synced_final.load(), failed_final.load(), true);
  if (writer_error) std::rethrow_exception(writer_error);
  if (worker_error) std::rethrow_exception(worker_error);
  res.ran = synced_final.load();
  res.attempts = synced_attempts.load();
  res.signal = stop_signal();
  res.interrupted = res.signal != 0;

  // From the journal alone: final records, tables and manifest.
  JournalContents jc = read_journal((fs::path(out) / kJournalFile).string());
  std::vector<int> natt(c.size(), 0);
  for (auto& r : jc.records)
    if (r.index < c.size()) ++natt[r.index];
  auto last = last_records(jc, c.size());
  std::vector<FinalRecord> order;
  bool complete = true;
  for (size_t i = 0; i < c.size(); ++i) {
    if (!in_shard(i, o.shard_i, o.shard_n)) continue;
    const RunRecord* r = last[i];
    if (!r || (r->status != "ok" && natt[i] < retries + 1)) {
      complete = false;
      continue;
    }
    order.push_back({r, &jc.schemas});
    if (r->status == "ok")
      ++res.ok;
    else {
      ++res.failed;
      res.failures.push_back({r->run_id, r->status, r->error, natt[i]});
    }
  }
  res.complete = complete;
  if (complete) res.interrupted = false;
  res.realtime = realtime_summary_of(order);
  res.load_end = machine_load();
  res.seconds = since(t_start);
  if (!complete) return res;

  TableTexts tt = build_tables(order);
  const std::vector<std::string> table_names = write_tables_texts(tt, out);
  size_t total_attempts = 0;
  for (size_t i = 0; i < c.size(); ++i) total_attempts += size_t(natt[i]);
  write_manifest(c, o, res, ManifestRun{transport, jobs, retries, started_at, total_attempts, table_names}, out);
  if (res.failed == 0 && !o.keep_work_dirs) {
    std::error_code ec;
    fs::remove(fs::path(out) / "work", ec);  // only when empty
  }
  return res;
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

void merge_shards(const std::vector<std::string>& dirs, const std::string& out_dir, std::string* summary,
                  bool allow_partial) {
  if (dirs.empty()) throw InputError("merge: no shard folders given");
  // Never into a foreign folder (absent, empty, or an earlier merge or campaign folder, whose journal the
  // checks below protect), nor into or above one of the folders being merged.
  const std::string out_abs = fs::absolute(out_dir).lexically_normal().string();
  check_writable(campaign_folder_target("merge: --out", "merge output folder", out_dir, dirs));
  struct Shard {
    std::string dir;
    JournalContents jc;
    YAML::Node manifest;
  };
  std::vector<Shard> shards;
  std::set<std::string> seen_dirs;
  for (auto& d : dirs) {
    std::string abs = fs::absolute(d).lexically_normal().string();
    if (!seen_dirs.insert(abs).second) throw InputError("merge: shard folder " + d + " is given twice");
    fs::path jp = fs::path(d) / kJournalFile, mp = fs::path(d) / kManifestFile;
    if (!fs::exists(jp))
      throw InputError("merge: " + d + ": no " + kJournalFile + " (not a campaign output folder" +
                       (fs::exists(mp) ? std::string(", or merged by an mrtb older than merge journals: merge its "
                                                     "shards again")
                                       : std::string()) +
                       ")");
    Shard s{d, read_journal(jp.string()), {}};
    if (!s.jc.damage.empty())
      throw InputError("merge: " + describe_damage(jp.string(), s.jc) + " (repair it in the shard's folder first)");
    if (!fs::exists(mp))
      throw InputError("merge: " + d + ": the shard is not finished (no " + kManifestFile +
                       "); run it to completion first (running the same command again resumes it)");
    try {
      s.manifest = YAML::LoadFile(mp.string());
    } catch (const YAML::Exception& e) {
      throw InputError("merge: " + mp.string() + ": " + e.what());
    }
    auto flag = [&](const char* k) {
      try {
        return s.manifest[k] && s.manifest[k].as<bool>();
      } catch (const YAML::Exception&) {
        return false;
      }
    };
    // A finished shard or campaign (complete), or a partial merge (every run it holds is final).
    if (!flag("complete") && !flag("partial")) throw InputError("merge: " + d + ": the shard is not finished");
    // The manifest is written when the folder is finished; a journal that has grown since (the folder
    // was resumed, e.g. with more retries, and has not finished again) may hold non-final attempts.
    size_t recs = 0;
    for (auto& r : s.jc.records) recs += r.index < s.jc.header.total;
    size_t counted = size_t(-1);
    try {
      if (s.manifest["counts"] && s.manifest["counts"]["attempts"])
        counted = s.manifest["counts"]["attempts"].as<size_t>();
    } catch (const YAML::Exception&) {}
    if (counted != recs)
      throw InputError("merge: " + d + ": the journal holds " + std::to_string(recs) + " attempts but " +
                       kManifestFile + " counts " +
                       (counted == size_t(-1) ? std::string("none") : std::to_string(counted)) +
                       ": the folder was resumed after it finished and is not finished again; run it to completion "
                       "first");
    shards.push_back(std::move(s));
  }
  const auto& h0 = shards[0].jc.header;
  for (auto& s : shards) {
    const auto& h = s.jc.header;
    if (h.plugin_sha256 != h0.plugin_sha256)
      throw InputError("merge: " + s.dir + " was run with the allocator plugin of sha256 " +
                       (h.plugin_sha256.empty() ? std::string("(none recorded)") : h.plugin_sha256) + ", " +
                       shards[0].dir + " with sha256 " +
                       (h0.plugin_sha256.empty() ? std::string("(none recorded)") : h0.plugin_sha256) +
                       "; refusing to mix two builds of the plugin");
    if (h.fingerprint != h0.fingerprint || h.total != h0.total)
      throw InputError("merge: " + s.dir + " belongs to a different campaign ('" + h.campaign + "', fingerprint " +
                       h.fingerprint + ") than " + shards[0].dir + " ('" + h0.campaign + "', fingerprint " +
                       h0.fingerprint + "); refusing to mix them");
  }
  const size_t total = h0.total;
  std::vector<const RunRecord*> final(total, nullptr);
  std::vector<const Shard*> owner(total, nullptr);
  std::vector<int> natt(total, 0);
  for (auto& s : shards) {
    auto last = last_records(s.jc, total);
    std::vector<int> n(total, 0);
    for (auto& r : s.jc.records)
      if (r.index < total) ++n[r.index];
    for (size_t i = 0; i < total; ++i) {
      if (!last[i]) continue;
      if (owner[i])
        throw InputError("merge: run " + last[i]->run_id + " (index " + std::to_string(i) + ") is in both " +
                         owner[i]->dir + " and " + s.dir + ": overlapping shards");
      owner[i] = &s;
      final[i] = last[i];
      natt[i] = n[i];
    }
  }
  std::vector<size_t> missing;
  for (size_t i = 0; i < total; ++i)
    if (!final[i]) missing.push_back(i);
  if (!missing.empty() && !allow_partial) {
    std::ostringstream msg;
    msg << "merge: " << missing.size() << " of " << total << " runs of campaign '" << h0.campaign
        << "' are in none of the given shards (run index";
    for (size_t k = 0; k < missing.size() && k < 5; ++k) {
      msg << (k ? ", " : " ") << missing[k];
      if (h0.shard_n > 1) msg << " [shard " << (missing[k] % size_t(h0.shard_n) + 1) << "/" << h0.shard_n << "]";
    }
    if (missing.size() > 5) msg << ", ...";
    msg << "); pass every shard's output folder (or --partial for a merge of some of them)";
    throw InputError(msg.str());
  }
  const bool complete = missing.empty();
  const size_t covered = total - missing.size();
  std::vector<FinalRecord> order;
  order.reserve(covered);
  Result res;
  for (size_t i = 0; i < total; ++i) {
    if (!final[i]) continue;
    order.push_back({final[i], &owner[i]->jc.schemas});
    if (final[i]->status == "ok")
      ++res.ok;
    else {
      ++res.failed;
      res.failures.push_back({final[i]->run_id, final[i]->status, final[i]->error, natt[i]});
    }
  }
  // The merged folder's own journal: an unsharded (1/1) journal of the same campaign holding every
  // attempt of every covered run, so that the folder can be merged again, resumed by `mrtb campaign`
  // (a partial merge then runs the missing runs) and watched with --status.
  JournalHeader mh{h0.fingerprint, total, 1, 1, h0.campaign, h0.plugin_sha256};
  std::vector<FinalRecord> every;
  every.reserve(attempts_of(natt));
  for (size_t i = 0; i < total; ++i) {
    if (!owner[i]) continue;
    for (auto& r : owner[i]->jc.records)
      if (r.index == i) every.push_back({&r, &owner[i]->jc.schemas});
  }
  const std::string journal_text = journal_text_of(mh, every);
  check_writable(campaign_folder_target("merge: --out", "merge output folder", out_dir, dirs));  // again, just before
  fs::create_directories(out_dir);
  const fs::path out_journal = fs::path(out_dir) / kJournalFile;
  struct Fd {
    int fd = -1;
    ~Fd() {
      if (fd >= 0) ::close(fd);
    }
  } lock;  // held (flock) on the journal being replaced until the new one is in place
  if (fs::exists(out_journal)) {
    // Replacing a journal must not lose runs: it must hold only runs the inputs hold too (a merge run
    // again), and no campaign process may be writing it.
    lock.fd = ::open(out_journal.c_str(), O_RDONLY | O_CLOEXEC);
    if (lock.fd >= 0 && ::flock(lock.fd, LOCK_EX | LOCK_NB) != 0)
      throw InputError("merge: " + out_journal.string() + " is in use by a running campaign process");
    JournalContents old;
    try {
      old = read_journal(out_journal.string());
    } catch (const InputError&) {
      throw InputError("merge: " + out_dir + " holds a " + kJournalFile +
                       " that is not a campaign journal; use an empty output folder");
    }
    std::string lost;
    if (old.header.fingerprint != h0.fingerprint)
      lost = "it belongs to campaign '" + old.header.campaign + "'";
    else
      for (auto& r : old.records)
        if (r.index >= total || !owner[r.index]) {
          lost = "run " + r.run_id + " is in it and in none of the given folders";
          break;
        }
    if (!lost.empty())
      throw InputError("merge: " + out_dir + " already holds a campaign journal that this merge would replace (" +
                       lost + "); use another output folder");
  }
  TableTexts tt = build_tables(order);
  const std::vector<std::string> table_names = write_tables_texts(tt, out_dir);
  std::string resolved;
  {
    std::ifstream f(fs::path(shards[0].dir) / kResolvedFile, std::ios::binary);
    resolved.assign((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    if (!resolved.empty()) write_file_atomic((fs::path(out_dir) / kResolvedFile).string(), resolved);
  }
  std::string started, finished;
  const size_t attempts = attempts_of(natt);
  YAML::Emitter m;
  m << YAML::BeginMap;
  m << YAML::Key << "campaign" << YAML::Value << h0.campaign;
  auto s0 = shards[0].manifest;
  if (s0["campaign_file"]) m << YAML::Key << "campaign_file" << YAML::Value << s0["campaign_file"].as<std::string>();
  m << YAML::Key << "fingerprint" << YAML::Value << h0.fingerprint;
  m << YAML::Key << "complete" << YAML::Value << complete;
  if (!complete) {
    m << YAML::Key << "partial" << YAML::Value << true;
    m << YAML::Key << "missing_runs" << YAML::Value << missing.size();
  }
  m << YAML::Key << "merged_at" << YAML::Value << now_iso8601();
  emit_provenance(m);
  if (s0["allocator_plugin"]) m << YAML::Key << "allocator_plugin" << YAML::Value << s0["allocator_plugin"];
  // Provenance: the shards behind each input (a merged input contributes its own shard list).
  m << YAML::Key << "shards" << YAML::Value << YAML::BeginSeq;
  auto emit_shard = [&](const YAML::Node& man, const std::string& dir) {
    m << YAML::BeginMap << YAML::Key << "dir" << YAML::Value << dir;
    for (const char* k : {"shard", "host", "transport", "git_commit", "started", "finished"})
      if (man[k]) m << YAML::Key << k << YAML::Value << man[k].as<std::string>();
    if (man["machine"]) m << YAML::Key << "machine" << YAML::Value << man["machine"];  // its flow style kept
    m << YAML::EndMap;
  };
  for (auto& s : shards) {
    const std::string dir = fs::absolute(s.dir).lexically_normal().string();
    if (s.manifest["merged_at"] && s.manifest["shards"] && s.manifest["shards"].IsSequence()) {
      for (const auto& sub : s.manifest["shards"]) emit_shard(sub, sub["dir"] ? sub["dir"].as<std::string>() : dir);
    } else {
      emit_shard(s.manifest, dir);
    }
    if (s.manifest["started"]) {
      auto v = s.manifest["started"].as<std::string>();
      if (started.empty() || v < started) started = v;
    }
    if (s.manifest["finished"]) {
      auto v = s.manifest["finished"].as<std::string>();
      if (finished.empty() || v > finished) finished = v;
    }
  }
  m << YAML::EndSeq;
  m << YAML::Key << "started" << YAML::Value << started;
  m << YAML::Key << "finished" << YAML::Value << finished;
  if (s0["seeds"]) m << YAML::Key << "seeds" << YAML::Value << s0["seeds"];
  m << YAML::Key << "counts" << YAML::Value << YAML::BeginMap;
  m << YAML::Key << "runs" << YAML::Value << covered << YAML::Key << "ok" << YAML::Value << res.ok;
  m << YAML::Key << "failed" << YAML::Value << res.failed << YAML::Key << "attempts" << YAML::Value << attempts;
  m << YAML::EndMap;
  // The verdicts of the merged final records; the policy as the first shard recorded it.
  res.realtime = realtime_summary_of(order);
  res.realtime_policy = s0["realtime"] && s0["realtime"]["policy"] ? s0["realtime"]["policy"].as<std::string>()
                                                                    : realtime_policy_name(RealtimePolicy::Record);
  emit_realtime(m, res.realtime_policy, res.realtime);
  emit_failures(m, res.failures);
  m << YAML::Key << "tables" << YAML::Value << YAML::Flow << table_names;
  if (!resolved.empty()) m << YAML::Key << "resolved" << YAML::Value << YAML::Load(resolved);
  m << YAML::EndMap;
  // Journal before manifest: a folder with a manifest always has the journal the manifest counts.
  write_file_atomic(out_journal.string(), journal_text);
  write_file_atomic((fs::path(out_dir) / kManifestFile).string(), std::string(m.c_str()) + "\n");
  if (summary) {
    std::ostringstream ss;
    ss << "merged " << shards.size() << " folders of campaign '" << h0.campaign << "': " << covered;
    if (!complete) ss << " of " << total;
    ss << " runs (" << res.ok << " ok, " << res.failed << " failed)" << (complete ? "" : ", partial") << " -> "
       << out_abs;
    if (res.realtime.trials > 0) ss << "\n" << res.realtime.line(res.realtime_policy.c_str());
    *summary = ss.str();
  }
}

}  // namespace mrtb::campaign
