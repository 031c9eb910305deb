// Bad input to one session (docs/RELIABILITY.md, "Bad input"): each bad sample
// gets its reason and changes nothing else; gaps, the rate limit, refused
// opens, the re-open policy, and the rate-limited log lines.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <mutex>

#include "core/random.hpp"
#include "map/synth_network.hpp"
#include "session/log_throttle.hpp"
#include "session/metrics.hpp"
#include "session/session_manager.hpp"
#include "session/vehicle_session.hpp"
#include "track/drive_sim.hpp"

namespace terraloc::service {
namespace {

using Clock = VehicleSession::Clock;

const AttitudeMap& test_map() {
  static const AttitudeMap m = default_map();
  return m;
}

const Drive& test_drive() {
  static const Drive d = [] {
    DriveOptions o;
    o.duration_s = 3.0;
    auto r = simulate_drive(test_map(), o, 21);
    EXPECT_TRUE(r.ok());
    return std::move(r).value();
  }();
  return d;
}

/// Clean samples with seq = 2k (room for an inserted sample between k and k+1).
std::vector<SampleMsg> clean_samples(const std::string& id, std::size_t n) {
  const Drive& dr = test_drive();
  Rng rng(5);
  std::vector<SampleMsg> v;
  for (std::size_t k = 0; k < n && k < dr.samples.size(); ++k) {
    const TruthSample& t = dr.samples[k];
    SampleMsg m;
    m.vehicle_id = id;
    m.seq = 2 * k;
    m.t_s = t.t_s;
    m.pitch_deg = t.pitch_deg + 0.02 * rng.normal();
    m.has_roll = std::isfinite(t.roll_deg);
    m.roll_deg = m.has_roll ? t.roll_deg : 0.0;
    v.push_back(m);
  }
  return v;
}

ControlMsg open_for(const std::string& id) {
  const TruthSample& t0 = test_drive().samples.front();
  ControlMsg o;
  o.vehicle_id = id;
  o.sensor_profile = "HG1700";
  o.t0_s = t0.t_s - 0.01;
  o.hint = PositionHint{t0.segment, t0.s_m, 2.0, t0.v_mps, 1.0};
  return o;
}

std::unique_ptr<VehicleSession> open_session(const ControlMsg& o, SessionDefaults d = {}) {
  auto s = VehicleSession::open(test_map(), SensorCatalog::builtin(), d, o);
  EXPECT_TRUE(s.ok()) << s.error();
  return std::move(s).value();
}

bool same_answer(const EstimateMsg& a, const EstimateMsg& b) {
  return a.seq == b.seq && a.verdict == b.verdict && a.segment == b.segment && a.s_m == b.s_m &&
         a.sigma_s_m == b.sigma_s_m && a.v_mps == b.v_mps && a.status == b.status && a.reason == b.reason;
}

struct BadSampleCase {
  const char* name;
  std::function<void(SampleMsg&, const SampleMsg& prev)> make;  ///< from a copy of the previous sample
  RejectReason reason;
  SampleVerdict verdict;
};

class BadSample : public ::testing::TestWithParam<BadSampleCase> {};

// Arrange a clean run and the same run with one bad sample inserted after
// sample 9; the bad one gets its reason, every other answer is identical.
TEST_P(BadSample, IsRejectedWithItsReasonAndChangesNothingElse) {
  const BadSampleCase& c = GetParam();
  const auto clean = clean_samples("v", 40);
  const auto now = Clock::now();
  auto ref = open_session(open_for("v"));
  std::vector<EstimateMsg> want;
  for (const auto& m : clean) want.push_back(ref->on_sample(m, now));

  auto sess = open_session(open_for("v"));
  std::vector<EstimateMsg> got;
  EstimateMsg bad_answer;
  for (std::size_t k = 0; k < clean.size(); ++k) {
    got.push_back(sess->on_sample(clean[k], now));
    if (k == 9) {
      SampleMsg bad = clean[k];
      bad.seq = clean[k].seq + 1;
      c.make(bad, clean[k]);
      bad_answer = sess->on_sample(bad, now);
    }
  }
  EXPECT_EQ(bad_answer.reason, wire_code(c.reason)) << c.name;
  EXPECT_EQ(bad_answer.verdict, static_cast<std::uint8_t>(c.verdict));
  EXPECT_EQ(sess->counters().rejected[static_cast<std::size_t>(c.reason)], 1u);
  EXPECT_EQ(sess->counters().rejected_total(), 1u);
  EXPECT_EQ(sess->info(now).last_reject_reason, wire_code(c.reason));
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t k = 0; k < got.size(); ++k)
    EXPECT_TRUE(same_answer(got[k], want[k])) << c.name << " k=" << k;
}

INSTANTIATE_TEST_SUITE_P(
    EveryReason, BadSample,
    ::testing::Values(BadSampleCase{"nan_pitch", [](SampleMsg& m, const SampleMsg&) { m.pitch_deg = NAN; },
                                    RejectReason::kNonFinitePitch, SampleVerdict::kRejectedInput},
                      BadSampleCase{"inf_pitch",
                                    [](SampleMsg& m, const SampleMsg&) { m.pitch_deg = -INFINITY; },
                                    RejectReason::kNonFinitePitch, SampleVerdict::kRejectedInput},
                      BadSampleCase{"inf_roll",
                                    [](SampleMsg& m, const SampleMsg&) {
                                      m.has_roll = true;
                                      m.roll_deg = INFINITY;
                                    },
                                    RejectReason::kNonFiniteRoll, SampleVerdict::kRejectedInput},
                      BadSampleCase{"pitch_80", [](SampleMsg& m, const SampleMsg&) { m.pitch_deg = 80; },
                                    RejectReason::kPitchOutOfRange, SampleVerdict::kRejectedInput},
                      BadSampleCase{"roll_minus_90",
                                    [](SampleMsg& m, const SampleMsg&) {
                                      m.has_roll = true;
                                      m.roll_deg = -90;
                                    },
                                    RejectReason::kRollOutOfRange, SampleVerdict::kRejectedInput},
                      BadSampleCase{"negative_speed",
                                    [](SampleMsg& m, const SampleMsg&) {
                                      m.has_speed = true;
                                      m.speed_mps = -1;
                                    },
                                    RejectReason::kBadSpeed, SampleVerdict::kRejectedInput},
                      BadSampleCase{"nan_time", [](SampleMsg& m, const SampleMsg&) { m.t_s = NAN; },
                                    RejectReason::kNonFiniteTime, SampleVerdict::kRejectedInput},
                      BadSampleCase{"time_backwards",
                                    [](SampleMsg& m, const SampleMsg& p) { m.t_s = p.t_s - 0.5; },
                                    RejectReason::kTimeNotIncreasing, SampleVerdict::kRejectedTime},
                      BadSampleCase{"time_repeated", [](SampleMsg& m, const SampleMsg& p) { m.t_s = p.t_s; },
                                    RejectReason::kTimeNotIncreasing, SampleVerdict::kRejectedTime},
                      BadSampleCase{"duplicate_seq", [](SampleMsg& m, const SampleMsg& p) { m = p; },
                                    RejectReason::kDuplicateSeq, SampleVerdict::kRejectedTime},
                      BadSampleCase{"seq_backwards",
                                    [](SampleMsg& m, const SampleMsg& p) {
                                      m.seq = p.seq - 2;
                                      m.t_s = p.t_s + 0.001;
                                    },
                                    RejectReason::kDuplicateSeq, SampleVerdict::kRejectedTime}),
    [](const ::testing::TestParamInfo<BadSampleCase>& i) { return std::string(i.param.name); });

TEST(InputPolicy, AngleBoundsAreConfigurable) {
  SessionDefaults d;
  d.input.max_abs_pitch_deg = 5.0;
  auto sess = open_session(open_for("v"), d);
  auto s = clean_samples("v", 1);
  s[0].pitch_deg = 6.0;
  const EstimateMsg a = sess->on_sample(s[0], Clock::now());
  EXPECT_EQ(a.reason, wire_code(RejectReason::kPitchOutOfRange));
}

TEST(InputPolicy, RejectsInvalidBounds) {
  std::string why;
  InputPolicy p;
  EXPECT_TRUE(p.IsValid());
  p.max_gap_s = 0;
  why = p.IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("max_gap_s"), std::string::npos);
  p = InputPolicy{};
  p.rate_limit_factor = 0.5;
  why = p.IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("rate_limit_factor"), std::string::npos);
}

