// SessionManager without DDS: ordering, answers equal to an offline tracker,
// counted rejections, implicit open, refused open, close and inactivity timeout.
#include "session/session_manager.hpp"
#include "session/bounded_queue.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <sys/resource.h>
#include <thread>

#include "core/random.hpp"
#include "map/synth_network.hpp"
#include "track/drive_sim.hpp"

namespace terraloc::service {
namespace {

const AttitudeMap& test_map() {
  static const AttitudeMap m = default_map();
  return m;
}

/// Collects the sink's output (called from worker threads).
struct Collector {
  std::mutex mu;
  std::condition_variable cv;
  std::vector<EstimateMsg> all;
  void operator()(const EstimateMsg& e) {
    std::lock_guard l(mu);
    all.push_back(e);
    cv.notify_all();
  }
  std::vector<EstimateMsg> of(const std::string& id, EstimateKind k) {
    std::lock_guard l(mu);
    std::vector<EstimateMsg> r;
    for (const auto& e : all)
      if (e.vehicle_id == id && e.kind == k) r.push_back(e);
    return r;
  }
};

std::vector<SampleMsg> drive_samples(const std::string& id, std::uint64_t seed, std::size_t n,
                                     Drive* out = nullptr) {
  DriveOptions d;
  d.duration_s = static_cast<double>(n) / d.rate_hz;
  auto dr = simulate_drive(test_map(), d, seed);
  EXPECT_TRUE(dr.ok());
  Rng rng(seed + 100);
  std::vector<SampleMsg> v;
  for (std::size_t k = 0; k < dr->samples.size() && k < n; ++k) {
    const TruthSample& t = dr->samples[k];
    SampleMsg m;
    m.vehicle_id = id;
    m.seq = k;
    m.t_s = t.t_s;
    m.pitch_deg = t.pitch_deg + 0.02 * rng.normal();
    m.has_roll = std::isfinite(t.roll_deg);
    m.roll_deg = m.has_roll ? t.roll_deg : 0.0;
    v.push_back(m);
  }
  if (out) *out = std::move(dr).value();
  return v;
}

ControlMsg known_open(const std::string& id, const Drive& dr) {
  ControlMsg o;
  o.vehicle_id = id;
  o.sensor_profile = "HG1700";
  o.t0_s = dr.samples.front().t_s - 0.01;
  o.hint =
      PositionHint{dr.samples.front().segment, dr.samples.front().s_m, 2.0, dr.samples.front().v_mps, 1.0};
  return o;
}

/// A small fleet: `n` samples of each vehicle's simulated drive (seed
/// seed0 + i) and its known-start open.
struct Fleet {
  std::vector<std::vector<SampleMsg>> samples;
  std::vector<ControlMsg> opens;
};
Fleet make_fleet(const std::vector<std::string>& ids, std::uint64_t seed0, std::size_t n) {
  Fleet f;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    Drive dr;
    f.samples.push_back(drive_samples(ids[i], seed0 + i, n, &dr));
    f.opens.push_back(known_open(ids[i], dr));
  }
  return f;
}

SessionManagerOptions options(std::size_t workers) {
  SessionManagerOptions o;
  o.workers = workers;
  o.inactivity_timeout_s = 0;
  return o;
}

TEST(SessionManager, AnswersEverySampleInOrderAndMatchesOfflineTracker) {
  Collector out;
  const SensorCatalog& cat = SensorCatalog::builtin();
  std::vector<std::string> ids = {"veh-a", "veh-b", "veh-c", "veh-d"};
  const Fleet fleet = make_fleet(ids, 10, 300);
  const auto& samples = fleet.samples;
  const auto& opens = fleet.opens;
  {
    SessionManager mgr(test_map(), cat, options(3), [&](const EstimateMsg& e) { out(e); });
    for (const auto& o : opens) ASSERT_TRUE(mgr.submit(o));
    for (std::size_t k = 0; k < 300; ++k)
      for (std::size_t i = 0; i < ids.size(); ++i) ASSERT_TRUE(mgr.submit(samples[i][k]));
    mgr.drain_and_stop();
    EXPECT_EQ(mgr.summary().answers, 4u * 300u);
  }
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const auto got = out.of(ids[i], EstimateKind::kAnswer);
    ASSERT_EQ(got.size(), 300u);
    auto topt = tracker_options_for_open(opens[i], cat, SessionDefaults{});
    ASSERT_TRUE(topt.ok());
    TerrainTracker offline(test_map(), *topt);
    const PositionHint& h = *opens[i].hint;
    offline.start_known(h.segment, h.s_m, h.sigma_s_m, h.v_mps, h.sigma_v_mps, opens[i].t0_s);
    for (std::size_t k = 0; k < 300; ++k) {
      EXPECT_EQ(got[k].seq, k);
      offline.step(to_tracker_sample(samples[i][k]));
      const TrackEstimate e = offline.estimate();
      EXPECT_EQ(got[k].segment, e.segment);
      EXPECT_DOUBLE_EQ(got[k].s_m, e.s_m);
      EXPECT_DOUBLE_EQ(got[k].sigma_s_m, e.sigma_s_m);
    }
  }
}

