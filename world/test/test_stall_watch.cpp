// The world's stall watch (stall_watch.hpp): the gaps in which the world process itself stood still,
// by hand and with its heartbeat thread in a stopped process.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <thread>

#include "mrtb/link/common.hpp"
#include "mrtb/world/stall_watch.hpp"

using namespace mrtb;

// The stall watch, driven by hand (no heartbeat thread): gaps between ticks longer than kMinNs are
// stalls, less the tick period; a gap still open counts up to now.
TEST(StallWatch, GapsAboveTheThresholdAreStallsAndAnOpenGapCounts) {
  using dds::StallWatch;
  StallWatch w(false);
  const int64_t t0 = dds::mono_ns(), ms = 1000000;
  w.tick(t0);
  for (int i = 1; i <= 10; ++i) w.tick(t0 + i * 20 * ms);
  w.tick(t0 + 200 * ms + StallWatch::kMinNs);  // exactly the threshold: not a stall
  const int64_t t1 = t0 + 200 * ms + StallWatch::kMinNs;
  EXPECT_EQ(w.stalled_ns(t1), 0);
  EXPECT_EQ(w.last_stall_end(t1), 0);
  w.tick(t1 + 3000 * ms);  // stood still 3 s
  const int64_t t2 = t1 + 3000 * ms;
  EXPECT_EQ(w.stalled_ns(t2), 3000 * ms - StallWatch::kTickNs);
  EXPECT_EQ(w.last_stall_end(t2), t2);
  w.tick(t2 + 20 * ms);
  EXPECT_EQ(w.stalled_ns(t2 + 20 * ms), 3000 * ms - StallWatch::kTickNs);
  EXPECT_EQ(w.last_stall_end(t2 + 20 * ms), t2);
  // No tick for a second now: that gap is open and counts already.
  const int64_t t3 = t2 + 20 * ms + 1000 * ms;
  EXPECT_EQ(w.stalled_ns(t3), 3000 * ms - StallWatch::kTickNs + 1000 * ms - StallWatch::kTickNs);
  EXPECT_EQ(w.last_stall_end(t3), t3);
  EXPECT_EQ(w.stalled_ns(t2 + 20 * ms + 100 * ms), 3000 * ms - StallWatch::kTickNs);  // below the threshold
}

// With its heartbeat: a process stopped for a second sees that stall.
TEST(StallWatch, AStoppedProcessSeesItsStall) {
  const pid_t child = ::fork();
  if (child == 0) {
    dds::StallWatch w;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    ::raise(SIGSTOP);  // the parent continues us after a second
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    const int64_t s = w.stalled_ns(dds::mono_ns());
    ::_exit(s >= 800000000 ? 0 : 1);
  }
  ASSERT_GT(child, 0);
  int st = 0;
  ASSERT_EQ(::waitpid(child, &st, WUNTRACED), child);
  ASSERT_TRUE(WIFSTOPPED(st));
  std::this_thread::sleep_for(std::chrono::seconds(1));
  ::kill(child, SIGCONT);
  ASSERT_EQ(::waitpid(child, &st, 0), child);
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << "the stall of a stopped process was not seen";
}
