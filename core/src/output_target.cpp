#include "mrtb/core/output_target.hpp"

#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <random>
#include <regex>
#include <set>

#include "mrtb/core/errors.hpp"

namespace mrtb {
namespace fs = std::filesystem;

OutputTarget file_target(std::string option, std::string what, std::string path, bool force,
                         std::vector<std::string> inputs) {
  OutputTarget t;
  t.option = std::move(option);
  t.what = std::move(what);
  t.path = std::move(path);
  t.folder = false;
  t.force = force;
  t.inputs = std::move(inputs);
  return t;
}

fs::path target_path(const std::string& path) {
  fs::path p = fs::absolute(path).lexically_normal();
  if (p.filename().empty() && p.has_parent_path() && p != p.root_path()) p = p.parent_path();
  return p;
}

namespace {

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

// An absent target: every ancestor that exists must be a folder (making the path must not fail half-way).
std::string why_not_creatable(const fs::path& p) {
  std::error_code ec;
  for (fs::path a = p.parent_path(); !a.empty(); a = a.parent_path()) {
    const auto st = fs::status(a, ec);
    if (fs::exists(st)) return fs::is_directory(st) ? "" : quoted(a) + " is not a folder";
    if (a == a.root_path()) break;
  }
  return "";
}

// Input paths as the file system resolves them (links followed), so that a link cannot hide one.
fs::path resolved(const fs::path& p) {
  std::error_code ec;
  fs::path r = fs::weakly_canonical(fs::absolute(p), ec);
  return ec ? p.lexically_normal() : r;
}

bool is_within(const fs::path& inner, const fs::path& outer) {
  auto [o, i] = std::mismatch(outer.begin(), outer.end(), inner.begin(), inner.end());
  return o == outer.end();
}

// The target (not a link: checked before) is one of the inputs or a folder above one.
std::string why_input(const fs::path& p, const std::vector<std::string>& inputs) {
  const fs::path t = resolved(p.parent_path()) / p.filename();
  for (auto& in : inputs) {
    if (in.empty()) continue;
    const fs::path i = resolved(in);
    if (i == t) return "it is an input of this command; refusing to write over what it reads";
    if (is_within(i, t))
      return "it holds " + quoted(i) + ", an input of this command; refusing to write over what it reads";
  }
  return "";
}

std::string errno_text(int e) { return std::strerror(e); }

}  // namespace

std::string why_not_writable(const OutputTarget& t) {
  if (t.path.empty()) return std::string("the path is empty (give a ") + (t.folder ? "folder)" : "file)");
  const fs::path p = target_path(t.path);
  struct stat st {};
  if (::lstat(p.c_str(), &st) != 0) {
    const int e = errno;
    if (e == ENOENT || e == ENOTDIR) return why_not_creatable(p);
    return "cannot inspect it: " + errno_text(e);
  }
  if (S_ISLNK(st.st_mode)) {
    std::error_code ec;
    const fs::path to = fs::read_symlink(p, ec);
    const bool dangling = !fs::exists(p, ec);
    return "it is a symbolic link (to " + quoted(to) + (dangling ? ", which does not exist" : "") +
           "); refusing to write through it (give the real path)";
  }
  if (std::string why = why_input(p, t.inputs); !why.empty()) return why;
  if (st.st_uid != ::geteuid())
    return "it belongs to another user (uid " + std::to_string(st.st_uid) + "); refusing to replace it";
  if (t.folder) {
    if (!S_ISDIR(st.st_mode)) return "it is a file, not a folder; refusing to replace it";
    std::error_code ec;
    if (fs::is_empty(p, ec)) return "";
    if (ec) return "cannot read it: " + ec.message();
    if (!t.earlier)
      return "it is a folder that is not empty; refusing to write into it (choose another folder, or empty it)";
    return t.earlier(p, t.force);
  }
  if (S_ISDIR(st.st_mode)) return "it is a folder, not a file; refusing to replace it";
  if (!S_ISREG(st.st_mode)) return "it is not a regular file; refusing to replace it";
  if (!t.force) return "the file exists; refusing to replace it (use --force to replace it, or choose another name)";
  return "";
}

namespace {

// "OPTION: WHAT /abs/path: why"
std::string target_message(const OutputTarget& t, const std::string& why) {
  std::string head = t.option.empty() ? "" : t.option + ": ";
  head += t.what + " " + (t.path.empty() ? std::string("''") : target_path(t.path).string());
  return head + ": " + why;
}

}  // namespace

void check_writable(const OutputTarget& t) {
  if (const std::string why = why_not_writable(t); !why.empty()) throw InputError(target_message(t, why));
}

namespace {

void write_all(int fd, const std::string& text, const fs::path& path) {
  size_t off = 0;
  while (off < text.size()) {
    const ssize_t n = ::write(fd, text.data() + off, text.size() - off);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw std::runtime_error("write failed: " + path.string() + ": " + errno_text(errno));
    off += size_t(n);
  }
}

// A new file (never an existing one, never through a link); -1 and errno when it cannot be made.
int open_new(const fs::path& path) {
  return ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
}

// Writes and closes `fd`, a new file at `path`; the file is removed if that fails.
void fill_new_file(int fd, const fs::path& path, const std::string& text, bool durable) {
  try {
    write_all(fd, text, path);
    if (durable && ::fsync(fd) != 0)
      throw std::runtime_error("write failed: " + path.string() + ": " + errno_text(errno));
  } catch (...) {
    ::close(fd);
    ::unlink(path.c_str());
    throw;
  }
  if (::close(fd) != 0) {
    const int e = errno;
    ::unlink(path.c_str());
    throw std::runtime_error("write failed: " + path.string() + ": " + errno_text(e));
  }
}

}  // namespace

void sync_folder(const fs::path& dir) {
  const int dfd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

void write_new_file(const fs::path& path, const std::string& text, bool durable) {
  const int fd = open_new(path);
  if (fd < 0) throw std::runtime_error("cannot write " + path.string() + ": " + errno_text(errno));
  fill_new_file(fd, path, text, durable);
}

void write_output_file(const OutputTarget& t, const std::string& text) {
  check_writable(t);
  const fs::path p = target_path(t.path);
  fs::create_directories(p.parent_path());
  // A temporary name of our own beside the target (never an existing file: O_EXCL).
  fs::path tmp;
  int fd = -1;
  for (int k = 0; fd < 0; ++k) {
    tmp = p.parent_path() /
          ("." + p.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(k));
    fd = open_new(tmp);
    if (fd < 0 && (errno != EEXIST || k >= 100))
      throw std::runtime_error("cannot write " + tmp.string() + ": " + errno_text(errno));
  }
  fill_new_file(fd, tmp, text, true);
  try {
    place_output_file(t, tmp);
  } catch (...) {
    ::unlink(tmp.c_str());
    throw;
  }
}

void place_output_file(const OutputTarget& t, const fs::path& from) {
  const fs::path p = target_path(t.path);
  int rc;
  if (t.force) {
    rc = ::rename(from.c_str(), p.c_str());
  } else {
    rc = ::renameat2(AT_FDCWD, from.c_str(), AT_FDCWD, p.c_str(), RENAME_NOREPLACE);
    if (rc != 0 && (errno == EINVAL || errno == ENOSYS)) {  // a file system without it: link never replaces
      rc = ::link(from.c_str(), p.c_str());
      if (rc == 0) ::unlink(from.c_str());
    }
  }
  if (rc != 0) {
    const int e = errno;
    if (e == EEXIST)
      throw InputError(target_message(t, "a file appeared there while mrtb was writing; refusing to replace it"));
    throw std::runtime_error(target_message(t, "cannot put the file in place: " + errno_text(e)));
  }
  sync_folder(p.parent_path());
}

// ---------------- the folder marker ----------------

std::string new_folder_id() {
  unsigned char b[16];
  size_t got = 0;
  while (got < sizeof b) {
    const ssize_t n = ::getrandom(b + got, sizeof b - got, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    got += size_t(n);
  }
  if (got < sizeof b) {
    std::random_device rd;
    for (auto& c : b) c = static_cast<unsigned char>(rd());
  }
  static const char* hex = "0123456789abcdef";
  std::string s;
  for (unsigned char c : b) {
    s += hex[c >> 4];
    s += hex[c & 15];
  }
  return s;
}

std::optional<FolderMarker> read_folder_marker(const fs::path& folder) {
  const fs::path m = folder / kFolderMarkerFile;
  struct stat st {};
  if (::lstat(m.c_str(), &st) != 0 || !S_ISREG(st.st_mode) || st.st_size > (1 << 20)) return std::nullopt;
  std::ifstream f(m, std::ios::binary);
  std::string line;
  if (!std::getline(f, line)) return std::nullopt;
  static const std::regex head("^mrtb-folder 1 kind=([a-z]+) id=([0-9a-f]{32})$");
  std::smatch sm;
  if (!std::regex_match(line, sm, head)) return std::nullopt;
  FolderMarker fm{sm[1], sm[2], {}};
  while (std::getline(f, line))
    if (!line.empty()) fm.entries.push_back(line);
  return fm;
}

std::string earlier_marked_folder(const fs::path& folder, bool force, const std::string& kind, const std::string& name,
                                  const std::function<bool(const fs::path&, const std::string&)>& confirm) {
  const auto m = read_folder_marker(folder);
  if (!m)
    return "it is a folder that is not empty and not an mrtb " + name + " (no " + kFolderMarkerFile +
           " marker); refusing to replace it (choose another folder, or empty it)";
  if (m->kind != kind) return "it is an mrtb " + m->kind + " folder, not a " + name + "; refusing to replace it";
  if (confirm && !confirm(folder, m->id))
    return std::string("its ") + kFolderMarkerFile + " marker does not match what the folder holds (not a " + name +
           " mrtb wrote); refusing to replace it";
  if (force) return "";
  std::set<std::string> ours(m->entries.begin(), m->entries.end());
  ours.insert(kFolderMarkerFile);
  std::error_code ec;
  for (auto& e : fs::directory_iterator(folder, ec)) {
    const std::string n = e.path().filename().string();
    if (!ours.count(n))
      return "it is an earlier " + name + " that also holds '" + n +
             "', which mrtb did not write; refusing to replace it (move that away, or use --force to replace the " +
             name + " anyway)";
  }
  return "";
}

std::string older_mrtb_folder(const std::string& name, const std::string& evidence) {
  return "it looks like " + name + " of an older mrtb (" + evidence + " but no " + kFolderMarkerFile +
         " marker), which cannot be told from a user's folder; refusing to replace it (remove it yourself, or "
         "choose another folder)";
}

// ---------------- a folder written whole ----------------

namespace {

bool own_real_folder(const fs::path& p) {
  struct stat st {};
  return ::lstat(p.c_str(), &st) == 0 && S_ISDIR(st.st_mode) && st.st_uid == ::geteuid();
}

}  // namespace

void make_real_folders(const fs::path& base, const fs::path& rel) {
  fs::path dir = base;
  for (const auto& part : rel.lexically_normal()) {
    if (part.empty() || part == ".") continue;
    dir /= part;
    if (::mkdir(dir.c_str(), 0755) == 0) continue;
    const int e = errno;
    if (e == EEXIST && own_real_folder(dir)) continue;
    throw std::runtime_error(
        "cannot make the folder " + dir.string() + ": " +
        (e == EEXIST ? std::string("something that is not a folder of this user is there") : errno_text(e)));
  }
}

fs::path make_staging_folder(const fs::path& target, unsigned mode) {
  const std::string prefix = "." + target.filename().string() + ".tmp-";
  // Staging folders of this user's earlier writes of this target that were killed (their pid is gone).
  std::error_code ec;
  for (auto& e : fs::directory_iterator(target.parent_path(), ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(prefix, 0) != 0) continue;
    const std::string pid = n.substr(prefix.size());
    if (pid.empty() || pid.size() > 9 || pid.find_first_not_of("0123456789") != std::string::npos) continue;
    if (::kill(pid_t(std::stol(pid)), 0) != 0 && errno == ESRCH && own_real_folder(e.path()))
      fs::remove_all(e.path(), ec);
  }
  const fs::path tmp = target.parent_path() / (prefix + std::to_string(::getpid()));
  if (::mkdir(tmp.c_str(), mode_t(mode)) != 0) {
    const int e = errno;
    // Left by a killed process that had this pid: ours, so it goes; anything else is not touched.
    if (e != EEXIST || !own_real_folder(tmp))
      throw std::runtime_error("cannot create the staging folder " + tmp.string() + ": " + errno_text(e));
    fs::remove_all(tmp);
    if (::mkdir(tmp.c_str(), mode_t(mode)) != 0)
      throw std::runtime_error("cannot create the staging folder " + tmp.string() + ": " + errno_text(errno));
  }
  return tmp;
}

StagedFolder::StagedFolder(OutputTarget target, std::string kind)
    : target_(std::move(target)), kind_(std::move(kind)), id_(new_folder_id()) {
  target_.folder = true;
  const fs::path p = target_path(target_.path);
  final_ = p.string();
  check_writable(target_);
  fs::create_directories(p.parent_path());
  tmp_ = make_staging_folder(p, 0755).string();
}

StagedFolder::~StagedFolder() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(tmp_, ec);
  }
}

void StagedFolder::commit() {
  std::vector<std::string> names;
  for (auto& e : fs::directory_iterator(tmp_)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  std::string text = "mrtb-folder 1 kind=" + kind_ + " id=" + id_ + "\n";
  for (auto& n : names) text += n + "\n";
  write_new_file(fs::path(tmp_) / kFolderMarkerFile, text, true);
  sync_folder(tmp_);
  // The target may have changed since the start: check it again; if it may no longer be used, the
  // results stay in a sibling folder and the user is told where.
  if (const std::string why = why_not_writable(target_); !why.empty()) {
    const std::string kept = final_ + ".new-" + std::to_string(::getpid());
    fs::rename(tmp_, kept);
    committed_ = true;
    throw InputError(target_message(target_, why) + " (it changed while mrtb was writing; the results are in " + kept +
                     ")");
  }
  const fs::path p(final_);
  std::error_code ec;
  if (fs::exists(fs::symlink_status(p, ec))) {
    const fs::path old = p.parent_path() / ("." + p.filename().string() + ".old-" + std::to_string(::getpid()));
    if (own_real_folder(old)) fs::remove_all(old, ec);  // left by a killed process that had this pid
    fs::rename(p, old);
    fs::rename(tmp_, p);
    fs::remove_all(old, ec);
  } else {
    fs::rename(tmp_, p);
  }
  committed_ = true;
  sync_folder(p.parent_path());
}

}  // namespace mrtb