TEST(BoundedQueue, PushAllWaitsForRoomKeepsOrderAndStopsWhenClosedOrTimedOut) {
  BoundedQueue<int> q(4);
  std::vector<int> got;
  std::thread consumer([&] {
    std::vector<int> part;
    while (got.size() < 10 && q.pop_all(part, std::chrono::milliseconds(100)))
      got.insert(got.end(), part.begin(), part.end());
  });
  std::vector<int> items(10);
  for (int i = 0; i < 10; ++i) items[static_cast<std::size_t>(i)] = i;
  EXPECT_EQ(q.push_all(items, std::chrono::seconds(5)), 10u);  // more than the capacity: waits for room
  consumer.join();
  EXPECT_EQ(got, items);
  // Nobody consumes: the first 4 fit, the rest time out and stay with the caller.
  BoundedQueue<int> full(4);
  EXPECT_EQ(full.push_all(items, std::chrono::milliseconds(20)), 4u);
  full.close();
  std::vector<int> more{1, 2};
  EXPECT_EQ(full.push_all(more, std::chrono::milliseconds(20)), 0u);
}

TEST(SessionManager, BatchSubmitAnswersLikeOneByOneAndDropsBadIds) {
  Collector one, many;
  const SensorCatalog& cat = SensorCatalog::builtin();
  std::vector<std::string> ids = {"veh-a", "veh-b", "veh-c", "veh-d", "veh-e"};
  const Fleet fleet = make_fleet(ids, 20, 200);
  const auto& samples = fleet.samples;
  const auto& opens = fleet.opens;
  {
    SessionManager mgr(test_map(), cat, options(2), [&](const EstimateMsg& e) { one(e); });
    for (const auto& o : opens) ASSERT_TRUE(mgr.submit(o));
    for (std::size_t k = 0; k < 200; ++k)
      for (std::size_t i = 0; i < ids.size(); ++i) ASSERT_TRUE(mgr.submit(samples[i][k]));
    mgr.drain_and_stop();
  }
  std::size_t queued = 0;
  {
    SessionManager mgr(test_map(), cat, options(2), [&](const EstimateMsg& e) { many(e); });
    for (const auto& o : opens) ASSERT_TRUE(mgr.submit(o));
    // Batches of 10 rounds of every vehicle, each with one bad id in it.
    for (std::size_t k0 = 0; k0 < 200; k0 += 10) {
      std::vector<SampleMsg> batch;
      for (std::size_t k = k0; k < k0 + 10; ++k)
        for (std::size_t i = 0; i < ids.size(); ++i) batch.push_back(samples[i][k]);
      SampleMsg bad = samples[0][k0];
      bad.vehicle_id.clear();
      batch.insert(batch.begin() + 3, bad);
      queued += mgr.submit(batch);
      EXPECT_TRUE(batch.empty());
    }
    mgr.drain_and_stop();
    EXPECT_EQ(mgr.summary().dropped_bad_id, 20u);
    EXPECT_EQ(mgr.summary().answers, 5u * 200u);
  }
  EXPECT_EQ(queued, 5u * 200u);
  for (const auto& id : ids) {
    const auto a = one.of(id, EstimateKind::kAnswer), b = many.of(id, EstimateKind::kAnswer);
    ASSERT_EQ(a.size(), 200u);
    ASSERT_EQ(b.size(), 200u);
    for (std::size_t k = 0; k < a.size(); ++k) {
      EXPECT_EQ(b[k].seq, k);
      EXPECT_EQ(a[k].segment, b[k].segment);
      EXPECT_DOUBLE_EQ(a[k].s_m, b[k].s_m);
    }
  }
}

