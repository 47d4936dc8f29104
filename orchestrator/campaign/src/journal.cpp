#include "mrtb/campaign/journal.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "mrtb/campaign/campaign.hpp"
#include "mrtb/core/errors.hpp"
#include "mrtb/core/format.hpp"
#include "mrtb/sim/tables.hpp"

namespace mrtb::campaign {

namespace fs = std::filesystem;

const char* const kTableFiles[kTables] = {"trial_summary.csv",      "system_performance.csv", "robot_performance.csv",
                                          "target_performance.csv", "link_performance.csv",   "drop_trace.csv"};

static const char* kMagic = "MRTB-CAMPAIGN-JOURNAL 1";

int JournalHeader::shard_holding(size_t index) const {
  if (shard_n <= 1) return 1;
  if (shard_sets.empty()) return int(index % size_t(shard_n)) + 1;  // striped by an older mrtb
  return shard_of(index, total, shard_sets, shard_n);
}

std::string JournalHeader::line() const {
  std::string sets;
  for (size_t k = 0; k < shard_sets.size(); ++k) sets += (k ? "," : "") + std::to_string(shard_sets[k]);
  std::string specs;
  for (size_t k = 0; k < spec_plugins.size(); ++k)
    specs += (k ? "," : " spec_plugins=") + spec_plugins[k].label + ":" + spec_plugins[k].sha256;
  return std::string(kMagic) + " fingerprint=" + fingerprint + " total=" + std::to_string(total) +
         " shard=" + std::to_string(shard_i) + "/" + std::to_string(shard_n) +
         (sets.empty() ? "" : " shard_sets=" + sets) +
         (plugin_sha256.empty() ? "" : " plugin_sha256=" + plugin_sha256) + specs + " campaign=" + campaign + "\n";
}

bool JournalHeader::parse(const std::string& line, JournalHeader& h, std::string* why) {
  auto bad = [&](const std::string& w) {
    if (why) *why = w;
    return false;
  };
  if (line.rfind(kMagic, 0) != 0) return bad(std::string("the first line does not start with '") + kMagic + "'");
  std::istringstream ss(line.substr(std::strlen(kMagic)));
  std::string tok;
  bool fp = false, tot = false, sh = false;
  while (ss >> tok) {
    auto eq = tok.find('=');
    if (eq == std::string::npos) return bad("header field '" + tok + "' is not key=value");
    std::string k = tok.substr(0, eq), v = tok.substr(eq + 1);
    auto digits = [](const std::string& x) {
      return !x.empty() && x.size() <= 18 && x.find_first_not_of("0123456789") == std::string::npos;
    };
    if (k == "fingerprint") {
      if (v.size() != 16 || v.find_first_not_of("0123456789abcdef") != std::string::npos)
        return bad("header field fingerprint='" + v + "' is not 16 hex digits");
      h.fingerprint = v, fp = true;
    } else if (k == "total") {
      if (!digits(v)) return bad("header field total='" + v + "' is not a run count");
      h.total = std::stoull(v), tot = true;
    } else if (k == "shard") {
      auto sl = v.find('/');
      std::string a = sl == std::string::npos ? "" : v.substr(0, sl),
                  b = sl == std::string::npos ? "" : v.substr(sl + 1);
      if (!digits(a) || !digits(b) || a.size() > 9 || b.size() > 9)
        return bad("header field shard='" + v + "' is not I/N");
      h.shard_i = std::stoi(a);
      h.shard_n = std::stoi(b);
      if (h.shard_n < 1 || h.shard_i < 1 || h.shard_i > h.shard_n)
        return bad("header field shard='" + v + "' needs 1 <= I <= N");
      sh = true;
    } else if (k == "shard_sets") {
      h.shard_sets.clear();
      std::stringstream parts(v);
      std::string n;
      while (std::getline(parts, n, ','))
        if (digits(n))
          h.shard_sets.push_back(std::stoull(n));
        else
          return bad("header field shard_sets='" + v + "' is not a list of scenario counts");
      if (h.shard_sets.empty()) return bad("header field shard_sets='" + v + "' is not a list of scenario counts");
    } else if (k == "plugin_sha256") {
      if (v.size() != 64 || v.find_first_not_of("0123456789abcdef") != std::string::npos)
        return bad("header field plugin_sha256='" + v + "' is not 64 hex digits");
      h.plugin_sha256 = v;
    } else if (k == "spec_plugins") {
      h.spec_plugins.clear();
      std::stringstream parts(v);
      std::string item;
      while (std::getline(parts, item, ',')) {
        const auto colon = item.rfind(':');
        const std::string hash = colon == std::string::npos ? "" : item.substr(colon + 1);
        if (colon == 0 || hash.size() != 64 || hash.find_first_not_of("0123456789abcdef") != std::string::npos)
          return bad("header field spec_plugins='" + v + "' is not a list of label:<64 hex digits>");
        h.spec_plugins.push_back({item.substr(0, colon), hash, ""});
      }
      if (h.spec_plugins.empty()) return bad("header field spec_plugins='" + v + "' is empty");
    } else if (k == "campaign") {
      h.campaign = v;
    } else {
      return bad("unknown header field '" + k + "'");
    }
  }
  if (!fp) return bad("the header has no fingerprint= field");
  if (!tot) return bad("the header has no total= field");
  if (!sh) return bad("the header has no shard= field");
  return true;
}

std::string changed_spec_plugins(const JournalHeader& was, const JournalHeader& now, const std::string& was_where,
                                 const std::string& now_where) {
  std::string out;
  for (const auto& w : was.spec_plugins)
    for (const auto& n : now.spec_plugins)
      if (w.label == n.label && w.sha256 != n.sha256)
        out += (out.empty() ? "'" : "; '") + n.label + "'" + (n.path.empty() ? "" : " (" + n.path + ")") +
               ": sha256 " + w.sha256 + " " + was_where + ", " + n.sha256 + " " + now_where;
  return out;
}

namespace {

// Frame checksum: word-at-a-time multiply-xorshift (fast; detects torn or garbled records).
uint64_t checksum64(const char* p, size_t n) {
  uint64_t h = 0x9E3779B97F4A7C15ULL ^ (uint64_t(n) * 0xC2B2AE3D27D4EB4FULL);
  while (n >= 8) {
    uint64_t w;
    std::memcpy(&w, p, 8);
    h = (h ^ w) * 0xFF51AFD7ED558CCDULL;
    h ^= h >> 29;
    p += 8;
    n -= 8;
  }
  uint64_t w = 0;
  std::memcpy(&w, p, n);
  h = (h ^ w ^ (uint64_t(n) << 56)) * 0xC4CEB9FE1A85EC53ULL;
  h ^= h >> 32;
  return h;
}


bool to_long(const std::string& s, long long& v) {
  if (s.empty()) return false;
  char* e = nullptr;
  errno = 0;
  v = std::strtoll(s.c_str(), &e, 10);
  return errno == 0 && e && *e == 0;
}

}  // namespace

std::string encode_schema(int table, int id, const std::string& header_line) {
  std::string p;
  put_field(p, "S");
  put_field(p, std::to_string(table));
  put_field(p, std::to_string(id));
  put_field(p, header_line);
  return frame(p);
}

std::string encode_run(const RunRecord& r) {
  std::string p;
  size_t est = 128 + r.error.size() + r.run_id.size();
  for (auto& s : r.rows) est += s.size() + 16;
  p.reserve(est);
  put_field(p, "R");
  put_field(p, std::to_string(r.index));
  put_field(p, std::to_string(r.attempt));
  put_field(p, r.status);
  put_field(p, r.error);
  put_field(p, r.run_id);
  char sec[32];
  std::snprintf(sec, sizeof sec, "%.6f", r.seconds);
  put_field(p, sec);
  for (int t = 0; t < kTables; ++t) {
    put_field(p, std::to_string(r.schema[size_t(t)]));
    put_field(p, r.rows[size_t(t)]);
  }
  return frame(p);
}

std::string frame(const std::string& payload) {
  std::string out;
  out.reserve(payload.size() + 40);
  out += '#';
  out += std::to_string(payload.size());
  out += ' ';
  out += hex16(checksum64(payload.data(), payload.size()));
  out += '\n';
  out += payload;
  out += '\n';
  return out;
}

namespace {

// Checks the frame that starts at `pos`: '#' len ' ' hex16 '\n' payload '\n' with a matching checksum.
// On success sets [body, body + len) and `next`; else says why.
bool check_frame(const char* base, size_t n, size_t pos, size_t& body, size_t& len, size_t& next, std::string& why) {
  if (base[pos] != '#') return why = "no frame starts here", false;
  size_t q = pos + 1;
  len = 0;
  while (q < n && q < pos + 20 && base[q] >= '0' && base[q] <= '9') len = len * 10 + size_t(base[q++] - '0');
  if (q == pos + 1 || q + 18 > n || base[q] != ' ' || base[q + 17] != '\n')
    return why = "malformed frame header", false;
  body = q + 18;
  if (len > n - body || n - body - len < 1) return why = "frame runs past the end of the file", false;
  if (base[body + len] != '\n') return why = "frame is not terminated where its length says", false;
  if (hex16(checksum64(base + body, len)) != std::string(base + q + 1, 16)) return why = "checksum mismatch", false;
  next = body + len + 1;
  return true;
}

const char* table_name(long long t) { return t >= 0 && t < kTables ? kTableFiles[t] : "?"; }

// Decodes a verified payload into `jc`; false (with why) if it does not make sense.
bool apply_payload(const char* p, const char* end, JournalContents& jc, std::string& why) {
  std::string kind;
  if (!get_field(p, end, kind)) return why = "record has no kind field", false;
  if (kind == "S") {
    std::string t, id, line;
    long long tv = 0, iv = 0;
    if (!(get_field(p, end, t) && get_field(p, end, id) && get_field(p, end, line) && to_long(t, tv) && to_long(id, iv)))
      return why = "malformed schema record", false;
    if (tv < 0 || tv >= kTables) return why = "schema record for unknown table " + t, false;
    if (iv < 0 || iv > 1000000) return why = "schema record with bad schema id " + id, false;
    jc.schemas[{int(tv), int(iv)}] = line;
    return true;
  }
  if (kind == "R") {
    RunRecord r;
    std::string idx, att, sec;
    long long iv = 0, av = 0;
    if (!(get_field(p, end, idx) && get_field(p, end, att) && get_field(p, end, r.status) && get_field(p, end, r.error) &&
          get_field(p, end, r.run_id) && get_field(p, end, sec) && to_long(idx, iv) && to_long(att, av) && iv >= 0))
      return why = "malformed run record", false;
    for (int t = 0; t < kTables; ++t) {
      std::string sid;
      long long sv = 0;
      if (!(get_field(p, end, sid) && to_long(sid, sv) && get_field(p, end, r.rows[size_t(t)])))
        return why = "malformed run record (run index " + idx + ")", false;
      if (sv < -1 || sv > 1000000 || (sv >= 0 && !jc.schemas.count({t, int(sv)})))
        return why = "run record (run index " + idx + ", " + r.run_id + ") refers to schema id " + sid + " of " +
                     table_name(t) + ", which no earlier schema record defines",
               false;
      r.schema[size_t(t)] = int(sv);
    }
    r.index = size_t(iv);
    r.attempt = int(av);
    r.seconds = std::atof(sec.c_str());
    jc.records.push_back(std::move(r));
    return true;
  }
  return why = "unknown record kind '" + kind.substr(0, 16) + "'", false;
}

}  // namespace

JournalContents read_journal(const std::string& path) {
  JournalContents jc;
  std::error_code ec;
  if (fs::is_directory(path, ec))
    throw InputError(path + ": is a folder, not a campaign journal file (move it away to start afresh)");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path + ": cannot open journal: " + std::strerror(errno));
  std::string data;
  f.seekg(0, std::ios::end);
  const auto size = f.tellg();
  if (size < 0) throw InputError(path + ": cannot read journal");
  data.resize(size_t(size));
  f.seekg(0, std::ios::beg);
  f.read(data.data(), std::streamsize(data.size()));
  data.resize(size_t(f.gcount()));
  jc.file_size = data.size();
  auto nl = data.find('\n');
  if (nl == std::string::npos) {
    // A header torn during creation cannot happen (it is written by rename); treat as not a journal.
    throw InputError(path + ": not a campaign journal (no header line)");
  }
  std::string why;
  if (!JournalHeader::parse(data.substr(0, nl), jc.header, &why))
    throw InputError(path + ": not a campaign journal (bad header line: " + why + ")");
  jc.has_header = true;
  jc.header_bytes = nl + 1;
  size_t pos = nl + 1;
  jc.valid_end = pos;
  const char* base = data.data();
  const size_t n = data.size();
  while (pos < n) {
    size_t body = 0, len = 0, next = 0;
    if (check_frame(base, n, pos, body, len, next, why)) {
      if (apply_payload(base + body, base + body + len, jc, why)) {
        jc.frames.emplace_back(pos, next - pos);
        if (!jc.damage.empty()) ++jc.records_after_damage;
        jc.valid_end = next;
      } else {
        // Intact but meaningless (hand-edited, or from another format): damage, even at the end.
        jc.damage.push_back({pos, next - pos, why});
      }
      pos = next;
      continue;
    }
    // Resync: the next '#' that starts a frame that verifies (not required to follow a newline, so a
    // damaged terminator of one frame does not take the next good frame with it).
    size_t resync = n;
    for (size_t q = pos + 1; q < n; ++q) {
      if (base[q] != '#') continue;
      size_t b2, l2, n2;
      std::string w2;
      if (check_frame(base, n, q, b2, l2, n2, w2)) {
        resync = q;
        break;
      }
    }
    if (resync == n) break;  // a torn tail: nothing good follows
    jc.damage.push_back({pos, resync - pos, why});
    pos = resync;
  }
  return jc;
}

