// Drawing a figure: gnuplot run as a child process on a script in the output folder.
#include "output_internal.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>
#include <cerrno>
#include <cstring>

namespace mrtb::analysis::output {

namespace fs = std::filesystem;

std::string run_gnuplot(const std::string& gnuplot, const fs::path& dir, const std::string& script) {
  const std::string log = (dir / "gnuplot.log").string();
  const std::string dirs = dir.string();
  const pid_t pid = fork();
  if (pid < 0) return std::string("fork failed: ") + std::strerror(errno);
  if (pid == 0) {
    if (chdir(dirs.c_str()) != 0) _exit(126);
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
      close(fd);
    }
    const int devnull = open("/dev/null", O_RDONLY);
    if (devnull >= 0) {
      dup2(devnull, 0);
      close(devnull);
    }
    execl(gnuplot.c_str(), gnuplot.c_str(), script.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return std::string("waitpid failed: ") + std::strerror(errno);
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return {};
  if (WIFEXITED(status))
    return "gnuplot exited with status " + std::to_string(WEXITSTATUS(status)) + " on " + script + " (see gnuplot.log)";
  return "gnuplot was killed by signal " + std::to_string(WTERMSIG(status)) + " on " + script;
}

}  // namespace mrtb::analysis::output
