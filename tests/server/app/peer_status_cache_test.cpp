// PeerStatusCache without DDS: which peer statuses are kept, how long a
// closed one stays, and the resume hint's clamps and floors.
#include "app/peer_status_cache.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "map/synth_network.hpp"

namespace terraloc::service {
namespace {

using Clock = PeerStatusCache::Clock;
using std::chrono::seconds;

const AttitudeMap& test_map() {
  static const AttitudeMap m = default_map();
  return m;
}

SessionStatusMsg status(const std::string& vehicle, const std::string& server, bool open = true) {
  SessionStatusMsg m;
  m.vehicle_id = vehicle;
  m.server_id = server;
  m.open = open;
  m.segment = 0;
  m.s_m = 10.0;
  m.sigma_s_m = 1.0;
  m.v_mps = 12.0;
  m.last_sample_t_s = 42.0;
  return m;
}

void feed(PeerStatusCache& c, std::vector<SessionStatusMsg> batch, Clock::time_point now) {
  c.on_status(batch, now);
}

TEST(PeerStatusCache, OwnStatusesAreIgnored) {
  PeerStatusCache c("me");
  const auto t0 = Clock::now();
  feed(c, {status("v", "me")}, t0);
  EXPECT_EQ(c.open_count(), 0u);
  EXPECT_FALSE(c.resume_hint("v", test_map(), t0));
}

TEST(PeerStatusCache, HintComesFromThePeersLastStatus) {
  PeerStatusCache c("me");
  const auto t0 = Clock::now();
  feed(c, {status("v", "peer")}, t0);
  const auto r = c.resume_hint("v", test_map(), t0);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->from_server, "peer");
  EXPECT_EQ(r->hint.hint.segment, 0u);
  EXPECT_DOUBLE_EQ(r->hint.hint.s_m, 10.0);
  EXPECT_DOUBLE_EQ(r->hint.hint.v_mps, 12.0);
  EXPECT_DOUBLE_EQ(r->hint.t_s, 42.0);
  EXPECT_FALSE(c.resume_hint("other", test_map(), t0));
}

TEST(PeerStatusCache, SigmaFloorsAreTheNamedDefaults) {
  const PeerStatusOptions o;
  EXPECT_DOUBLE_EQ(o.min_sigma_s_m, 5.0);
  EXPECT_DOUBLE_EQ(o.sigma_v_mps, 3.0);
  EXPECT_EQ(o.closed_kept, seconds(30));
  PeerStatusCache c("me");
  const auto t0 = Clock::now();
  auto narrow = status("v", "peer");
  narrow.sigma_s_m = 0.5;
  auto wide = status("w", "peer");
  wide.sigma_s_m = 20.0;
  feed(c, {narrow, wide}, t0);
  EXPECT_DOUBLE_EQ(c.resume_hint("v", test_map(), t0)->hint.hint.sigma_s_m, 5.0);
  EXPECT_DOUBLE_EQ(c.resume_hint("w", test_map(), t0)->hint.hint.sigma_s_m, 20.0);
  EXPECT_DOUBLE_EQ(c.resume_hint("v", test_map(), t0)->hint.hint.sigma_v_mps, 3.0);
}

TEST(PeerStatusCache, FloorsAreConfigurable) {
  PeerStatusOptions o;
  o.min_sigma_s_m = 8.0;
  o.sigma_v_mps = 1.5;
  PeerStatusCache c("me", o);
  const auto t0 = Clock::now();
  feed(c, {status("v", "peer")}, t0);
  const auto r = c.resume_hint("v", test_map(), t0);
  ASSERT_TRUE(r);
  EXPECT_DOUBLE_EQ(r->hint.hint.sigma_s_m, 8.0);
  EXPECT_DOUBLE_EQ(r->hint.hint.sigma_v_mps, 1.5);
}

TEST(PeerStatusCache, PositionIsClampedToTheSegmentAndSpeedToZero) {
  PeerStatusCache c("me");
  const auto t0 = Clock::now();
  auto past_end = status("v", "peer");
  past_end.s_m = 1e7;
  past_end.v_mps = -3.0;
  auto before_start = status("w", "peer");
  before_start.s_m = -4.0;
  feed(c, {past_end, before_start}, t0);
  const auto r = c.resume_hint("v", test_map(), t0);
  ASSERT_TRUE(r);
  EXPECT_DOUBLE_EQ(r->hint.hint.s_m, test_map().segment(0).length_m);
  EXPECT_DOUBLE_EQ(r->reported_s_m, 1e7);
  EXPECT_DOUBLE_EQ(r->hint.hint.v_mps, 0.0);
  EXPECT_DOUBLE_EQ(c.resume_hint("w", test_map(), t0)->hint.hint.s_m, 0.0);
}

TEST(PeerStatusCache, NoHintOffTheMapOrWithoutASampleTime) {
  PeerStatusCache c("me");
  const auto t0 = Clock::now();
  auto off_map = status("v", "peer");
  off_map.segment = static_cast<std::uint32_t>(test_map().segment_count());
  auto no_sample = status("w", "peer");
  no_sample.last_sample_t_s = std::numeric_limits<double>::quiet_NaN();
  feed(c, {off_map, no_sample}, t0);
  EXPECT_FALSE(c.resume_hint("v", test_map(), t0));
  EXPECT_FALSE(c.resume_hint("w", test_map(), t0));
}

TEST(PeerStatusCache, ClosedStatusServesHintsUntilItExpires) {
  PeerStatusCache c("me");
  const auto t0 = Clock::now();
  feed(c, {status("v", "peer")}, t0);
  feed(c, {status("v", "peer", false)}, t0 + seconds(1));
  EXPECT_EQ(c.open_count(), 0u);
  EXPECT_EQ(c.closed_count(), 1u);
  EXPECT_TRUE(c.resume_hint("v", test_map(), t0 + seconds(31)));   // 30 s after the close
  EXPECT_FALSE(c.resume_hint("v", test_map(), t0 + seconds(32)));  // past closed_kept
  feed(c, {}, t0 + seconds(32));                                   // the next batch drops it
  EXPECT_EQ(c.closed_count(), 0u);
}

TEST(PeerStatusCache, CloseFromAnotherServerDoesNotDropTheStatus) {
  PeerStatusCache c("me");
  const auto t0 = Clock::now();
  feed(c, {status("v", "new-owner")}, t0);
  feed(c, {status("v", "old-owner", false)}, t0);  // the old owner's late close
  EXPECT_EQ(c.open_count(), 1u);
  EXPECT_EQ(c.resume_hint("v", test_map(), t0)->from_server, "new-owner");
}

TEST(PeerStatusCache, ReopenReplacesTheClosedStatus) {
  PeerStatusCache c("me");
  const auto t0 = Clock::now();
  feed(c, {status("v", "a")}, t0);
  feed(c, {status("v", "a", false)}, t0);
  auto again = status("v", "b");
  again.s_m = 30.0;
  feed(c, {again}, t0);
  EXPECT_EQ(c.closed_count(), 0u);
  const auto r = c.resume_hint("v", test_map(), t0 + seconds(60));  // open: no expiry
  ASSERT_TRUE(r);
  EXPECT_EQ(r->from_server, "b");
  EXPECT_DOUBLE_EQ(r->hint.hint.s_m, 30.0);
}

}  // namespace
}  // namespace terraloc::service