std::string describe_damage(const std::string& path, const JournalContents& jc) {
  if (jc.damage.empty()) return "";
  const auto& d = jc.damage.front();
  uint64_t bytes = 0;
  for (auto& x : jc.damage) bytes += x.length;
  std::string s =
      path + ": damaged journal: bad record at byte offset " + std::to_string(d.offset) + " (" + d.what + ")";
  if (jc.damage.size() > 1) s += " and " + std::to_string(jc.damage.size() - 1) + " more bad stretch(es)";
  s += ", " + std::to_string(bytes) + " byte(s) in all; " + std::to_string(jc.records_after_damage) +
       " later record(s) verify and are kept; the campaign with --repair drops the damaged bytes (the runs "
       "they held are run again; the original is kept as " +
       fs::path(path).filename().string() + ".damaged)";
  return s;
}

JournalWriter::JournalWriter(const std::string& path, const JournalHeader& header, JournalContents& existing,
                             bool repair)
    : path_(path) {
  std::error_code ec;
  if (fs::is_directory(path, ec))
    throw InputError(path + ": is a folder, not a campaign journal file (move it away to start afresh)");
  if (!fs::exists(path)) {
    write_file_atomic(path, header.line());
  }
  auto open_locked = [&] {
    fd_ = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
    if (fd_ < 0) throw std::runtime_error(path + ": cannot open journal: " + std::strerror(errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd_);
      fd_ = -1;
      throw InputError(path + ": the journal is in use by another running campaign process");
    }
  };
  auto refuse = [&](const std::string& msg) {
    ::close(fd_);
    fd_ = -1;
    throw InputError(msg);
  };
  open_locked();
  existing = read_journal(path);
  const auto& h = existing.header;
  if (h.plugin_sha256 != header.plugin_sha256 && !h.plugin_sha256.empty() && !header.plugin_sha256.empty()) {
    refuse(path + ": this journal's runs were made with the allocator plugin of sha256 " + h.plugin_sha256 +
           "; this campaign loads one of sha256 " + header.plugin_sha256 +
           " (the plugin was rebuilt or replaced). Refusing to mix two builds: restore the build that ran, or use "
           "another output folder (--out)");
  }
  if (const std::string specs = changed_spec_plugins(h, header, "in the journal", "loaded now");
      !specs.empty()) {
    refuse(path + ": this journal's runs were made with other builds of allocator spec plugins: " + specs +
           " (rebuilt or replaced). Refusing to mix two builds: restore the build that ran, or use another output "
           "folder (--out)");
  }
  if (h.fingerprint != header.fingerprint) {
    refuse(path + ": this journal was written by a different campaign (campaign '" + h.campaign + "', fingerprint " +
           h.fingerprint + "; this campaign '" + header.campaign + "' has fingerprint " + header.fingerprint +
           "). Refusing to mix results: use another output folder (--out) or "
           "remove the old one");
  }
  if (h.shard_i != header.shard_i || h.shard_n != header.shard_n) {
    refuse(path + ": this journal belongs to shard " + std::to_string(h.shard_i) + "/" + std::to_string(h.shard_n) +
           ", not shard " + std::to_string(header.shard_i) + "/" + std::to_string(header.shard_n) +
           "; use the shard's own output folder");
  }
  if (h.shard_n > 1 && h.shard_sets.empty() && !header.shard_sets.empty()) {
    refuse(path + ": this journal's shard " + std::to_string(h.shard_i) + "/" + std::to_string(h.shard_n) +
           " holds the runs whose index mod " + std::to_string(h.shard_n) + " == " + std::to_string(h.shard_i - 1) +
           " (written by an mrtb before shards held whole scenarios); this mrtb's shard holds other runs. Finish it "
           "with the mrtb that started it (`mrtb merge` takes either kind), or run the shard into a new folder (--out)");
  }
  if (h.total != header.total || h.campaign != header.campaign || h.shard_sets != header.shard_sets) {
    // Same fingerprint, so the same campaign: the header line was edited by hand.
    std::string what = h.total != header.total
                           ? "total=" + std::to_string(h.total) + " runs, but this campaign's matrix has " +
                                 std::to_string(header.total)
                           : h.campaign != header.campaign
                               ? "campaign=" + h.campaign + ", but this campaign is '" + header.campaign + "'"
                               : std::string("other shard_sets than this campaign's scenario sets hold");
    refuse(path + ": the journal header says " + what + " (same fingerprint " + h.fingerprint +
           ": the header line was edited?); restore it to: " + header.line().substr(0, header.line().size() - 1));
  }
  if (!existing.damage.empty()) {
    if (!repair) refuse(describe_damage(path, existing) + ". Nothing was run");
    // Rewrite with the header and the good frames only; keep the original beside it.
    std::ifstream f(path, std::ios::binary);
    std::string data((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    std::string out = data.substr(0, existing.header_bytes);
    for (auto& [off, len] : existing.frames) out.append(data, size_t(off), size_t(len));
    fs::copy_file(path, path + ".damaged", fs::copy_options::overwrite_existing);
    write_file_atomic(path, out);
    const int old_fd = fd_;
    open_locked();
    ::close(old_fd);
    existing = read_journal(path);
    if (!existing.damage.empty()) refuse(path + ": repair failed: " + describe_damage(path, existing));
  }
  if (existing.valid_end < existing.file_size) {
    // A torn last record (the process died mid-write): cut it off so new records follow a good one.
    if (::ftruncate(fd_, off_t(existing.valid_end)) != 0)
      throw std::runtime_error(path + ": cannot truncate torn journal tail: " + std::strerror(errno));
    ::fdatasync(fd_);
    cut_offset_ = existing.valid_end;
    cut_bytes_ = existing.file_size - existing.valid_end;
  }
  if (::lseek(fd_, 0, SEEK_END) < 0) throw std::runtime_error(path + ": seek failed");
}

JournalWriter::~JournalWriter() {
  if (fd_ >= 0) {
    ::fdatasync(fd_);
    ::close(fd_);
  }
}

void JournalWriter::append_sync(const std::string& bytes) {
  const char* p = bytes.data();
  size_t left = bytes.size();
  while (left > 0) {
    ssize_t w = ::write(fd_, p, left);
    if (w < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(path_ + ": journal write failed: " + std::strerror(errno));
    }
    p += w;
    left -= size_t(w);
  }
  while (::fdatasync(fd_) != 0) {
    if (errno == EINTR) continue;
    throw std::runtime_error(path_ + ": journal fdatasync failed: " + std::strerror(errno));
  }
}

}  // namespace mrtb::campaign
