// Helpers shared by the test programs: a per-process scratch folder, a command started with its
// output in a log file, and a file read that a vanishing /proc entry cannot break.
#pragma once

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

namespace mrtb::test {

// The per-process scratch roots (TMP/<prefix>-<pid>) this process made, and the process that made
// them. A test program removes them when it ends with every test passed and keeps them after a
// failure, for a look (tests/support/scratch_cleanup.cpp, linked into every test program).
struct ScratchRoots {
  pid_t owner = 0;
  std::vector<std::string> roots;
};
inline ScratchRoots& scratch_roots() {
  static ScratchRoots r;
  return r;
}

// TMP/<prefix>-<pid>/<name>, emptied and created.
inline std::string scratch_dir(const std::string& prefix, const std::string& name) {
  namespace fs = std::filesystem;
  const fs::path root = fs::temp_directory_path() / (prefix + "-" + std::to_string(::getpid()));
  auto& made = scratch_roots();
  if (made.owner != ::getpid()) made = ScratchRoots{::getpid(), {}};  // a forked child's own list
  if (std::find(made.roots.begin(), made.roots.end(), root.string()) == made.roots.end())
    made.roots.push_back(root.string());
  fs::path p = root / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

enum class LogMode { Truncate, Append };

// In a forked child: standard input, output and error from these descriptors (-1: kept), then execv
// of args[0]; exit status 126 if a descriptor could not be opened, 127 if the program does not start.
[[noreturn]] inline void exec_in_child(const std::vector<std::string>& args, int in, int out, int err) {
  for (int fd : {in, out, err})
    if (fd == -2) ::_exit(126);
  if (in >= 0) ::dup2(in, 0);
  if (out >= 0) ::dup2(out, 1);
  if (err >= 0) ::dup2(err, 2);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  ::execv(argv[0], argv.data());
  ::_exit(127);
}
// A file opened for a child's output (-2 if it cannot be).
inline int open_output(const std::string& path, bool append = false) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | (append ? O_APPEND : O_TRUNC), 0644);
  return fd < 0 ? -2 : fd;
}

// fork + execv of args[0] with stdout and stderr in `log`; returns the child's pid.
inline pid_t spawn_logged(const std::vector<std::string>& args, const std::string& log,
                          LogMode mode = LogMode::Truncate) {
  pid_t pid = ::fork();
  if (pid == 0) {
    const int fd = open_output(log, mode == LogMode::Append);
    exec_in_child(args, -1, fd, fd);
  }
  return pid;
}

#ifdef MRTB_BIN_DIR
// The `mrtb` tool the command-line tests run: MRTB_TEST_MRTB when set (e.g. another build, to show a
// test fails there), else this build's.
inline std::string mrtb_tool() {
  const char* e = std::getenv("MRTB_TEST_MRTB");
  return e && *e ? std::string(e) : std::string(MRTB_BIN_DIR) + "/mrtb";
}
#endif

// Runs args[0] (execv) with its standard output in `out` and its standard error in `err`, standard
// input from /dev/null; returns its exit status (128 + signal if it was killed, -1 if it did not start).
inline int run_command(const std::vector<std::string>& args, const std::string& out, const std::string& err) {
  pid_t pid = ::fork();
  if (pid == 0) {
    const int in = ::open("/dev/null", O_RDONLY);
    exec_in_child(args, in < 0 ? -2 : in, open_output(out), open_output(err));
  }
  if (pid < 0) return -1;
  int st = 0;
  while (::waitpid(pid, &st, 0) < 0)
    if (errno != EINTR) return -1;
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

// What `path` holds; "" when it cannot be opened, and what was read so far when a read fails. For
// /proc/PID/... of processes that may exit meanwhile (any process on the machine): reading such a file
// through std::istreambuf_iterator throws (the read fails with ESRCH).
inline std::string read_file_or_empty(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return {};
  std::string out;
  char buf[4096];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    out.append(buf, size_t(n));
  }
  ::close(fd);
  return out;
}

}  // namespace mrtb::test
