// MemoryTrimPolicy: a trim after a settled burst of session changes, at most
// once a period while changes go on, never for a small burst.
#include "app/memory_trim_policy.hpp"

#include <gtest/gtest.h>

namespace terraloc::service {
namespace {

TEST(MemoryTrimPolicy, SmallBurstNeverTrims) {
  MemoryTrimPolicy p;
  for (double t = 1; t < 200; ++t) EXPECT_FALSE(p.on_tick(999, t));
}

TEST(MemoryTrimPolicy, FirstBurstTrimsAtOnce) {
  MemoryTrimPolicy p;
  EXPECT_EQ(p.on_tick(1500, 1), 1500u);  // no trim yet: the period does not hold it back
  EXPECT_FALSE(p.on_tick(1500, 2));      // nothing new since
}

TEST(MemoryTrimPolicy, LaterBurstWaitsUntilItSettles) {
  MemoryTrimPolicy p(MemoryTrimOptions{1000, 60.0});
  EXPECT_EQ(p.on_tick(1200, 1), 1200u);
  EXPECT_FALSE(p.on_tick(1300, 2));      // 100 since: too few
  EXPECT_FALSE(p.on_tick(2300, 3));      // 1100 since, still changing, within the period
  EXPECT_EQ(p.on_tick(2300, 4), 1100u);  // settled: due
  EXPECT_FALSE(p.on_tick(2300, 5));
}

TEST(MemoryTrimPolicy, OngoingChangesTrimAtMostOncePerPeriod) {
  MemoryTrimPolicy p(MemoryTrimOptions{1000, 60.0});
  std::size_t changes = 0;
  int trims = 0;
  for (int t = 1; t <= 180; ++t) {
    changes += 500;  // never settles
    if (p.on_tick(changes, t)) trims++;
  }
  EXPECT_EQ(trims, 3);  // t = 1 (first), 61, 121
}

TEST(MemoryTrimPolicy, OptionsSetTheThreshold) {
  MemoryTrimPolicy p(MemoryTrimOptions{10, 60.0});
  EXPECT_FALSE(p.on_tick(5, 1));
  EXPECT_FALSE(p.on_tick(9, 2));
  EXPECT_EQ(p.on_tick(12, 3), 12u);
  EXPECT_FALSE(p.on_tick(21, 4));  // 9 since
  EXPECT_FALSE(p.on_tick(23, 5));  // 11 since, still changing, within the period
  EXPECT_EQ(p.on_tick(23, 6), 11u);
}

TEST(MemoryTrimPolicy, ChangesCountOpensEndsRefusalsAndReleases) {
  SessionManagerSummary s;
  s.sessions_opened = 1;
  s.sessions_closed = 2;
  s.sessions_timed_out = 4;
  s.opens_refused = 8;
  s.estimates_released = 16;
  s.answers = 1000;  // not a session change
  EXPECT_EQ(MemoryTrimPolicy::changes_of(s), 31u);
}

}  // namespace
}  // namespace terraloc::service
