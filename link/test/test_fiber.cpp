// Fiber: a body suspends midway and goes on where it stopped, resumed by another thread as well;
// its exception reaches the resumer; floating-point state and deep stacks survive the switch.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "mrtb/link/fiber.hpp"

namespace {

TEST(Fiber, SuspendsMidwayAndGoesOnWhereItStopped) {
  std::vector<std::string> log;
  mrtb::Fiber* self = nullptr;
  mrtb::Fiber f([&] {
    log.push_back("a");
    EXPECT_TRUE(self->running_inside());
    self->suspend();
    log.push_back("b");
    self->suspend();
    log.push_back("c");
  });
  self = &f;
  EXPECT_FALSE(f.running_inside());
  EXPECT_TRUE(f.resume());
  EXPECT_EQ(log, (std::vector<std::string>{"a"}));
  EXPECT_TRUE(f.resume());
  EXPECT_EQ(log, (std::vector<std::string>{"a", "b"}));
  EXPECT_FALSE(f.resume());  // ended
  EXPECT_TRUE(f.done());
  EXPECT_EQ(log, (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_FALSE(f.resume());  // stays ended, the body is not run again
  EXPECT_EQ(log.size(), 3u);
}

TEST(Fiber, LocalsSurviveResumesFromOtherThreads) {
  long sum = 0;
  mrtb::Fiber* self = nullptr;
  mrtb::Fiber f([&] {
    double acc = 0.5;  // lives on the fiber's stack across every switch
    for (int i = 1; i <= 100; ++i) {
      acc += std::sqrt(double(i));
      sum += i;
      self->suspend();
    }
    sum += long(acc);
  });
  self = &f;
  int resumes = 0;
  while (!f.done()) {
    std::thread t([&] {
      for (int k = 0; k < 7 && !f.done(); ++k) {
        f.resume();
        ++resumes;
      }
    });
    t.join();
  }
  double want = 0.5;
  for (int i = 1; i <= 100; ++i) want += std::sqrt(double(i));
  EXPECT_EQ(sum, 5050 + long(want));
  EXPECT_EQ(resumes, 101);
}

TEST(Fiber, AnExceptionEndsTheBodyAndReachesTheResumer) {
  mrtb::Fiber* self = nullptr;
  mrtb::Fiber f([&] {
    self->suspend();
    throw std::runtime_error("from the fiber");
  });
  self = &f;
  EXPECT_TRUE(f.resume());
  try {
    f.resume();
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "from the fiber");
  }
  EXPECT_TRUE(f.done());
  EXPECT_FALSE(f.resume());  // rethrown once
}

int depth(mrtb::Fiber& f, int n) {  // ~1 KB of stack per level
  volatile char pad[1024];
  pad[0] = char(n);
  if (n == 0) {
    f.suspend();
    return pad[0];
  }
  return depth(f, n - 1) + 1 + pad[0] * 0;
}

TEST(Fiber, DeepCallsSuspendAtTheBottom) {
  int r = -1;
  mrtb::Fiber* self = nullptr;
  mrtb::Fiber f([&] { r = depth(*self, 2000); }, std::size_t(4) << 20);
  self = &f;
  EXPECT_TRUE(f.resume());
  EXPECT_EQ(r, -1);
  EXPECT_FALSE(f.resume());
  EXPECT_EQ(r, 2000);
}

TEST(Fiber, SuspendOutsideAndResumeInsideAreRefused) {
  mrtb::Fiber* self = nullptr;
  bool refused = false;
  mrtb::Fiber f([&] {
    try {
      self->resume();
    } catch (const std::logic_error&) {
      refused = true;
    }
  });
  self = &f;
  EXPECT_THROW(f.suspend(), std::logic_error);
  EXPECT_FALSE(f.resume());
  EXPECT_TRUE(refused);
}

}  // namespace