TEST(SessionManager, CountsRejectionsPerReason) {
  Collector out;
  SessionManager mgr(test_map(), SensorCatalog::builtin(), options(1), [&](const EstimateMsg& e) { out(e); });
  Drive dr;
  auto s = drive_samples("veh-r", 3, 20, &dr);
  ASSERT_TRUE(mgr.submit(known_open("veh-r", dr)));
  s[5].pitch_deg = NAN;
  s[6].has_roll = true;
  s[6].roll_deg = INFINITY;
  s[7].has_speed = true;
  s[7].speed_mps = -3;
  s[9].t_s = s[8].t_s;  // not increasing
  for (const auto& m : s) mgr.submit(m);
  SampleMsg long_id = s[0];
  long_id.vehicle_id = std::string(33, 'x');
  EXPECT_FALSE(mgr.submit(long_id));
  mgr.drain_and_stop();
  const auto sum = mgr.summary();
  EXPECT_EQ(sum.answers, 20u);
  EXPECT_EQ(sum.dropped_bad_id, 1u);
  EXPECT_EQ(sum.samples.rejected[static_cast<std::size_t>(RejectReason::kNonFinitePitch)], 1u);
  EXPECT_EQ(sum.samples.rejected[static_cast<std::size_t>(RejectReason::kNonFiniteRoll)], 1u);
  EXPECT_EQ(sum.samples.rejected[static_cast<std::size_t>(RejectReason::kBadSpeed)], 1u);
  EXPECT_EQ(sum.samples.rejected[static_cast<std::size_t>(RejectReason::kTimeNotIncreasing)], 1u);
  const auto answers = out.of("veh-r", EstimateKind::kAnswer);
  ASSERT_EQ(answers.size(), 20u);
  EXPECT_EQ(answers[5].verdict, static_cast<std::uint8_t>(SampleVerdict::kRejectedInput));
  EXPECT_EQ(answers[9].verdict, static_cast<std::uint8_t>(SampleVerdict::kRejectedTime));
}

TEST(SessionManager, UnknownVehicleIsOpenedByItsFirstSample) {
  Collector out;
  SessionManager mgr(test_map(), SensorCatalog::builtin(), options(2), [&](const EstimateMsg& e) { out(e); });
  for (const auto& m : drive_samples("stranger", 4, 10)) mgr.submit(m);
  mgr.drain_and_stop();
  EXPECT_EQ(out.of("stranger", EstimateKind::kOpened).size(), 1u);
  EXPECT_EQ(out.of("stranger", EstimateKind::kAnswer).size(), 10u);
}

TEST(SessionManager, RefusesUnknownSensorProfile) {
  Collector out;
  SessionManager mgr(test_map(), SensorCatalog::builtin(), options(1), [&](const EstimateMsg& e) { out(e); });
  ControlMsg o;
  o.vehicle_id = "veh-x";
  o.sensor_profile = "NoSuchGyro";
  mgr.submit(o);
  mgr.drain_and_stop();
  EXPECT_EQ(out.of("veh-x", EstimateKind::kRefused).size(), 1u);
  EXPECT_EQ(mgr.summary().opens_refused, 1u);
}

