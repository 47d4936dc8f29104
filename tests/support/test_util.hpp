// Helpers shared by the test programs: a per-process scratch folder, and a command started with its
// output in a log file.
#pragma once

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

namespace mrtb::test {

// TMP/<prefix>-<pid>/<name>, emptied and created.
inline std::string scratch_dir(const std::string& prefix, const std::string& name) {
  namespace fs = std::filesystem;
  fs::path p = fs::temp_directory_path() / (prefix + "-" + std::to_string(::getpid())) / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

enum class LogMode { Truncate, Append };

// fork + execv of args[0] with stdout and stderr in `log`; returns the child's pid.
inline pid_t spawn_logged(const std::vector<std::string>& args, const std::string& log,
                          LogMode mode = LogMode::Truncate) {
  pid_t pid = ::fork();
  if (pid == 0) {
    int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | (mode == LogMode::Append ? O_APPEND : O_TRUNC), 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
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
    const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (in < 0 || o < 0 || e < 0) ::_exit(126);
    ::dup2(in, 0);
    ::dup2(o, 1);
    ::dup2(e, 2);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  if (pid < 0) return -1;
  int st = 0;
  while (::waitpid(pid, &st, 0) < 0)
    if (errno != EINTR) return -1;
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

}  // namespace mrtb::test
