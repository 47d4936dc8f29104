// Helpers shared by the test programs: a per-process scratch folder, and a command started with its
// output in a log file.
#pragma once

#include <fcntl.h>
#include <unistd.h>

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

}  // namespace mrtb::test
