// The testbed processes' strict command line.
#include <gtest/gtest.h>

#include <cstdio>
#include <vector>

#include "mrtb/description/args.hpp"

using namespace mrtb;

namespace {
struct Vars {
  std::string trial;
  int robot = -1;
  long at = -1;
  double timeout = 10;
  bool session = false;
};

// parse()'s status for `words` (after the program name), stderr captured in `err`.
int run(Vars& v, std::vector<std::string> words, std::string* err = nullptr) {
  ProcessArgs a("mrtb-test", "mrtb-test: a test program", "mrtb 9.9 (abc)");
  a.option("--trial", v.trial, true)
      .option("--robot", v.robot, true)
      .option("--at-event", v.at)
      .option("--sample-timeout", v.timeout)
      .flag("--session", v.session);
  words.insert(words.begin(), "mrtb-test");
  std::vector<char*> argv;
  for (auto& w : words) argv.push_back(w.data());
  testing::internal::CaptureStderr();
  const int rc = a.parse(int(argv.size()), argv.data());
  const std::string e = testing::internal::GetCapturedStderr();
  if (err) *err = e;
  return rc;
}
}  // namespace

TEST(ProcessArgs, ReadsEveryKindOfOption) {
  Vars v;
  EXPECT_EQ(run(v, {"--trial", "/t/trial.yaml", "--robot=3", "--at-event", "-1", "--sample-timeout", "2.5",
                    "--session"}),
            -1);
  EXPECT_EQ(v.trial, "/t/trial.yaml");
  EXPECT_EQ(v.robot, 3);
  EXPECT_EQ(v.at, -1);
  EXPECT_EQ(v.timeout, 2.5);
  EXPECT_TRUE(v.session);
  Vars w;
  EXPECT_EQ(run(w, {"--trial", "x", "--robot", "0"}), -1);
  EXPECT_FALSE(w.session);
  EXPECT_EQ(w.timeout, 10);
}

TEST(ProcessArgs, RefusesInOneLineWithStatus2) {
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--trial", "x", "--robot", "0", "--colour", "red"}, "unknown option --colour"},
      {{"--trial", "x"}, "--robot is required"},
      {{"--trial", "x", "--robot", "zero"}, "--robot must be an integer (got 'zero')"},
      {{"--trial", "x", "--robot", "1", "--sample-timeout", "soon"}, "--sample-timeout must be a number (got 'soon')"},
      {{"--trial", "x", "--robot", "1", "--robot", "2"}, "--robot given twice"},
      {{"--trial", "x", "--robot"}, "--robot needs a value"},
      {{"--trial", "x", "--robot", "1", "--session=yes"}, "--session takes no value"},
      {{"--trial", "x", "--robot", "1", "stray"}, "unexpected argument 'stray'"},
  };
  for (auto& [words, message] : cases) {
    Vars v;
    std::string err;
    EXPECT_EQ(run(v, words, &err), 2) << message;
    EXPECT_EQ(err, "mrtb-test: " + message + " (see mrtb-test --help)\n");
  }
}

TEST(ProcessArgs, HelpAndVersionExit0) {
  Vars v;
  testing::internal::CaptureStdout();
  EXPECT_EQ(run(v, {"--version"}), 0);
  EXPECT_EQ(testing::internal::GetCapturedStdout(), "mrtb 9.9 (abc)\n");
  testing::internal::CaptureStdout();
  EXPECT_EQ(run(v, {"--help"}), 0);
  const std::string help = testing::internal::GetCapturedStdout();
  EXPECT_NE(help.find("mrtb-test: a test program"), std::string::npos);
  EXPECT_NE(help.find("--sample-timeout VALUE"), std::string::npos);
  EXPECT_NE(help.find("--trial VALUE  (required)"), std::string::npos);
}
