// `mrtb campaign`: runs (or resumes) a campaign, K runs at a time, with a group-committed journal,
// retries and progress; a complete folder gets its tables and manifest.
#include "mrtb/campaign/execute.hpp"

#include "attempt.hpp"
#include "folder.hpp"
#include "progress.hpp"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <optional>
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

// One session of a campaign (or shard): the options checked, the journal opened and read, the
// pending runs executed by `jobs` workers while a writer thread group-commits their records, then the
// folder's tables and manifest once every run is final.
class Execution {
 public:
  Execution(const Campaign& c, const Options& o) : c_(c), o_(o) {}
  Result run();

 private:
  class Worker;

  void check_options();
  void make_runners();
  JournalContents open_journal();
  void resume(JournalContents& existing);
  Attempt execute(TrialRunner& runner, size_t idx, int attempt, const std::string& work);
  void start_worker_processes();
  void writer_loop();
  void run_workers();
  void finish();

  const Campaign& c_;
  const Options& o_;
  const Clock::time_point t_start_ = Clock::now();
  const std::string started_at_ = now_iso8601();
  Result res_;
  Transport transport_ = Transport::Dds;
  int jobs_ = 0, retries_ = 0;
  std::string out_;
  std::vector<std::unique_ptr<TrialRunner>> runners_;  // one per worker
  std::unique_ptr<JournalWriter> journal_;
  std::vector<int> attempts_;    // per run index: attempts in the journal at the start
  std::vector<size_t> pending_;  // run indices of this shard still to run
  // The writer's queue and the schema registry (seeded from the journal), under qmu_.
  std::mutex qmu_;
  std::condition_variable qcv_;
  std::vector<QueueItem> queue_;
  std::array<std::unordered_map<std::string, int>, kTables> schema_ids_;
  std::array<int, kTables> next_schema_{};
  std::atomic<size_t> next_{0}, synced_final_{0}, synced_attempts_{0}, failed_final_{0}, in_flight_workers_{0};
  std::atomic<bool> writer_quit_{false};
  std::exception_ptr writer_error_, worker_error_;
  std::mutex err_mu_;
  int nworkers_ = 0;
  std::vector<std::unique_ptr<WorkerProcess>> procs_;  // one per worker when runs are isolated
};

void Execution::check_options() {
  res_.load_start = machine_load();
  res_.realtime_policy = realtime_policy_name(c_.sets.front().cfg.testbed.realtime_policy);
  if (o_.shard_n < 1 || o_.shard_i < 1 || o_.shard_i > o_.shard_n)
    throw InputError("--shard: must be I/N with 1 <= I <= N (got " + std::to_string(o_.shard_i) + "/" +
                     std::to_string(o_.shard_n) + ")");
  transport_ = c_.transport;
  if (!o_.transport.empty())
    if (const std::string e = parse_transport(o_.transport, transport_); !e.empty()) throw InputError("--transport: " + e);
  if (transport_ != Transport::Dds)
    for (auto& k : c_.clocks)
      if (k.clock == ClockMode::Realtime)
        throw InputError(c_.source_file + ": key 'factors.clocks': level '" + k.name +
                         "' needs the dds transport (robots are processes on their own clocks), not " +
                         transport_name(transport_));
  if (o_.jobs < 0 || o_.jobs > kMaxJobs)
    throw InputError("--jobs: must be in [0, " + std::to_string(kMaxJobs) + "] (0 = number of cores; got " +
                     std::to_string(o_.jobs) + ")");
  if (o_.retries > kMaxRetries)
    throw InputError("--retries: must be in [0, " + std::to_string(kMaxRetries) + "] (got " +
                     std::to_string(o_.retries) + ")");
  const int cores = int(std::clamp(std::thread::hardware_concurrency(), 1u, unsigned(kMaxJobs)));
  jobs_ = o_.jobs > 0 ? o_.jobs : (c_.jobs > 0 ? c_.jobs : cores);
  retries_ = o_.retries >= 0 ? o_.retries : c_.retries;
  out_ = fs::absolute(output_dir_for(c_, o_)).lexically_normal().string();
  res_.out_dir = out_;
}