TEST(InputPolicy, ShortGapIsPredictedAcrossLongGapReinitializes) {
  const auto s = clean_samples("v", 300);
  const auto now = Clock::now();
  auto sess = open_session(open_for("v"));
  for (std::size_t k = 0; k < 100; ++k) sess->on_sample(s[k], now);
  // 2 s without samples: bridged, the session keeps its position.
  const EstimateMsg after_short = sess->on_sample(s[300 - 1], now);
  EXPECT_EQ(after_short.reason, 0);
  EXPECT_EQ(sess->counters().gaps_bridged, 1u);
  EXPECT_EQ(sess->counters().gaps_reinitialized, 0u);
  EXPECT_NE(after_short.segment, kNoSegmentId);
  // Two hours later: the old state says nothing; unknown-start search.
  SampleMsg late = s[300 - 1];
  late.seq += 2;
  late.t_s += 7200.0;
  const EstimateMsg after_long = sess->on_sample(late, now);
  EXPECT_EQ(after_long.reason, 0);
  EXPECT_EQ(after_long.verdict, static_cast<std::uint8_t>(SampleVerdict::kAccepted));
  EXPECT_EQ(after_long.status, static_cast<std::uint8_t>(TrackStatus::kInitializing));
  EXPECT_EQ(sess->counters().gaps_reinitialized, 1u);
}