// sessions.max_sessions: a new vehicle past the cap is refused (counted, its
// samples unanswered), the admitted ones are tracked as before, a close makes
// room, and a re-open of an admitted vehicle is never refused by the cap.
TEST(SessionManager, SessionCapRefusesNewVehiclesOnly) {
  Collector out;
  SessionManagerOptions o = options(3);
  o.max_sessions = 5;
  ServerMetrics metrics;
  SessionManager mgr(test_map(), SensorCatalog::builtin(), o, [&](const EstimateMsg& e) { out(e); }, &metrics);
  EXPECT_EQ(mgr.max_sessions(), 5u);
  std::vector<std::string> ids;
  for (int i = 0; i < 9; ++i) ids.push_back("cap-" + std::to_string(i));
  std::vector<Drive> drives(ids.size());
  std::vector<std::vector<SampleMsg>> samples;
  for (std::size_t i = 0; i < ids.size(); ++i) samples.push_back(drive_samples(ids[i], 20 + i, 20, &drives[i]));
  for (std::size_t i = 0; i < ids.size(); ++i) mgr.submit(known_open(ids[i], drives[i]));
  for (std::size_t k = 0; k < 20; ++k)
    for (std::size_t i = 0; i < ids.size(); ++i) mgr.submit(samples[i][k]);
  // Wait for every vehicle's fate (opened and answered, or refused).
  for (int wait = 0; wait < 3000; ++wait) {
    std::size_t settled = 0;
    for (const auto& id : ids)
      settled += out.of(id, EstimateKind::kAnswer).size() == 20 || !out.of(id, EstimateKind::kRefused).empty();
    if (settled == ids.size()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::size_t admitted = 0, refused = 0;
  std::string admitted_id;
  for (const auto& id : ids) {
    const auto answers = out.of(id, EstimateKind::kAnswer).size();
    const auto refusals = out.of(id, EstimateKind::kRefused);
    if (answers > 0) {
      EXPECT_EQ(answers, 20u) << id;
      EXPECT_TRUE(refusals.empty()) << id;
      ++admitted;
      admitted_id = id;
    } else {
      ASSERT_FALSE(refusals.empty()) << id;
      EXPECT_EQ(refusals.front().reason, wire_code(OpenRefusal::kSessionLimit)) << id;
      ++refused;
    }
  }
  EXPECT_EQ(admitted, 5u);
  EXPECT_EQ(refused, 4u);
  EXPECT_EQ(mgr.summary().active_sessions, 5u);
  EXPECT_GE(metrics.snapshot().opens_refused[static_cast<std::size_t>(OpenRefusal::kSessionLimit)], 4u);
  // The same open again: kept, not refused.
  const std::size_t i_admitted = static_cast<std::size_t>(std::stoi(admitted_id.substr(4)));
  mgr.submit(known_open(admitted_id, drives[i_admitted]));
  // A close makes room for one more.
  ControlMsg c;
  c.vehicle_id = admitted_id;
  c.kind = ControlKind::kClose;
  mgr.submit(c);
  // The close runs on its vehicle's shard: wait for it before the new open
  // (on another shard, it could otherwise come first and meet a full server).
  for (int wait = 0; wait < 3000 && mgr.summary().active_sessions != 4; ++wait)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_EQ(mgr.summary().active_sessions, 4u);
  Drive late_drive;
  const auto late = drive_samples("cap-late", 40, 5, &late_drive);
  mgr.submit(known_open("cap-late", late_drive));
  for (const auto& m : late) mgr.submit(m);
  mgr.drain_and_stop();
  EXPECT_TRUE(out.of(admitted_id, EstimateKind::kRefused).empty());
  EXPECT_EQ(out.of("cap-late", EstimateKind::kAnswer).size(), 5u);
  EXPECT_TRUE(out.of("cap-late", EstimateKind::kRefused).empty());
}

TEST(SessionManager, DefaultSessionCapIsSizedFromMemory) {
  const std::size_t n = default_max_sessions();
  EXPECT_GE(n, 1000u);
  EXPECT_LE(n, 1000000u);
  // Under an address-space limit the cap shrinks with it (half of it over the budget).
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "ASan's shadow memory does not fit an address-space limit";
#endif
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_AS, &old), 0);
  if (old.rlim_cur != RLIM_INFINITY && old.rlim_cur < (rlim_t{8} << 30)) GTEST_SKIP() << "RLIMIT_AS already set";
  rlimit lim = old;
  lim.rlim_cur = rlim_t{8} << 30;  // 8 GiB
  ASSERT_EQ(setrlimit(RLIMIT_AS, &lim), 0);
  const std::size_t limited = default_max_sessions();
  ASSERT_EQ(setrlimit(RLIMIT_AS, &old), 0);
  EXPECT_EQ(limited, std::min<std::size_t>(n, (std::size_t{4} << 30) / kSessionBudgetBytes));
}