// One runner per worker, built before anything is written (an unavailable transport fails here).
void Execution::make_runners() {
  for (int w = 0; w < jobs_; ++w) {
    try {
      runners_.push_back(o_.runner_factory ? o_.runner_factory() : make_runner(transport_name(transport_)));
    } catch (const std::invalid_argument& e) {
      throw InputError(std::string(e.what()) + (transport_ == Transport::Dds ? " (use --transport inproc)" : ""));
    }
  }
  // What the machine must provide (testbed.hosts): every condition shares the base's testbed.
  if (!c_.runs.empty()) runners_.front()->preflight(run_config(c_, c_.runs.front()));
}

JournalContents Execution::open_journal() {
  check_writable(campaign_output_target(c_, o_));
  fs::create_directories(out_);
  JournalHeader hdr{c_.fingerprint, c_.size(), o_.shard_i, o_.shard_n, c_.name, c_.plugin_sha256, {}, {}};
  if (o_.shard_n > 1) hdr.shard_sets = set_sizes(c_);
  for (const auto& lv : c_.allocator_levels)
    if (lv.spec && !lv.cfg.plugin_sha256.empty())
      hdr.spec_plugins.push_back({lv.label, lv.cfg.plugin_sha256, lv.cfg.plugin});
  JournalContents existing;
  journal_ =
      std::make_unique<JournalWriter>((fs::path(out_) / kJournalFile).string(), hdr, existing, o_.repair_journal);
  res_.journal_cut_bytes = journal_->cut_bytes();
  if (journal_->cut_bytes() > 0)
    std::cerr << "mrtb campaign: warning: " << journal_->path() << ": cut " << journal_->cut_bytes()
              << " byte(s) of a torn last record at byte offset " << journal_->cut_offset()
              << " (written when an earlier session ended; the run it held, if any, is run again)\n";
  write_file_atomic((fs::path(out_) / kResolvedFile).string(), c_.resolved);
  return existing;
}

// What the journal already holds: attempts per run, the pending runs, the schemas.
void Execution::resume(JournalContents& existing) {
  attempts_.assign(c_.size(), 0);
  std::vector<char> done(c_.size(), 0);
  for (auto& r : existing.records) {
    if (r.index >= c_.size()) continue;
    ++attempts_[r.index];
    if (r.status == "ok" || attempts_[r.index] >= retries_ + 1)
      done[r.index] = 1;
    else
      done[r.index] = 0;
  }
  size_t in_shard_total = 0;
  for (size_t i = 0; i < c_.size(); ++i) {
    if (!in_shard(c_, i, o_.shard_i, o_.shard_n)) continue;
    ++in_shard_total;
    if (done[i])
      ++res_.done_before;
    else
      pending_.push_back(i);
  }
  res_.total = in_shard_total;
  for (auto& [k, line] : existing.schemas) {
    schema_ids_[size_t(k.first)].emplace(line, k.second);
    next_schema_[size_t(k.first)] = std::max(next_schema_[size_t(k.first)], k.second + 1);
  }
  existing.records.clear();
}