TEST(InputPolicy, BurstAboveTheDeclaredRateIsCutByTheTokenBucket) {
  // Declared 100 Hz, factor 4, depth 2 s: 800 samples at one instant, then 400 per second.
  auto sess = open_session(open_for("v"));
  const auto s = clean_samples("v", 1);
  const auto t0 = Clock::now();
  SampleMsg m = s[0];
  std::size_t limited = 0;
  for (int i = 0; i < 1000; ++i) {
    if (sess->on_sample(m, t0).reason == wire_code(RejectReason::kRateExceeded)) limited++;
    m.seq++;
    m.t_s += 0.001;
  }
  EXPECT_EQ(limited, 200u);
  limited = 0;
  for (int i = 0; i < 500; ++i) {
    if (sess->on_sample(m, t0 + std::chrono::seconds(1)).reason == wire_code(RejectReason::kRateExceeded))
      limited++;
    m.seq++;
    m.t_s += 0.001;
  }
  EXPECT_EQ(limited, 100u);
  EXPECT_EQ(sess->counters().rejected[static_cast<std::size_t>(RejectReason::kRateExceeded)], 300u);
}

TEST(InputPolicy, DuplicatesDoNotSpendTheRateLimit) {
  // A writer's history delivered again after a restart: 2000 old samples at
  // one instant are duplicates, and the 800 new ones the bucket allows at
  // that instant (100 Hz x 4 x 2 s) are all accepted past the limit check.
  auto sess = open_session(open_for("v"));
  SampleMsg m = clean_samples("v", 1)[0];
  const auto t0 = Clock::now();
  ASSERT_EQ(sess->on_sample(m, t0).reason, 0);
  const SampleMsg old = m;
  for (int i = 0; i < 2000; ++i)
    ASSERT_EQ(sess->on_sample(old, t0).reason, wire_code(RejectReason::kDuplicateSeq)) << i;
  std::size_t limited = 0;
  for (int i = 0; i < 800; ++i) {
    m.seq++;
    m.t_s += 0.001;
    if (sess->on_sample(m, t0).reason == wire_code(RejectReason::kRateExceeded)) limited++;
  }
  EXPECT_EQ(limited, 1u);  // the first sample took one token
  EXPECT_EQ(sess->counters().rejected[static_cast<std::size_t>(RejectReason::kDuplicateSeq)], 2000u);
}

