// Memory of idle sessions without DDS: a lazy session (no tracker until a
// sample or command needs one) answers, reports and checkpoints exactly as an
// eager one; the manager releases the estimate instance of sessions that
// answered nothing (at once after the open), of idle ones after
// estimate_release_s, and of ended ones, and asks again after an answer.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "map/synth_network.hpp"
#include "session/session_manager.hpp"
#include "session/session_snapshot.hpp"
#include "session/vehicle_session.hpp"

namespace terraloc::service {
namespace {

const AttitudeMap& test_map() {
  static const AttitudeMap m = default_map();
  return m;
}

ControlMsg open_msg(const std::string& id, bool known) {
  ControlMsg o;
  o.vehicle_id = id;
  o.sensor_profile = "HG1700";
  o.t0_s = 0.0;
  o.seed = 7;
  if (known) o.hint = PositionHint{3, 40.0, 2.0, 12.0, 1.0};
  return o;
}

SampleMsg sample(const std::string& id, std::uint64_t k) {
  SampleMsg m;
  m.vehicle_id = id;
  m.seq = k;
  m.t_s = 0.01 * static_cast<double>(k + 1);
  m.pitch_deg = 0.5 * std::sin(0.05 * static_cast<double>(k));
  return m;
}

void expect_same_answer(const EstimateMsg& a, const EstimateMsg& b) {
  EXPECT_EQ(a.verdict, b.verdict);
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.segment, b.segment);
  EXPECT_DOUBLE_EQ(a.s_m, b.s_m);
  EXPECT_DOUBLE_EQ(a.sigma_s_m, b.sigma_s_m);
  EXPECT_DOUBLE_EQ(a.v_mps, b.v_mps);
  EXPECT_DOUBLE_EQ(a.nis, b.nis);
}

class LazySession : public ::testing::TestWithParam<bool> {};

TEST_P(LazySession, ReportsCheckpointsAndAnswersAsAnEagerSession) {
  const SensorCatalog& cat = SensorCatalog::builtin();
  const SessionDefaults defaults;
  const ControlMsg o = open_msg("veh-lazy", GetParam());
  auto lazy = VehicleSession::open(test_map(), cat, defaults, o, nullptr, /*lazy_tracker=*/true);
  auto eager = VehicleSession::open(test_map(), cat, defaults, o);
  ASSERT_TRUE(lazy.ok() && eager.ok());
  EXPECT_FALSE((*lazy)->has_tracker());
  EXPECT_TRUE((*eager)->has_tracker());

  const auto now = VehicleSession::Clock::now();
  const SessionInfo li = (*lazy)->info(now), ei = (*eager)->info(now);
  EXPECT_EQ(li.status, ei.status);
  EXPECT_EQ(li.segment, ei.segment);
  EXPECT_DOUBLE_EQ(li.s_m, ei.s_m);
  EXPECT_DOUBLE_EQ(li.sigma_s_m, ei.sigma_s_m);
  EXPECT_EQ(encode_session_snapshot((*lazy)->snapshot()), encode_session_snapshot((*eager)->snapshot()));
  EXPECT_FALSE((*lazy)->has_tracker()) << "a report or checkpoint must not keep a tracker";

  for (std::uint64_t k = 0; k < 200; ++k) {
    const SampleMsg m = sample(o.vehicle_id, k);
    expect_same_answer((*lazy)->on_sample(m, now), (*eager)->on_sample(m, now));
  }
  EXPECT_TRUE((*lazy)->has_tracker());
  EXPECT_EQ(encode_session_snapshot((*lazy)->snapshot()), encode_session_snapshot((*eager)->snapshot()));
}

TEST_P(LazySession, ACommandBeforeTheFirstSampleActsOnTheTrackerOfTheOpen) {
  const SensorCatalog& cat = SensorCatalog::builtin();
  const SessionDefaults defaults;
  const ControlMsg o = open_msg("veh-cmd", GetParam());
  auto lazy = VehicleSession::open(test_map(), cat, defaults, o, nullptr, true);
  auto eager = VehicleSession::open(test_map(), cat, defaults, o);
  ASSERT_TRUE(lazy.ok() && eager.ok());
  (*lazy)->reinitialize(11);
  (*eager)->reinitialize(11);
  EXPECT_TRUE((*lazy)->has_tracker());
  const auto now = VehicleSession::Clock::now();
  for (std::uint64_t k = 0; k < 50; ++k) {
    const SampleMsg m = sample(o.vehicle_id, k);
    expect_same_answer((*lazy)->on_sample(m, now), (*eager)->on_sample(m, now));
  }
}

INSTANTIATE_TEST_SUITE_P(KnownAndUnknownStart, LazySession, ::testing::Bool());

/// Counts releases per vehicle (worker threads).
struct Releases {
  std::mutex mu;
  std::map<std::string, int> n;
  bool accept = true;
  bool operator()(const std::string& id) {
    std::lock_guard l(mu);
    if (!accept) return false;
    n[id]++;
    return true;
  }
  int of(const std::string& id) {
    std::lock_guard l(mu);
    auto it = n.find(id);
    return it == n.end() ? 0 : it->second;
  }
};

/// Polls `pred` for up to 5 s.
template <typename Pred>
bool eventually(Pred pred) {
  for (int i = 0; i < 500; ++i) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return pred();
}

SessionManagerOptions release_options(double release_s) {
  SessionManagerOptions o;
  o.workers = 2;
  o.inactivity_timeout_s = 0;
  o.estimate_release_s = release_s;
  return o;
}

TEST(EstimateRelease, AnUnansweredOpenIsReleasedAtOnceAnIdleOneAfterTheDelayAnEndedOneAtItsEnd) {
  Releases rel;
  std::atomic<int> answers{0};
  SessionManager mgr(test_map(), SensorCatalog::builtin(), release_options(0.3),
                     [&](const EstimateMsg& e) { answers += e.kind == EstimateKind::kAnswer; });
  mgr.set_release_sink([&](const std::string& id) { return rel(id); });
  ASSERT_TRUE(mgr.submit(open_msg("veh-idle", true)));
  ASSERT_TRUE(mgr.submit(open_msg("veh-busy", true)));
  ASSERT_TRUE(eventually([&] { return rel.of("veh-idle") == 1 && rel.of("veh-busy") == 1; }));

  // An answer registers the instance again; silent past the delay it is released again.
  for (std::uint64_t k = 0; k < 5; ++k) ASSERT_TRUE(mgr.submit(sample("veh-busy", k)));
  ASSERT_TRUE(eventually([&] { return answers.load() == 5; }));
  ASSERT_TRUE(eventually([&] { return rel.of("veh-busy") == 2; }));
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // > one sweep: nothing new to release
  EXPECT_EQ(rel.of("veh-busy"), 2);
  EXPECT_EQ(rel.of("veh-idle"), 1);

  // A sample that opens its session implicitly is answered at once: no release in between.
  ASSERT_TRUE(mgr.submit(sample("veh-implicit", 0)));
  ASSERT_TRUE(eventually([&] { return answers.load() == 6; }));
  EXPECT_EQ(rel.of("veh-implicit"), 0);

  ControlMsg close = open_msg("veh-idle", true);
  close.kind = ControlKind::kClose;
  ASSERT_TRUE(mgr.submit(close));
  ASSERT_TRUE(eventually([&] { return rel.of("veh-idle") == 2; }));  // after its close event
  mgr.drain_and_stop();
  EXPECT_EQ(mgr.summary().estimates_released, static_cast<std::size_t>(rel.of("veh-idle") + rel.of("veh-busy") +
                                                                       rel.of("veh-implicit")));
}

TEST(EstimateRelease, ARefusedReleaseIsAskedAgainAndZeroNeverReleases) {
  Releases rel;
  rel.accept = false;  // a muted standby
  {
    SessionManager mgr(test_map(), SensorCatalog::builtin(), release_options(0.1), [](const EstimateMsg&) {});
    mgr.set_release_sink([&](const std::string& id) { return rel(id); });
    ASSERT_TRUE(mgr.submit(open_msg("veh-muted", true)));
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    {
      std::lock_guard l(rel.mu);
      rel.accept = true;
    }
    ASSERT_TRUE(eventually([&] { return rel.of("veh-muted") == 1; }));  // the next sweep
    mgr.drain_and_stop();
  }
  Releases never;
  SessionManager mgr(test_map(), SensorCatalog::builtin(), release_options(0), [](const EstimateMsg&) {});
  mgr.set_release_sink([&](const std::string& id) { return never(id); });
  ASSERT_TRUE(mgr.submit(open_msg("veh-kept", true)));
  ControlMsg close = open_msg("veh-kept", true);
  close.kind = ControlKind::kClose;
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));
  ASSERT_TRUE(mgr.submit(close));
  mgr.drain_and_stop();
  EXPECT_EQ(never.of("veh-kept"), 0);
  EXPECT_EQ(mgr.summary().estimates_released, 0u);
}

TEST(EstimateRelease, NegativeOrNonFiniteDelayIsRefusedByName) {
  std::string why;
  SessionManagerOptions o;
  o.estimate_release_s = -1;
  why = o.IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("estimate_release_s"), std::string::npos);
  o.estimate_release_s = NAN;
  EXPECT_FALSE(o.IsValid());
  o.estimate_release_s = 0;
  EXPECT_EQ(o.IsValid().error(), "");
}

}  // namespace
}  // namespace terraloc::service
