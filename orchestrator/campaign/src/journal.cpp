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
#include "mrtb/sim/tables.hpp"
#include "mrtb/world/errors.hpp"

namespace mrtb::campaign {

namespace fs = std::filesystem;

const char* const kTableFiles[kTables] = {"trial_summary.csv",      "system_performance.csv", "robot_performance.csv",
                                          "target_performance.csv", "link_performance.csv",   "drop_trace.csv"};

static const char* kMagic = "MRTB-CAMPAIGN-JOURNAL 1";

std::string JournalHeader::line() const {
  return std::string(kMagic) + " fingerprint=" + fingerprint + " total=" + std::to_string(total) +
         " shard=" + std::to_string(shard_i) + "/" + std::to_string(shard_n) + " campaign=" + campaign + "\n";
}

bool JournalHeader::parse(const std::string& line, JournalHeader& h) {
  if (line.rfind(kMagic, 0) != 0) return false;
  std::istringstream ss(line.substr(std::strlen(kMagic)));
  std::string tok;
  bool fp = false, tot = false, sh = false;
  while (ss >> tok) {
    auto eq = tok.find('=');
    if (eq == std::string::npos) return false;
    std::string k = tok.substr(0, eq), v = tok.substr(eq + 1);
    try {
      if (k == "fingerprint") h.fingerprint = v, fp = true;
      else if (k == "total") h.total = std::stoull(v), tot = true;
      else if (k == "shard") {
        auto sl = v.find('/');
        if (sl == std::string::npos) return false;
        h.shard_i = std::stoi(v.substr(0, sl));
        h.shard_n = std::stoi(v.substr(sl + 1));
        sh = true;
      } else if (k == "campaign") h.campaign = v;
    } catch (...) {
      return false;
    }
  }
  return fp && tot && sh;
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

void put(std::string& out, const std::string& field) {
  out += std::to_string(field.size());
  out += ':';
  out += field;
}

// Reads one length-prefixed field from [p, end); false if malformed.
bool get(const char*& p, const char* end, std::string& field) {
  size_t n = 0;
  const char* q = p;
  while (q < end && *q >= '0' && *q <= '9') n = n * 10 + size_t(*q++ - '0');
  if (q == p || q >= end || *q != ':') return false;
  ++q;
  if (size_t(end - q) < n) return false;
  field.assign(q, n);
  p = q + n;
  return true;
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
  put(p, "S");
  put(p, std::to_string(table));
  put(p, std::to_string(id));
  put(p, header_line);
  return frame(p);
}

std::string encode_run(const RunRecord& r) {
  std::string p;
  size_t est = 128 + r.error.size() + r.run_id.size();
  for (auto& s : r.rows) est += s.size() + 16;
  p.reserve(est);
  put(p, "R");
  put(p, std::to_string(r.index));
  put(p, std::to_string(r.attempt));
  put(p, r.status);
  put(p, r.error);
  put(p, r.run_id);
  char sec[32];
  std::snprintf(sec, sizeof sec, "%.6f", r.seconds);
  put(p, sec);
  for (int t = 0; t < kTables; ++t) {
    put(p, std::to_string(r.schema[size_t(t)]));
    put(p, r.rows[size_t(t)]);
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

JournalContents read_journal(const std::string& path) {
  JournalContents jc;
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path + ": cannot open journal");
  std::string data;
  f.seekg(0, std::ios::end);
  data.resize(size_t(f.tellg()));
  f.seekg(0, std::ios::beg);
  f.read(data.data(), std::streamsize(data.size()));
  data.resize(size_t(f.gcount()));
  jc.file_size = data.size();
  auto nl = data.find('\n');
  if (nl == std::string::npos) {
    // A header torn during creation cannot happen (it is written by rename); treat as not a journal.
    throw InputError(path + ": not a campaign journal (no header line)");
  }
  if (!JournalHeader::parse(data.substr(0, nl), jc.header))
    throw InputError(path + ": not a campaign journal (bad header line)");
  jc.has_header = true;
  size_t pos = nl + 1;
  jc.valid_end = pos;
  const char* base = data.data();
  const size_t n = data.size();
  while (pos < n) {
    // '#' len ' ' hex16 '\n'
    if (base[pos] != '#') break;
    size_t q = pos + 1, len = 0;
    while (q < n && base[q] >= '0' && base[q] <= '9') len = len * 10 + size_t(base[q++] - '0');
    if (q == pos + 1 || q + 18 > n || base[q] != ' ' || base[q + 17] != '\n') break;
    std::string sum(base + q + 1, 16);
    size_t body = q + 18;
    if (body + len + 1 > n || base[body + len] != '\n') break;
    if (hex16(checksum64(base + body, len)) != sum) break;
    const char* p = base + body;
    const char* end = p + len;
    std::string kind;
    if (!get(p, end, kind)) break;
    bool ok = true;
    if (kind == "S") {
      std::string t, id, line;
      long long tv = 0, iv = 0;
      ok = get(p, end, t) && get(p, end, id) && get(p, end, line) && to_long(t, tv) && to_long(id, iv) && tv >= 0 &&
           tv < kTables;
      if (ok) jc.schemas[{int(tv), int(iv)}] = line;
    } else if (kind == "R") {
      RunRecord r;
      std::string idx, att, sec;
      long long iv = 0, av = 0;
      ok = get(p, end, idx) && get(p, end, att) && get(p, end, r.status) && get(p, end, r.error) &&
           get(p, end, r.run_id) && get(p, end, sec) && to_long(idx, iv) && to_long(att, av) && iv >= 0;
      for (int t = 0; ok && t < kTables; ++t) {
        std::string sid;
        long long sv = 0;
        ok = get(p, end, sid) && to_long(sid, sv) && get(p, end, r.rows[size_t(t)]);
        r.schema[size_t(t)] = int(sv);
        if (ok && sv >= 0 && !jc.schemas.count({t, int(sv)})) ok = false;
      }
      if (ok) {
        r.index = size_t(iv);
        r.attempt = int(av);
        r.seconds = std::atof(sec.c_str());
        jc.records.push_back(std::move(r));
      }
    } else {
      ok = false;
    }
    if (!ok) break;
    pos = body + len + 1;
    jc.valid_end = pos;
  }
  return jc;
}

JournalWriter::JournalWriter(const std::string& path, const JournalHeader& header, JournalContents& existing)
    : path_(path) {
  if (!fs::exists(path)) {
    write_file_atomic(path, header.line());
  }
  fd_ = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
  if (fd_ < 0) throw std::runtime_error(path + ": cannot open journal: " + std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd_);
    fd_ = -1;
    throw InputError(path + ": the journal is in use by another running campaign process");
  }
  existing = read_journal(path);
  const auto& h = existing.header;
  if (h.fingerprint != header.fingerprint) {
    ::close(fd_);
    fd_ = -1;
    throw InputError(path + ": this journal was written by a different campaign (campaign '" + h.campaign +
                     "', fingerprint " + h.fingerprint + "; this campaign '" + header.campaign + "' has fingerprint " +
                     header.fingerprint + "). Refusing to mix results: use another output folder (--out) or "
                     "remove the old one");
  }
  if (h.shard_i != header.shard_i || h.shard_n != header.shard_n || h.total != header.total) {
    ::close(fd_);
    fd_ = -1;
    throw InputError(path + ": this journal belongs to shard " + std::to_string(h.shard_i) + "/" +
                     std::to_string(h.shard_n) + ", not shard " + std::to_string(header.shard_i) + "/" +
                     std::to_string(header.shard_n) + "; use the shard's own output folder");
  }
  if (existing.valid_end < existing.file_size) {
    // A torn last record (the process died mid-write): cut it off so new records follow a good one.
    if (::ftruncate(fd_, off_t(existing.valid_end)) != 0)
      throw std::runtime_error(path + ": cannot truncate torn journal tail: " + std::strerror(errno));
    ::fdatasync(fd_);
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