TEST(InputPolicy, ABacklogThatArrivedAtTheDeclaredRateIsNoBurst) {
  // 2000 samples received at 100 Hz (20 s) but processed at one instant, as
  // after a worker stall: the limit counts arrivals, so none is rejected.
  auto sess = open_session(open_for("v"));
  SampleMsg m = clean_samples("v", 1)[0];
  const auto t0 = Clock::now();
  for (int i = 0; i < 2000; ++i) {
    m.received = t0 + std::chrono::milliseconds(10 * i);
    ASSERT_NE(sess->on_sample(m, t0 + std::chrono::seconds(30)).reason,
              wire_code(RejectReason::kRateExceeded))
        << i;
    m.seq++;
    m.t_s += 0.01;
  }
}

TEST(InputPolicy, RateLimitFactorZeroTurnsTheLimitOff) {
  SessionDefaults d;
  d.input.rate_limit_factor = 0;
  auto sess = open_session(open_for("v"), d);
  SampleMsg m = clean_samples("v", 1)[0];
  const auto t0 = Clock::now();
  for (int i = 0; i < 2000; ++i) {
    ASSERT_NE(sess->on_sample(m, t0).reason, wire_code(RejectReason::kRateExceeded));
    m.seq++;
    m.t_s += 0.001;
  }
}

struct RefusalCase {
  const char* name;
  std::function<void(ControlMsg&)> make;
  OpenRefusal reason;
};

class BadOpen : public ::testing::TestWithParam<RefusalCase> {};

TEST_P(BadOpen, IsRefusedWithItsReason) {
  ControlMsg o = open_for("v");
  GetParam().make(o);
  OpenRefusal r = OpenRefusal::kCount;
  auto s = VehicleSession::open(test_map(), SensorCatalog::builtin(), SessionDefaults{}, o, &r);
  ASSERT_FALSE(s.ok());
  EXPECT_FALSE(s.error().empty());
  EXPECT_EQ(r, GetParam().reason) << GetParam().name << ": " << s.error();
}

INSTANTIATE_TEST_SUITE_P(
    EveryReason, BadOpen,
    ::testing::Values(
        RefusalCase{"unknown_profile", [](ControlMsg& o) { o.sensor_profile = "NoSuchGyro"; },
                    OpenRefusal::kUnknownSensorProfile},
        RefusalCase{"negative_arw",
                    [](ControlMsg& o) {
                      o.sensor_profile.clear();
                      o.gyro_n = -1;
                    },
                    OpenRefusal::kBadSensorParameters},
        RefusalCase{"mode_7", [](ControlMsg& o) { o.attitude_mode = 7; }, OpenRefusal::kBadAttitudeMode},
        RefusalCase{"rate_zero", [](ControlMsg& o) { o.rate_hz = 0; }, OpenRefusal::kBadRate},
        RefusalCase{"rate_nan", [](ControlMsg& o) { o.rate_hz = NAN; }, OpenRefusal::kBadRate},
        RefusalCase{"t0_inf", [](ControlMsg& o) { o.t0_s = INFINITY; }, OpenRefusal::kBadStartTime},
        RefusalCase{"hint_segment", [](ControlMsg& o) { o.hint->segment = 1u << 30; },
                    OpenRefusal::kBadPositionHint},
        RefusalCase{"hint_sigma", [](ControlMsg& o) { o.hint->sigma_s_m = 0; },
                    OpenRefusal::kBadPositionHint},
        RefusalCase{"route_segment",
                    [](ControlMsg& o) {
                      o.route = {0, 1u << 30};
                    },
                    OpenRefusal::kBadRouteHint},
        RefusalCase{"long_profile", [](ControlMsg& o) { o.sensor_profile = std::string(40, 'p'); },
                    OpenRefusal::kOutOfBounds}),
    [](const ::testing::TestParamInfo<RefusalCase>& i) { return std::string(i.param.name); });

/// Collects the manager's answers and notices (worker threads).
struct Sinks {
  std::mutex mu;
  std::vector<EstimateMsg> out;
  std::vector<std::string> notices;
  std::vector<EstimateMsg> of(const std::string& id, EstimateKind k) {
    std::lock_guard l(mu);
    std::vector<EstimateMsg> r;
    for (const auto& e : out)
      if (e.vehicle_id == id && e.kind == k) r.push_back(e);
    return r;
  }
};

