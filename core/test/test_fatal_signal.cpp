// The fatal-signal report: a process that dies of SIGSEGV, SIGABRT or a stack overflow first writes the
// summary line (with the allocator call marked on its thread) and a backtrace, then dies of the same
// signal; the summary reads back from the report.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "mrtb/core/fatal_signal.hpp"
#include "support/crash.hpp"

using namespace mrtb;

namespace {

struct Death {
  int status = 0;
  std::string report;
};

// Forks a child that installs the report (to a pipe), marks an allocator call and dies `how`.
Death die(const std::string& how, bool marked = true) {
  int p[2];
  if (::pipe(p) != 0) return {};
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(p[0]);
    install_fatal_signal_report("test-process");
    set_fatal_signal_report_fd(p[1]);
    AllocatorCallScope outer("outbound", "OUTER");
    if (marked) {
      AllocatorCallScope mark("choose_goal", "CRASHY");
      test::crash(how);
    }
    test::crash("segv");  // marked "outbound" of OUTER: the inner scope has ended
    ::_exit(0);
  }
  ::close(p[1]);
  Death d;
  char buf[4096];
  ssize_t n;
  while ((n = ::read(p[0], buf, sizeof buf)) > 0) d.report.append(buf, size_t(n));
  ::close(p[0]);
  ::waitpid(pid, &d.status, 0);
  return d;
}

}  // namespace

TEST(FatalSignal, SegfaultIsReportedWithTheCallAndABacktraceThenKillsBySignal) {
  Death d = die("segv");
  ASSERT_TRUE(WIFSIGNALED(d.status)) << d.status;
  EXPECT_EQ(WTERMSIG(d.status), SIGSEGV);
  EXPECT_EQ(d.report.rfind("test-process: fatal signal 11 (Segmentation fault) in allocator call choose_goal of "
                           "plugin CRASHY, address 0x10, pid ",
                           0),
            0u)
      << d.report;
  EXPECT_NE(d.report.find("\nmrtb: executable " + std::filesystem::read_symlink("/proc/self/exe").string() +
                          "\nmrtb: backtrace (most recent call first):\n"),
            std::string::npos)
      << d.report;
  // A frame line: "<path of this program as started>(+0x...)[0x...]" (or "(symbol+0x...)").
  EXPECT_NE(d.report.find(std::filesystem::read_symlink("/proc/self/exe").filename().string() + "("), std::string::npos)
      << "frames name the program:\n" << d.report;
  EXPECT_NE(d.report.find("mrtb: end of backtrace\n"), std::string::npos) << d.report;
  EXPECT_EQ(fatal_signal_summary(d.report),
            "signal 11 (Segmentation fault) in allocator call choose_goal of plugin CRASHY");
}

TEST(FatalSignal, AbortAndStackOverflowAreReportedToo) {
  Death a = die("abort");
  ASSERT_TRUE(WIFSIGNALED(a.status));
  EXPECT_EQ(WTERMSIG(a.status), SIGABRT);
  EXPECT_EQ(fatal_signal_summary(a.report), "signal 6 (Aborted) in allocator call choose_goal of plugin CRASHY")
      << a.report;
  // On the alternate stack: the overflowed stack cannot run the handler itself.
  Death s = die("stack");
  ASSERT_TRUE(WIFSIGNALED(s.status));
  EXPECT_EQ(WTERMSIG(s.status), SIGSEGV);
  EXPECT_EQ(fatal_signal_summary(s.report), "signal 11 (Segmentation fault) in allocator call choose_goal of plugin CRASHY")
      << s.report;
  EXPECT_NE(s.report.find("mrtb: end of backtrace"), std::string::npos) << s.report.substr(0, 2000);
}

TEST(FatalSignal, TheMarkNestsAndEndsWithItsScope) {
  Death d = die("segv", false);
  ASSERT_TRUE(WIFSIGNALED(d.status));
  EXPECT_EQ(fatal_signal_summary(d.report), "signal 11 (Segmentation fault) in allocator call outbound of plugin OUTER");
}

TEST(FatalSignal, SummaryOfTextsWithoutAReport) {
  EXPECT_EQ(fatal_signal_summary(""), "");
  EXPECT_EQ(fatal_signal_summary("01:02:03 error agent_01: fatal: create participant: Error\n"), "");
  EXPECT_EQ(fatal_signal_summary("log line\nmrtb-agent agent_01: fatal signal 7 (Bus error), address 0x10, pid 5\nx\n"),
            "signal 7 (Bus error)");
  EXPECT_EQ(describe_signal(SIGKILL), "signal 9 (Killed)");
  EXPECT_EQ(describe_signal(SIGSEGV), "signal 11 (Segmentation fault)");
}