TEST(SessionManager, CloseAndInactivityTimeoutEndSessions) {
  Collector out;
  SessionManagerOptions o = options(2);
  o.inactivity_timeout_s = 0.2;
  SessionManager mgr(test_map(), SensorCatalog::builtin(), o, [&](const EstimateMsg& e) { out(e); });
  Drive dr;
  drive_samples("closer", 5, 1, &dr);
  mgr.submit(known_open("closer", dr));
  mgr.submit(known_open("sleeper", dr));
  ControlMsg c;
  c.vehicle_id = "closer";
  c.kind = ControlKind::kClose;
  mgr.submit(c);
  for (int i = 0; i < 40 && out.of("sleeper", EstimateKind::kTimedOut).empty(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  mgr.drain_and_stop();
  EXPECT_EQ(out.of("closer", EstimateKind::kClosed).size(), 1u);
  EXPECT_EQ(out.of("sleeper", EstimateKind::kTimedOut).size(), 1u);
  EXPECT_EQ(mgr.summary().active_sessions, 0u);
}

}  // namespace
}  // namespace terraloc::service

namespace terraloc::service {
namespace {

/// Waits (bounded) for the ack of `request_id`.
struct AckCollector {
  std::mutex mu;
  std::condition_variable cv;
  std::vector<CommandAck> all;
  std::optional<CommandAck> wait(std::uint64_t id) {
    std::unique_lock l(mu);
    std::optional<CommandAck> r;
    cv.wait_for(l, std::chrono::seconds(5), [&] {
      for (const auto& a : all)
        if (a.request_id == id) r = a;
      return r.has_value();
    });
    return r;
  }
  void operator()(const CommandAck& a) {
    std::lock_guard l(mu);
    all.push_back(a);
    cv.notify_all();
  }
};

// A reset's values reach the tracker: unphysical ones are refused with the
// reason in the ack (|v| <= 100 m/s, s within the segment, sigmas bounded),
// the session keeps its state, and another vehicle is not disturbed.
TEST(SessionCommands, ResetWithUnphysicalValuesIsRefusedWithItsReason) {
  Collector out;
  AckCollector acks;
  ServerMetrics metrics;
  SessionManager m(test_map(), SensorCatalog::builtin(), SessionManagerOptions{},
                   [&](const EstimateMsg& e) { out(e); }, &metrics);
  m.set_ack_sink([&](const CommandAck& a) { acks(a); });
  for (auto& s : drive_samples("rst-1", 5, 50)) m.submit(s);
  for (auto& s : drive_samples("rst-2", 6, 50)) m.submit(s);
  const double len0 = test_map().segment(0).length_m;
  struct Bad {
    PositionHint hint;
    const char* says;
  };
  const std::vector<Bad> bad = {
      {{0, 10.0, 3.0, 1e9, 2.0}, "v must be in [0, 100] m/s"},
      {{0, 10.0, 3.0, -1.0, 2.0}, "v must be in [0, 100] m/s"},
      {{0, 10.0, 3.0, NAN, 2.0}, "v must be in [0, 100] m/s"},
      {{0, len0 + 1.0, 3.0, 10.0, 2.0}, "beyond segment 0's length"},
      {{0, INFINITY, 3.0, 10.0, 2.0}, "s must be finite"},
      {{0, 10.0, 1e12, 10.0, 2.0}, "sigma of s"},
      {{0, 10.0, 3.0, 10.0, INFINITY}, "sigma of v"},
      {{1u << 30, 10.0, 3.0, 10.0, 2.0}, "not in the map"},
  };
  std::uint64_t req = 100;
  for (const Bad& b : bad) {
    CommandMsg c;
    c.request_id = ++req;
    c.vehicle_id = "rst-1";
    c.kind = CommandKind::kReset;
    c.hint = b.hint;
    m.submit(c);
    auto a = acks.wait(req);
    ASSERT_TRUE(a) << b.says;
    EXPECT_FALSE(a->ok) << b.says;
    EXPECT_NE(a->error.find(b.says), std::string::npos) << a->error;
    EXPECT_LE(a->error.size(), kMaxErrorLength);
  }
  CommandMsg ok;
  ok.request_id = ++req;
  ok.vehicle_id = "rst-1";
  ok.kind = CommandKind::kReset;
  ok.hint = PositionHint{0, 10.0, 3.0, kMaxHintSpeedMps, 2.0};  // the bound itself is physical
  m.submit(ok);
  auto a = acks.wait(req);
  ASSERT_TRUE(a);
  EXPECT_TRUE(a->ok) << a->error;
  for (auto& s : drive_samples("rst-2", 6, 100)) {
    if (s.seq < 50) continue;
    m.submit(s);
  }
  m.drain_and_stop();
  EXPECT_EQ(out.of("rst-2", EstimateKind::kAnswer).size(), 100u);
  EXPECT_EQ(metrics.snapshot().commands_refused[static_cast<std::size_t>(CommandRefusal::kInvalidArgument)],
            bad.size());
}

// The same bounds hold for an open's position hint.
TEST(SessionCommands, OpenHintWithUnphysicalSpeedIsRefused) {
  Collector out;
  SessionManager m(test_map(), SensorCatalog::builtin(), SessionManagerOptions{},
                   [&](const EstimateMsg& e) { out(e); });
  Drive dr;
  drive_samples("hint-1", 7, 10, &dr);
  ControlMsg o = known_open("hint-1", dr);
  o.hint->v_mps = 1e9;
  m.submit(o);
  m.drain_and_stop();
  const auto refused = out.of("hint-1", EstimateKind::kRefused);
  ASSERT_EQ(refused.size(), 1u);
  EXPECT_EQ(refused[0].reason, wire_code(OpenRefusal::kBadPositionHint));
}

TEST(SessionCommands, UnknownVehicleAndInvalidArgumentsGetErrorsValidOnesSucceed) {
  Collector out;
  AckCollector acks;
  ServerMetrics metrics;
  SessionManager m(test_map(), SensorCatalog::builtin(), SessionManagerOptions{},
                   [&](const EstimateMsg& e) { out(e); }, &metrics);
  m.set_ack_sink([&](const CommandAck& a) { acks(a); });
  for (auto& s : drive_samples("cmd-1", 5, 50)) m.submit(s);

  CommandMsg unknown;
  unknown.request_id = 1;
  unknown.vehicle_id = "nobody";
  unknown.kind = CommandKind::kClose;
  m.submit(unknown);
  auto a1 = acks.wait(1);
  ASSERT_TRUE(a1);
  EXPECT_FALSE(a1->ok);
  EXPECT_NE(a1->error.find("unknown vehicle"), std::string::npos);

  CommandMsg bad;
  bad.request_id = 2;
  bad.vehicle_id = "cmd-1";
  bad.kind = CommandKind::kReset;
  bad.hint.segment = 1u << 30;
  m.submit(bad);
  auto a2 = acks.wait(2);
  ASSERT_TRUE(a2);
  EXPECT_FALSE(a2->ok);

  CommandMsg reset = bad;
  reset.request_id = 3;
  reset.hint = PositionHint{0, 10.0, 3.0, 10.0, 2.0};
  m.submit(reset);
  auto a3 = acks.wait(3);
  ASSERT_TRUE(a3);
  EXPECT_TRUE(a3->ok) << a3->error;
  auto info = m.session("cmd-1");
  ASSERT_TRUE(info);
  EXPECT_EQ(info->segment, 0u);
  EXPECT_NEAR(info->s_m, 10.0, 1e-9);

  CommandMsg rate = bad;
  rate.request_id = 4;
  rate.kind = CommandKind::kSetEstimateRate;
  rate.rate_hz = -1;
  m.submit(rate);
  auto a4 = acks.wait(4);
  ASSERT_TRUE(a4);
  EXPECT_FALSE(a4->ok);

  CommandMsg close = bad;
  close.request_id = 5;
  close.kind = CommandKind::kClose;
  m.submit(close);
  auto a5 = acks.wait(5);
  ASSERT_TRUE(a5);
  EXPECT_TRUE(a5->ok);
  EXPECT_FALSE(m.session("cmd-1"));
  m.drain_and_stop();
  EXPECT_EQ(metrics.snapshot().samples[static_cast<std::size_t>(MetricVerdict::kAccepted)] +
                metrics.snapshot().samples[static_cast<std::size_t>(MetricVerdict::kGated)] +
                metrics.snapshot().samples[static_cast<std::size_t>(MetricVerdict::kRejected)],
            50u);
}

}  // namespace
}  // namespace terraloc::service
