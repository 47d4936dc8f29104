#include "mrtb/testbed/domain_lease.hpp"

#include <fcntl.h>
#include <netinet/in.h>
#include <sys/file.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <thread>

#include "internal.hpp"
#include "mrtb/core/errors.hpp"
#include "mrtb/orchestrator/signals.hpp"

namespace mrtb::dds {

namespace {

// A directory this user owns and no one else may write (XDG_RUNTIME_DIR's own promise, checked).
bool private_dir(const char* path) {
  const int f = ::open(path, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (f < 0) return false;
  struct stat st {};
  const bool ok = ::fstat(f, &st) == 0 && S_ISDIR(st.st_mode) && st.st_uid == ::geteuid() && !(st.st_mode & 022);
  ::close(f);
  return ok;
}

// Where the lease directory is: its parent folder, its name there, and whether XDG_RUNTIME_DIR gave it.
struct LeasePlace {
  std::string parent, name;
  bool xdg = false;
  std::string path() const { return parent + "/" + name; }
};

LeasePlace lease_place() {
  const char* x = std::getenv("XDG_RUNTIME_DIR");
  if (x && x[0] == '/' && private_dir(x)) return {x, "mrtb", true};
  return {"/tmp", "mrtb-domains-" + std::to_string(::geteuid()), false};
}

[[noreturn]] void refuse(const LeasePlace& at, const std::string& why) {
  throw InputError("DDS domain lease directory " + at.path() + ": " + why +
                   " (it must be a directory only you can write; " +
                   (at.xdg ? "remove it)" : "remove it, or set XDG_RUNTIME_DIR to a directory of your own)"));
}

std::string mode_text(mode_t m) {
  char b[16];
  std::snprintf(b, sizeof b, "%04o", unsigned(m & 07777));
  return b;
}

// Whether some process has bound UDP port `port` (any address).
bool udp_port_taken(int port) {
  const int s = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (s < 0) return false;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_ANY);
  a.sin_port = htons(uint16_t(port));
  const bool taken = ::bind(s, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0 && errno == EADDRINUSE;
  ::close(s);
  return taken;
}

}  // namespace

std::string domain_lease_dir() { return lease_place().path(); }

int open_domain_lease_dir() {
  const LeasePlace at = lease_place();
  const int pfd = ::open(at.parent.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (pfd < 0) refuse(at, "cannot open " + at.parent + ": " + std::strerror(errno));
  if (::mkdirat(pfd, at.name.c_str(), 0700) != 0 && errno != EEXIST) {
    const int e = errno;
    ::close(pfd);
    refuse(at, std::string("cannot create it: ") + std::strerror(e));
  }
  const int dfd = ::openat(pfd, at.name.c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
  const int e = errno;
  struct stat lst {};
  const bool link = dfd < 0 && ::fstatat(pfd, at.name.c_str(), &lst, AT_SYMLINK_NOFOLLOW) == 0 && S_ISLNK(lst.st_mode);
  ::close(pfd);
  if (dfd < 0) refuse(at, link ? "is a symbolic link" : e == ENOTDIR ? "is not a directory" : std::strerror(e));
  struct stat st {};
  std::string why;
  if (::fstat(dfd, &st) != 0)
    why = std::strerror(errno);
  else if (!S_ISDIR(st.st_mode))
    why = "is not a directory";
  else if (st.st_uid != ::geteuid())
    why = "is owned by uid " + std::to_string(st.st_uid) + ", not by you (uid " + std::to_string(::geteuid()) + ")";
  else if (st.st_mode & 077)
    why = "has mode " + mode_text(st.st_mode) + ", which lets others in (at most 0700)";
  if (!why.empty()) {
    ::close(dfd);
    refuse(at, why);
  }
  return dfd;
}

std::vector<int> domain_candidates(int base) {
  std::vector<int> cand;
  for (int d = base; d < base + 100 && d <= 232; ++d)
    if (d <= 101 || d >= 215) cand.push_back(d);
  return cand;
}

DomainLease::~DomainLease() {
  if (fd >= 0) ::close(fd);
}

void DomainLease::acquire(int base, double timeout_s) {
  const std::vector<int> cand = domain_candidates(base);
  if (cand.empty())
    throw InputError("testbed.domain_base: no usable DDS domain id in [" + std::to_string(base) + ", " +
                     std::to_string(base + 100) + ")");
  const int dfd = open_domain_lease_dir();
  const std::string dir = domain_lease_dir();
  static std::atomic<unsigned> counter{0};
  const unsigned start = unsigned(::getpid()) * 7u + counter++;
  const int64_t deadline = now_ns() + int64_t(timeout_s * 1e9);
  for (;;) {
    for (size_t k = 0; k < cand.size(); ++k) {
      const int d = cand[(start + k) % cand.size()];
      const std::string name = std::to_string(d) + ".lock";
      int f = ::openat(dfd, name.c_str(), O_RDWR | O_CREAT | O_NOFOLLOW | O_CLOEXEC, 0600);
      if (f < 0) continue;
      struct stat st {};
      if (::fstat(f, &st) != 0 || !S_ISREG(st.st_mode) || st.st_uid != ::geteuid()) {
        ::close(f);
        continue;
      }
      if (::flock(f, LOCK_EX | LOCK_NB) != 0) {
        ::close(f);
        continue;
      }
      if (udp_port_taken(7410 + 250 * d)) {  // another user's run (or any DDS application) on this id
        ::close(f);
        continue;
      }
      if (f <= 3) {  // above the numbers a child's stdio and control socket take (spawn)
        const int g = ::fcntl(f, F_DUPFD_CLOEXEC, 4);
        ::close(f);
        if (g < 0) continue;
        f = g;
      }
      ::close(dfd);
      fd = f;
      domain = d;
      return;
    }
    if (now_ns() > deadline || stop_requested()) {
      ::close(dfd);
      if (stop_requested()) throw std::runtime_error(interrupted_text());
      throw std::runtime_error("no free DDS domain id in [" + std::to_string(base) + ", " + std::to_string(base + 100) +
                               "): every id locked in " + dir + " or its discovery port in use");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

}  // namespace mrtb::dds