// One attempt of run `idx`: the trial and its tables (in a worker thread, or in a worker process).
// testbed.realtime_policy: fail makes a missed trial a failed attempt (retried as any failed attempt);
// retry makes it a failed attempt while retries are left, and keeps the last attempt flagged.
Attempt Execution::execute(TrialRunner& runner, size_t idx, int attempt, const std::string& work) {
  const Run& run = c_.runs[idx];
  const RunConfig& rc = run_config(c_, run);
  const TrialSpec spec = run_spec(c_, run);
  const auto t0 = Clock::now();
  TrialOutcome outc;
  try {
    outc = runner.run(rc, spec, work);
  } catch (const std::exception& e) {
    outc = failed_outcome(spec, std::string("runner threw: ") + e.what());
  }
  if (rc.testbed.realtime_policy == RealtimePolicy::Fail)
    fail_missed_realtime(outc);
  else if (rc.testbed.realtime_policy == RealtimePolicy::Retry && attempt < retries_ + 1)
    fail_missed_realtime(outc, "testbed.realtime_policy: retry, attempt " + std::to_string(attempt) + " of " +
                                   std::to_string(retries_ + 1) + ", run again");
  return attempt_of(outc, spec, run_meta_for(c_, run), since(t0));
}

// In-process runs execute in worker processes (one per job, reused): a crash of one run (a plugin's
// segfault) is that run's failure, not the campaign's end. A worker process answers a batch of
// attempts ("<run index> <attempt> <work folder>" lines) with their encoded Attempts: one message each way
// per batch, and the next batch is queued before the job's thread files a reply, so the worker never
// waits for it. Their fork servers are started here, before this process has other threads.
void Execution::start_worker_processes() {
  nworkers_ = int(std::min<size_t>(size_t(jobs_), std::max<size_t>(pending_.size(), 1)));
  if (!o_.isolate_runs.value_or(transport_ == Transport::Inproc && !o_.runner_factory) || pending_.empty()) return;
  for (int w = 0; w < nworkers_; ++w) {
    TrialRunner& runner = *runners_[size_t(w)];
    procs_.push_back(std::make_unique<WorkerProcess>([this, &runner](const std::string& req) {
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
    procs_.back()->start();
  }
}

// The writer thread: appends and syncs the queued records at least every commit_interval_s or when
// commit_max_records are waiting, and counts the synced attempts.
void Execution::writer_loop() {
  std::vector<QueueItem> batch;
  std::string buf;
  auto last_sync = Clock::now();
  for (;;) {
    {
      std::unique_lock<std::mutex> lk(qmu_);
      qcv_.wait_for(lk, std::chrono::duration<double>(o_.commit_interval_s),
                    [&] { return writer_quit_.load() || queue_.size() >= o_.commit_max_records; });
      const bool due =
          since(last_sync) >= o_.commit_interval_s || queue_.size() >= o_.commit_max_records || writer_quit_.load();
      if (!due) continue;
      batch.swap(queue_);
    }
    if (!batch.empty()) {
      buf.clear();
      for (auto& it : batch) buf += it.bytes;
      try {
        journal_->append_sync(buf);
      } catch (...) {
        std::lock_guard<std::mutex> g(err_mu_);
        writer_error_ = std::current_exception();
        request_stop(0);
        return;
      }
      for (auto& it : batch) {
        if (!it.is_run) continue;
        synced_attempts_.fetch_add(1);
        if (it.final) {
          synced_final_.fetch_add(1);
          if (!it.ok) failed_final_.fetch_add(1);
        }
      }
      batch.clear();
    }
    last_sync = Clock::now();
    if (writer_quit_.load()) {
      std::lock_guard<std::mutex> lk(qmu_);
      if (queue_.empty()) return;
    }
  }
}

// One worker thread: takes batches of pending runs, executes them (itself, or in its worker process)
// and files each attempt; a failed attempt with retries left is run again.
class Execution::Worker {
 public:
  Worker(Execution& e, int w)
      : e_(e), runner_(*e.runners_[size_t(w)]), proc_(e.procs_.empty() ? nullptr : e.procs_[size_t(w)].get()) {}
  void run();

 private:
  struct Job {
    size_t idx;
    int attempt;
    std::string work;
  };
  struct Batch {
    std::vector<Job> jobs;
    Clock::time_point t0;
  };

  Job job_for(size_t idx, int attempt);
  void start_batch(std::vector<Job> jobs);
  size_t batch_size() const;
  void take_batches();
  std::vector<Attempt> attempts_of_batch(Batch& b, bool& keep_work, bool& split);
  std::optional<Job> file(const Job& job, Attempt a, bool keep_work);
  void journal(const Job& job, Attempt& a, bool ok, bool final);
  void keep_outputs(const Job& job, bool ok, bool final, bool keep_work);
  Attempt died_on(Job& job, const WorkerProcess::Reply& rep, Clock::time_point t0, bool& keep_work);

  Execution& e_;
  TrialRunner& runner_;
  WorkerProcess* proc_;
  std::deque<Batch> started_;  // in order; with a worker process: submitted to it
};

Execution::Worker::Job Execution::Worker::job_for(size_t idx, int attempt) {
  Job j{idx, attempt, ""};
  if (e_.transport_ != Transport::Inproc || run_config(e_.c_, e_.c_.runs[idx]).records_events()) {
    const std::string name = std::to_string(idx) + "-a" + std::to_string(attempt);
    make_real_folders(e_.out_, fs::path("work") / name);
    j.work = (fs::path(e_.out_) / "work" / name).string();
  }
  return j;
}

void Execution::Worker::start_batch(std::vector<Job> jobs) {
  if (proc_) {
    std::string req;
    for (auto& j : jobs) req += std::to_string(j.idx) + " " + std::to_string(j.attempt) + " " + j.work + "\n";
    proc_->submit(std::move(req));
  }
  started_.push_back(Batch{std::move(jobs), Clock::now()});
}

// Runs per batch: in a worker process up to 8, fewer as the runs left get few, so that every job keeps
// some.
size_t Execution::Worker::batch_size() const {
  if (!proc_) return 1;
  const size_t taken = e_.next_.load(), left = e_.pending_.size() > taken ? e_.pending_.size() - taken : 0;
  return std::clamp<size_t>(left / (size_t(e_.jobs_) * 4), 1, 8);
}

// Starts batches of pending runs until `depth` are started ahead (2 with a worker process, else 1).
void Execution::Worker::take_batches() {
  const size_t depth = proc_ ? 2 : 1;
  while (started_.size() < depth && !stop_requested()) {
    const size_t batch = batch_size();
    const size_t k = e_.next_.fetch_add(batch);
    if (k >= e_.pending_.size()) break;
    std::vector<Job> jobs;
    for (size_t i = k; i < std::min(e_.pending_.size(), k + batch); ++i)
      jobs.push_back(job_for(e_.pending_[i], e_.attempts_[e_.pending_[i]] + 1));
    start_batch(std::move(jobs));
  }
}

// The attempts of a batch. When its worker process died on a batch of several runs, which run it died
// on is not known: the batch's runs are started again one by one (they are deterministic; the one that
// crashes is that run's failure) and `split` is set.
std::vector<Attempt> Execution::Worker::attempts_of_batch(Batch& b, bool& keep_work, bool& split) {
  std::vector<Attempt> as;
  if (!proc_) {
    as.push_back(e_.execute(runner_, b.jobs[0].idx, b.jobs[0].attempt, b.jobs[0].work));
    return as;
  }
  const WorkerProcess::Reply rep = proc_->collect();
  if (rep.ok) {
    as = decode_attempts(rep.data);
    if (as.size() != b.jobs.size()) throw std::runtime_error("a worker process's reply is malformed");
  } else if (b.jobs.size() > 1) {
    for (auto& j : b.jobs) start_batch({j});
    split = true;
  } else {
    as.push_back(died_on(b.jobs[0], rep, b.t0, keep_work));
  }
  return as;
}

void Execution::Worker::run() {
  try {
    for (;;) {
      take_batches();
      if (started_.empty()) break;
      Batch b = std::move(started_.front());
      started_.pop_front();
      bool keep_work = false, split = false;
      std::vector<Attempt> as = attempts_of_batch(b, keep_work, split);
      if (split) continue;
      std::vector<Job> retry;
      for (size_t i = 0; i < b.jobs.size(); ++i)
        if (auto r = file(b.jobs[i], std::move(as[i]), keep_work)) retry.push_back(std::move(*r));
      for (auto& r : retry) start_batch({std::move(r)});  // retries, after the batches queued
    }
  } catch (...) {
    std::lock_guard<std::mutex> g(e_.err_mu_);
    if (!e_.worker_error_) e_.worker_error_ = std::current_exception();
    request_stop(0);
  }
}

// Files one attempt: the journal record, the event log and picture, the work folder; a failed attempt
// with retries left is run again (returned).
std::optional<Execution::Worker::Job> Execution::Worker::file(const Job& job, Attempt a, bool keep_work) {
  const bool ok = a.status == status_name(TrialStatus::Completed);
  if (!ok && stop_requested()) return std::nullopt;  // interrupted: not a failure; re-run on resume
  const bool final = ok || job.attempt >= e_.retries_ + 1;
  journal(job, a, ok, final);
  keep_outputs(job, ok, final, keep_work);
  if (final || stop_requested()) return std::nullopt;
  return job_for(job.idx, job.attempt + 1);
}

// Queues the attempt's record for the writer, with a schema record for each table header not seen yet.
void Execution::Worker::journal(const Job& job, Attempt& a, bool ok, bool final) {
  RunRecord rec;
  rec.index = job.idx;
  rec.attempt = job.attempt;
  rec.status = a.status;
  rec.error = a.error;
  rec.run_id = e_.c_.runs[job.idx].id;
  rec.seconds = a.seconds;
  rec.rows = std::move(a.rows);
  {
    std::lock_guard<std::mutex> lk(e_.qmu_);
    for (int t = 0; t < kTables; ++t) {
      if (a.headers[size_t(t)].empty()) continue;
      auto& ids = e_.schema_ids_[size_t(t)];
      auto it = ids.find(a.headers[size_t(t)]);
      if (it == ids.end()) {
        int id = e_.next_schema_[size_t(t)]++;
        it = ids.emplace(a.headers[size_t(t)], id).first;
        e_.queue_.push_back({encode_schema(t, id, a.headers[size_t(t)]), false, 0, false, false});
      }
      rec.schema[size_t(t)] = it->second;
    }
  }
  QueueItem qi{encode_run(rec), true, job.idx, final, ok};
  bool wake;
  {
    std::lock_guard<std::mutex> lk(e_.qmu_);
    e_.queue_.push_back(std::move(qi));
    wake = e_.queue_.size() >= e_.o_.commit_max_records;
  }
  if (wake) e_.qcv_.notify_one();
}

// The attempt's picture (output.plots) and event log (output.event_log), then its work folder removed
// unless it is kept.
void Execution::Worker::keep_outputs(const Job& job, bool ok, bool final, bool keep_work) {
  const Run& run = e_.c_.runs[job.idx];
  const RunConfig& cfg = run_config(e_.c_, run);
  const std::string& out = e_.out_;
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
  if (!work.empty() && (ok || e_.transport_ == Transport::Inproc) && !keep_work && !e_.o_.keep_work_dirs) {
    std::error_code ec;
    fs::remove_all(work, ec);
  }
}

// The attempt of a run whose worker process died on it (or threw): a failure with how it died and,
// when it wrote one, its fatal-signal report kept as work/<run>-a<attempt>/crash.log.
Attempt Execution::Worker::died_on(Job& job, const WorkerProcess::Reply& rep, Clock::time_point t0, bool& keep_work) {
  const std::string name = std::to_string(job.idx) + "-a" + std::to_string(job.attempt);
  if (job.work.empty()) job.work = (fs::path(e_.out_) / "work" / name).string();
  const std::string why = worker_failure(rep, job.work, "work/" + name);
  keep_work = !rep.report.empty();
  const TrialSpec spec = run_spec(e_.c_, e_.c_.runs[job.idx]);
  TrialOutcome failed = failed_outcome(spec, why);
  return attempt_of(failed, spec, run_meta_for(e_.c_, e_.c_.runs[job.idx]), since(t0));
}

// The writer and the workers, with the progress display, until every worker has ended.
void Execution::run_workers() {
  std::thread writer([this] { writer_loop(); });
  auto worker = [this](int w) {
    Worker(*this, w).run();
    if (!procs_.empty()) procs_[size_t(w)].reset();  // its worker process and fork server end
    in_flight_workers_.fetch_sub(1);
  };

  ProgressDisplay progress(o_.progress, c_.name, res_.total, res_.done_before, o_.progress_interval_s);

  in_flight_workers_.store(size_t(nworkers_));
  std::vector<std::thread> workers;
  for (int w = 0; w < nworkers_; ++w) workers.emplace_back(worker, w);
  while (in_flight_workers_.load() > 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(progress.mode() == ProgressMode::Bar ? 200 : 100));
    progress.update(synced_final_.load(), failed_final_.load(), false);
  }
  for (auto& t : workers) t.join();
  {
    std::lock_guard<std::mutex> lk(qmu_);
    writer_quit_.store(true);
  }
  qcv_.notify_one();
  writer.join();
  progress.update(synced_final_.load(), failed_final_.load(), true);
  if (writer_error_) std::rethrow_exception(writer_error_);
  if (worker_error_) std::rethrow_exception(worker_error_);
  res_.ran = synced_final_.load();
  res_.attempts = synced_attempts_.load();
  res_.signal = stop_signal();
  res_.interrupted = res_.signal != 0;
}

// From the journal alone: the final records, and when every run of the shard is final, the tables and
// manifest.
void Execution::finish() {
  JournalContents jc = read_journal((fs::path(out_) / kJournalFile).string());
  std::vector<int> natt(c_.size(), 0);
  for (auto& r : jc.records)
    if (r.index < c_.size()) ++natt[r.index];
  auto last = last_records(jc, c_.size());
  std::vector<FinalRecord> order;
  bool complete = true;
  for (size_t i = 0; i < c_.size(); ++i) {
    if (!in_shard(c_, i, o_.shard_i, o_.shard_n)) continue;
    const RunRecord* r = last[i];
    if (!r || (r->status != "ok" && natt[i] < retries_ + 1)) {
      complete = false;
      continue;
    }
    order.push_back({r, &jc.schemas});
    if (r->status == "ok")
      ++res_.ok;
    else {
      ++res_.failed;
      res_.failures.push_back({r->run_id, r->status, r->error, natt[i]});
    }
  }
  res_.complete = complete;
  if (complete) res_.interrupted = false;
  res_.realtime = realtime_summary_of(order);
  res_.load_end = machine_load();
  res_.seconds = since(t_start_);
  if (!complete) return;

  TableTexts tt = build_tables(order);
  const std::vector<std::string> table_names = write_tables_texts(tt, out_);
  size_t total_attempts = 0;
  for (size_t i = 0; i < c_.size(); ++i) total_attempts += size_t(natt[i]);
  write_campaign_manifest(c_, o_, res_,
                          ManifestRun{transport_name(transport_), jobs_, retries_, started_at_, total_attempts, table_names}, out_);
  if (res_.failed == 0 && !o_.keep_work_dirs) {
    std::error_code ec;
    fs::remove(fs::path(out_) / "work", ec);  // only when empty
  }
}

Result Execution::run() {
  check_options();
  make_runners();
  JournalContents existing = open_journal();
  resume(existing);
  start_worker_processes();
  run_workers();
  finish();
  return res_;
}

}  // namespace

Result run_campaign(const Campaign& c, const Options& o) { return Execution(c, o).run(); }

}  // namespace mrtb::campaign