SessionManagerOptions one_worker() {
  SessionManagerOptions o;
  o.workers = 1;
  o.inactivity_timeout_s = 0;
  return o;
}

TEST(ReopenPolicy, IdenticalIsIdempotentConflictingIsRefusedAndTheSessionGoesOn) {
  Sinks k;
  ServerMetrics metrics;
  SessionManager mgr(
      test_map(), SensorCatalog::builtin(), one_worker(),
      [&](const EstimateMsg& e) {
        std::lock_guard l(k.mu);
        k.out.push_back(e);
      },
      &metrics);
  const auto s = clean_samples("twice", 60);
  const ControlMsg o = open_for("twice");
  mgr.submit(o);
  for (std::size_t i = 0; i < 20; ++i) mgr.submit(s[i]);
  mgr.submit(o);  // a retried open: same parameters
  ControlMsg other = o;
  other.sensor_profile = "Landmark30";
  mgr.submit(other);  // conflicting
  for (std::size_t i = 20; i < 60; ++i) mgr.submit(s[i]);
  mgr.drain_and_stop();

  EXPECT_EQ(k.of("twice", EstimateKind::kOpened).size(), 2u);
  const auto refused = k.of("twice", EstimateKind::kRefused);
  ASSERT_EQ(refused.size(), 1u);
  EXPECT_EQ(refused[0].reason, wire_code(OpenRefusal::kAlreadyOpen));
  EXPECT_EQ(metrics.snapshot().opens_refused[static_cast<std::size_t>(OpenRefusal::kAlreadyOpen)], 1u);
  // One uninterrupted session: the answers equal a session that saw no re-open.
  auto ref = open_session(o);
  const auto answers = k.of("twice", EstimateKind::kAnswer);
  ASSERT_EQ(answers.size(), 60u);
  for (std::size_t i = 0; i < 60; ++i)
    EXPECT_TRUE(same_answer(answers[i], ref->on_sample(s[i], Clock::now()))) << i;
  EXPECT_EQ(mgr.summary().sessions_opened, 1u);
}

TEST(BadControl, UnknownKindIsRefusedAndOpensNothing) {
  Sinks k;
  SessionManager mgr(test_map(), SensorCatalog::builtin(), one_worker(), [&](const EstimateMsg& e) {
    std::lock_guard l(k.mu);
    k.out.push_back(e);
  });
  ControlMsg o = open_for("kind7");
  o.kind = static_cast<ControlKind>(7);
  mgr.submit(o);
  mgr.drain_and_stop();
  const auto refused = k.of("kind7", EstimateKind::kRefused);
  ASSERT_EQ(refused.size(), 1u);
  EXPECT_EQ(refused[0].reason, wire_code(OpenRefusal::kBadKind));
  EXPECT_TRUE(k.of("kind7", EstimateKind::kOpened).empty());
}

TEST(ReopenPolicy, ExplicitOpenReplacesAnImplicitSessionAndReopenAfterCloseWorks) {
  Sinks k;
  SessionManager mgr(test_map(), SensorCatalog::builtin(), one_worker(), [&](const EstimateMsg& e) {
    std::lock_guard l(k.mu);
    k.out.push_back(e);
  });
  const auto s = clean_samples("implicit", 5);
  mgr.submit(s[0]);                  // opens implicitly with the defaults
  mgr.submit(open_for("implicit"));  // the vehicle's own parameters win
  ControlMsg close;
  close.vehicle_id = "implicit";
  close.kind = ControlKind::kClose;
  mgr.submit(close);
  ControlMsg again = open_for("implicit");
  again.sensor_profile = "Landmark30";
  mgr.submit(again);
  mgr.drain_and_stop();
  EXPECT_EQ(k.of("implicit", EstimateKind::kOpened).size(), 3u);
  EXPECT_TRUE(k.of("implicit", EstimateKind::kRefused).empty());
}

