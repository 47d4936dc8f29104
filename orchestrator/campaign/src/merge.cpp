// `mrtb merge`: finished shards (or campaigns, or earlier merges) of one campaign into one folder.
#include "folder.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "mrtb/core/errors.hpp"
#include "mrtb/core/format.hpp"
#include "mrtb/orchestrator/run_folder.hpp"

namespace mrtb::campaign {

namespace fs = std::filesystem;

namespace {

struct Shard {
  std::string dir;
  JournalContents jc;
  YAML::Node manifest;
};

// A folder to merge: its journal (sound) and manifest (a finished folder whose journal has not grown since).
Shard read_shard(const std::string& d) {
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
    throw InputError("merge: " + d + ": the journal holds " + std::to_string(recs) + " attempts but " + kManifestFile +
                     " counts " + (counted == size_t(-1) ? std::string("none") : std::to_string(counted)) +
                     ": the folder was resumed after it finished and is not finished again; run it to completion "
                     "first");
  return s;
}

std::vector<Shard> read_shards(const std::vector<std::string>& dirs) {
  std::vector<Shard> shards;
  std::set<std::string> seen_dirs;
  for (auto& d : dirs) {
    std::string abs = fs::absolute(d).lexically_normal().string();
    if (!seen_dirs.insert(abs).second) throw InputError("merge: shard folder " + d + " is given twice");
    shards.push_back(read_shard(d));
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
    if (const std::string specs = changed_spec_plugins(h0, h, "in " + shards[0].dir, "in " + s.dir); !specs.empty())
      throw InputError("merge: the shards were run with other builds of allocator spec plugins: " + specs +
                       "; refusing to mix two builds of a plugin");
    if (h.fingerprint != h0.fingerprint || h.total != h0.total)
      throw InputError("merge: " + s.dir + " belongs to a different campaign ('" + h.campaign + "', fingerprint " +
                       h.fingerprint + ") than " + shards[0].dir + " ('" + h0.campaign + "', fingerprint " +
                       h0.fingerprint + "); refusing to mix them");
  }
  return shards;
}

// Which shard holds each run (at most one), its final record and attempt count, and the runs none holds.
struct Coverage {
  std::vector<const RunRecord*> final;
  std::vector<const Shard*> owner;
  std::vector<int> natt;
  std::vector<size_t> missing;
};

Coverage cover(const std::vector<Shard>& shards, bool allow_partial) {
  const auto& h0 = shards[0].jc.header;
  const size_t total = h0.total;
  Coverage cv{std::vector<const RunRecord*>(total, nullptr),
              std::vector<const Shard*>(total, nullptr),
              std::vector<int>(total, 0),
              {}};
  for (auto& s : shards) {
    auto last = last_records(s.jc, total);
    std::vector<int> n(total, 0);
    for (auto& r : s.jc.records)
      if (r.index < total) ++n[r.index];
    for (size_t i = 0; i < total; ++i) {
      if (!last[i]) continue;
      if (cv.owner[i])
        throw InputError("merge: run " + last[i]->run_id + " (index " + std::to_string(i) + ") is in both " +
                         cv.owner[i]->dir + " and " + s.dir + ": overlapping shards");
      cv.owner[i] = &s;
      cv.final[i] = last[i];
      cv.natt[i] = n[i];
    }
  }
  for (size_t i = 0; i < total; ++i)
    if (!cv.final[i]) cv.missing.push_back(i);
  if (!cv.missing.empty() && !allow_partial) {
    std::ostringstream msg;
    msg << "merge: " << cv.missing.size() << " of " << total << " runs of campaign '" << h0.campaign
        << "' are in none of the given shards (run index";
    for (size_t k = 0; k < cv.missing.size() && k < 5; ++k) {
      msg << (k ? ", " : " ") << cv.missing[k];
      if (h0.shard_n > 1) msg << " [shard " << h0.shard_holding(cv.missing[k]) << "/" << h0.shard_n << "]";
    }
    if (cv.missing.size() > 5) msg << ", ...";
    msg << "); pass every shard's output folder (or --partial for a merge of some of them)";
    throw InputError(msg.str());
  }
  return cv;
}

// The merged folder's own journal: an unsharded (1/1) journal of the same campaign holding every
// attempt of every covered run, so that the folder can be merged again, resumed by `mrtb campaign`
// (a partial merge then runs the missing runs) and watched with --status.
std::string merged_journal(const JournalHeader& h0, const Coverage& cv) {
  const size_t total = h0.total;
  JournalHeader mh{h0.fingerprint, total, 1, 1, h0.campaign, h0.plugin_sha256, {}, h0.spec_plugins};
  std::vector<FinalRecord> every;
  every.reserve(attempts_of(cv.natt));
  for (size_t i = 0; i < total; ++i) {
    if (!cv.owner[i]) continue;
    for (auto& r : cv.owner[i]->jc.records)
      if (r.index == i) every.push_back({&r, &cv.owner[i]->jc.schemas});
  }
  return journal_text_of(mh, every);
}

struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

// Replacing a journal must not lose runs: it must hold only runs the inputs hold too (a merge run
// again), and no campaign process may be writing it. `lock` holds (flock) the journal being replaced
// until the new one is in place.
void check_replaceable(const std::string& out_dir, const fs::path& out_journal, const JournalHeader& h0,
                       const Coverage& cv, Fd& lock) {
  if (!fs::exists(out_journal)) return;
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
      if (r.index >= h0.total || !cv.owner[r.index]) {
        lost = "run " + r.run_id + " is in it and in none of the given folders";
        break;
      }
  if (!lost.empty())
    throw InputError("merge: " + out_dir + " already holds a campaign journal that this merge would replace (" + lost +
                     "); use another output folder");
}

// Provenance: the shards behind each input (a merged input contributes its own shard list), and the
// earliest start and latest finish among them.
void emit_shards(YAML::Emitter& m, const std::vector<Shard>& shards) {
  std::string started, finished;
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
}

// The merged folder's manifest; fills res.realtime and res.realtime_policy.
std::string merge_manifest(const std::vector<Shard>& shards, const Coverage& cv, const std::vector<FinalRecord>& order,
                           const std::vector<std::string>& table_names, const std::string& resolved, Result& res) {
  const auto& h0 = shards[0].jc.header;
  const bool complete = cv.missing.empty();
  YAML::Emitter m;
  m << YAML::BeginMap;
  m << YAML::Key << "campaign" << YAML::Value << h0.campaign;
  auto s0 = shards[0].manifest;
  if (s0["campaign_file"]) m << YAML::Key << "campaign_file" << YAML::Value << s0["campaign_file"].as<std::string>();
  m << YAML::Key << "fingerprint" << YAML::Value << h0.fingerprint;
  m << YAML::Key << "complete" << YAML::Value << complete;
  if (!complete) {
    m << YAML::Key << "partial" << YAML::Value << true;
    m << YAML::Key << "missing_runs" << YAML::Value << cv.missing.size();
  }
  m << YAML::Key << "merged_at" << YAML::Value << now_iso8601();
  emit_provenance(m);
  if (s0["allocator_plugin"]) m << YAML::Key << "allocator_plugin" << YAML::Value << s0["allocator_plugin"];
  emit_shards(m, shards);
  if (s0["seeds"]) m << YAML::Key << "seeds" << YAML::Value << s0["seeds"];
  m << YAML::Key << "counts" << YAML::Value << YAML::BeginMap;
  m << YAML::Key << "runs" << YAML::Value << h0.total - cv.missing.size() << YAML::Key << "ok" << YAML::Value << res.ok;
  m << YAML::Key << "failed" << YAML::Value << res.failed << YAML::Key << "attempts" << YAML::Value
    << attempts_of(cv.natt);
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
  return std::string(m.c_str()) + "\n";
}

}  // namespace

void merge_shards(const std::vector<std::string>& dirs, const std::string& out_dir, std::string* summary,
                  bool allow_partial) {
  if (dirs.empty()) throw InputError("merge: no shard folders given");
  // Never into a foreign folder (absent, empty, or an earlier merge or campaign folder, whose journal the
  // checks below protect), nor into or above one of the folders being merged.
  const std::string out_abs = fs::absolute(out_dir).lexically_normal().string();
  check_writable(campaign_folder_target("merge: --out", "merge output folder", out_dir, dirs));
  const std::vector<Shard> shards = read_shards(dirs);
  const auto& h0 = shards[0].jc.header;
  const size_t total = h0.total;
  const Coverage cv = cover(shards, allow_partial);
  const bool complete = cv.missing.empty();
  const size_t covered = total - cv.missing.size();
  std::vector<FinalRecord> order;
  order.reserve(covered);
  Result res;
  for (size_t i = 0; i < total; ++i) {
    if (!cv.final[i]) continue;
    order.push_back({cv.final[i], &cv.owner[i]->jc.schemas});
    if (cv.final[i]->status == "ok")
      ++res.ok;
    else {
      ++res.failed;
      res.failures.push_back({cv.final[i]->run_id, cv.final[i]->status, cv.final[i]->error, cv.natt[i]});
    }
  }
  const std::string journal_text = merged_journal(h0, cv);
  check_writable(campaign_folder_target("merge: --out", "merge output folder", out_dir, dirs));  // again, just before
  fs::create_directories(out_dir);
  const fs::path out_journal = fs::path(out_dir) / kJournalFile;
  Fd lock;
  check_replaceable(out_dir, out_journal, h0, cv, lock);
  TableTexts tt = build_tables(order);
  const std::vector<std::string> table_names = write_tables_texts(tt, out_dir);
  std::string resolved;
  {
    std::ifstream f(fs::path(shards[0].dir) / kResolvedFile, std::ios::binary);
    resolved.assign((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    if (!resolved.empty()) write_file_atomic((fs::path(out_dir) / kResolvedFile).string(), resolved);
  }
  const std::string manifest = merge_manifest(shards, cv, order, table_names, resolved, res);
  // Journal before manifest: a folder with a manifest always has the journal the manifest counts.
  write_file_atomic(out_journal.string(), journal_text);
  write_file_atomic((fs::path(out_dir) / kManifestFile).string(), manifest);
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
