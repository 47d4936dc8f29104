#include "internal.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <atomic>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include "mrtb/core/errors.hpp"
#include "mrtb/link/common.hpp"
#include "mrtb/orchestrator/signals.hpp"
#include "mrtb/sim/tables.hpp"
#include "mrtb/world/outcome_io.hpp"

extern char** environ;

namespace mrtb::dds {

namespace fs = std::filesystem;

DomainLease::~DomainLease() {
  if (fd >= 0) ::close(fd);
}

void DomainLease::acquire(int base, double timeout_s) {
  std::vector<int> cand;
  for (int d = base; d < base + 100 && d <= 232; ++d)
    if (d <= 101 || d >= 215) cand.push_back(d);
  if (cand.empty())
    throw InputError("testbed.domain_base: no usable DDS domain id in [" + std::to_string(base) + ", " +
                     std::to_string(base + 100) + ")");
  const char* dir = "/tmp/mrtb-domains";
  ::mkdir(dir, 01777);
  ::chmod(dir, 01777);
  static std::atomic<unsigned> counter{0};
  const unsigned start = unsigned(::getpid()) * 7u + counter++;
  const int64_t deadline = now_ns() + int64_t(timeout_s * 1e9);
  for (;;) {
    for (size_t k = 0; k < cand.size(); ++k) {
      int d = cand[(start + k) % cand.size()];
      std::string path = std::string(dir) + "/" + std::to_string(d) + ".lock";
      int f = ::open(path.c_str(), O_RDWR | O_CREAT, 0666);  // deliberately inherited by the run's children
      if (f < 0) continue;
      if (::flock(f, LOCK_EX | LOCK_NB) == 0) {
        fd = f;
        domain = d;
        return;
      }
      ::close(f);
    }
    if (now_ns() > deadline) throw std::runtime_error("no free DDS domain id (all of /tmp/mrtb-domains locked)");
    if (stop_requested()) throw std::runtime_error(interrupted_text());
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

}  // namespace mrtb::dds