TEST(BadInputMetrics, RefusedOpensAndRejectionsAreCountedPerReasonAndLogLinesAreRateLimited) {
  Sinks k;
  ServerMetrics metrics;
  SessionManager mgr(
      test_map(), SensorCatalog::builtin(), one_worker(),
      [&](const EstimateMsg& e) {
        std::lock_guard l(k.mu);
        k.out.push_back(e);
      },
      &metrics);
  mgr.set_notice_sink([&](const std::string& line) {
    std::lock_guard l(k.mu);
    k.notices.push_back(line);
  });
  ControlMsg bad = open_for("nogyro");
  bad.sensor_profile = "NoSuch\nGyro\x1b";  // control bytes from the wire must not reach the log raw
  mgr.submit(bad);
  mgr.submit(open_for("nan"));
  auto s = clean_samples("nan", 50);
  for (auto& m : s) {
    m.pitch_deg = NAN;
    mgr.submit(m);
  }
  SampleMsg empty_id = s[0];
  empty_id.vehicle_id.clear();
  EXPECT_FALSE(mgr.submit(empty_id));
  CommandMsg cmd;
  cmd.request_id = 7;
  cmd.vehicle_id = "nobody";
  mgr.submit(cmd);
  mgr.drain_and_stop();

  const MetricsSnapshot m = metrics.snapshot();
  EXPECT_EQ(m.rejected[static_cast<std::size_t>(RejectReason::kNonFinitePitch)], 50u);
  EXPECT_EQ(m.opens_refused[static_cast<std::size_t>(OpenRefusal::kUnknownSensorProfile)], 1u);
  EXPECT_EQ(m.commands_refused[static_cast<std::size_t>(CommandRefusal::kUnknownVehicle)], 1u);
  EXPECT_EQ(mgr.summary().dropped_bad_id, 1u);
  const auto refused = k.of("nogyro", EstimateKind::kRefused);
  ASSERT_EQ(refused.size(), 1u);
  EXPECT_EQ(refused[0].reason, wire_code(OpenRefusal::kUnknownSensorProfile));
  // One line per session and reason per interval (10 s): 50 NaN samples, one line.
  std::size_t nan_lines = 0, refused_lines = 0, id_lines = 0;
  for (const auto& l : k.notices) {
    nan_lines += l.find("non_finite_pitch") != std::string::npos;
    refused_lines += l.find("unknown_sensor_profile") != std::string::npos;
    id_lines += l.find("vehicle id is empty") != std::string::npos;
  }
  EXPECT_EQ(nan_lines, 1u);
  EXPECT_EQ(refused_lines, 1u);
  EXPECT_EQ(id_lines, 1u);
  for (const auto& l : k.notices)
    for (unsigned char c : l) EXPECT_TRUE(c >= 0x20 && c < 0x7f) << l;
  const std::string text = format_prometheus(m);
  EXPECT_NE(text.find("terraloc_samples_rejected_total{reason=\"non_finite_pitch\"} 50"), std::string::npos);
  EXPECT_NE(text.find("terraloc_opens_refused_total{reason=\"unknown_sensor_profile\"} 1"),
            std::string::npos);
  EXPECT_NE(text.find("terraloc_commands_refused_total{reason=\"unknown_vehicle\"} 1"), std::string::npos);
}

TEST(LogThrottle, OneLinePerKeyPerIntervalWithTheHeldBackCount) {
  LogThrottle t(2, 10.0);
  const auto t0 = Clock::now();
  std::size_t held = 99;
  EXPECT_TRUE(t.allow(0, t0, &held));
  EXPECT_EQ(held, 0u);
  EXPECT_FALSE(t.allow(0, t0 + std::chrono::seconds(1), &held));
  EXPECT_FALSE(t.allow(0, t0 + std::chrono::seconds(2), &held));
  EXPECT_TRUE(t.allow(1, t0 + std::chrono::seconds(2), &held));  // keys are independent
  EXPECT_TRUE(t.allow(0, t0 + std::chrono::seconds(11), &held));
  EXPECT_EQ(held, 2u);
  LogThrottle every(1, 0.0);
  EXPECT_TRUE(every.allow(0, t0, &held));
  EXPECT_TRUE(every.allow(0, t0, &held));
}

}  // namespace
}  // namespace terraloc::service
