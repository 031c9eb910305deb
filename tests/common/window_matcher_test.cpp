// Tests of the windowed re-match: a pitch history driven along the default
// map is found again at its true position and speed from a wrong estimate,
// and the filter's own right trajectory is not displaced.
#include "track/window_matcher.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "core/random.hpp"
#include "map/synth_network.hpp"

namespace terraloc {
namespace {

const AttitudeMap& test_map() {
  static const AttitudeMap map = default_map();
  return map;
}

/// A path of segment 0 and one successor.
RoutePath test_path() {
  RoutePath p(&test_map(), 0);
  const Segment& s = test_map().segment(0);
  for (SegmentId o : test_map().outgoing(s.end))
    if (o != s.reverse) {
      p.append(o);
      break;
    }
  return p;
}

constexpr double kWhiteSd = 0.3;  // deg, ADIS16367-like white attitude error at 100 Hz
constexpr double kDt = 0.01;

/// History of a vehicle driving at v_true from s0 for 9 s; the filter's own
/// profile (travelled distance) runs at v_own. Returns the true end position.
double drive(const RoutePath& p, double s0, double v_true, double v_own, AttitudeHistory* h, Rng& rng) {
  WindowMatchOptions o;
  *h = AttitudeHistory(static_cast<std::size_t>(std::ceil(o.window_s / o.block_s)) + 2,
                       static_cast<std::size_t>(std::round(o.block_s / kDt)));
  double s = s0;
  for (int k = 1; k <= 900; ++k) {
    s = s0 + v_true * k * kDt;
    h->push(k * kDt, v_own * k * kDt, p.pitch(s) + kWhiteSd * rng.normal());
  }
  return s;
}

WindowMatch match(const RoutePath& p, double s_est, double v_est, const AttitudeHistory& h,
                  double min_speed = 0.0) {
  WindowMatchOptions o;
  o.enabled = true;
  return match_window(p, s_est, v_est, 9.0, v_est * 9.0, 1.0, min_speed, h, o, kWhiteSd * kWhiteSd,
                      0.025 * 0.025, 2.7, 30.0);
}

TEST(WindowMatch, FindsTheTruePositionOfAnEstimateMetresAhead) {
  Rng rng(3);
  const RoutePath p = test_path();
  AttitudeHistory h;
  int found = 0;
  for (double ahead : {-15.0, -8.0, 8.0, 15.0}) {
    const double s_true = drive(p, 60.0, 14.0, 14.0, &h, rng);
    const WindowMatch m = match(p, s_true + ahead, 14.0, h);
    ASSERT_TRUE(m.valid);
    EXPECT_NEAR(m.offset_m, -ahead, 1.5) << "estimate " << ahead << " m off";
    EXPECT_GT(m.own_chi2 - m.chi2, WindowMatchOptions{}.min_gain) << "estimate " << ahead << " m off";
    found += std::abs(m.offset_m + ahead) <= 1.5;
  }
  EXPECT_EQ(found, 4);
}

TEST(WindowMatch, LeavesARightEstimateAlone) {
  Rng rng(4);
  const RoutePath p = test_path();
  AttitudeHistory h;
  for (int rep = 0; rep < 5; ++rep) {
    const double s_true = drive(p, 50.0 + 10.0 * rep, 15.0, 15.0, &h, rng);
    const WindowMatch m = match(p, s_true, 15.0, h);
    ASSERT_TRUE(m.valid);
    EXPECT_LT(m.own_chi2 - m.chi2, WindowMatchOptions{}.min_gain) << "rep " << rep;
  }
}

// A bank that believes the vehicle stands (own profile flat) while it drives
// 14 m/s: through a "stop" window only steady speeds compete, and 14 m/s wins.
TEST(WindowMatch, FindsTheSpeedOfAVehicleTheFilterThinksStopped) {
  Rng rng(5);
  const RoutePath p = test_path();
  AttitudeHistory h;
  const double s_true = drive(p, 40.0, 14.0, 0.0, &h, rng);
  // The stalled estimate is where the vehicle was 2 s ago.
  const WindowMatch m = match(p, s_true - 28.0, 0.0, h, 6.0);
  ASSERT_TRUE(m.valid);
  EXPECT_NEAR(m.speed_mps, 14.0, 2.0);
  // The speed grid is 2 m/s: ±1 m/s over the window's half-length (4 s) trades
  // against the end offset.
  EXPECT_NEAR(m.offset_m, 28.0, 5.0);
  EXPECT_GT(m.own_chi2 - m.chi2, 1.5 * WindowMatchOptions{}.min_gain);
}

TEST(WindowMatch, NeedsMostOfTheWindowAndValidOptions) {
  Rng rng(6);
  const RoutePath p = test_path();
  AttitudeHistory h(42, 20);
  for (int k = 1; k <= 300; ++k) h.push(k * kDt, 14.0 * k * kDt, p.pitch(60.0 + 14.0 * k * kDt));
  EXPECT_FALSE(match(p, 102.0, 14.0, h).valid) << "3 s of an 8 s window";
  WindowMatchOptions o;
  o.enabled = true;
  EXPECT_TRUE(o.IsValid());
  o.block_s = 0.0;
  const Status s = o.IsValid();
  EXPECT_FALSE(s);
  EXPECT_NE(s.error().find("block_s"), std::string::npos);
}

// After a re-seed the history is re-placed along the matched trajectory
// rather than restarted: the re-seeded estimate's own profile is then the
// right one (nothing fits far better), while the stalled profile left in
// place would still be far from the best.
TEST(AttitudeHistory, ReplacedProfileIsTheMatchedTrajectory) {
  Rng rng(5);
  const RoutePath p = test_path();
  AttitudeHistory h;
  const double s_true = drive(p, 40.0, 14.0, 0.0, &h, rng);
  const WindowMatch stalled = match(p, s_true, 14.0, h);
  ASSERT_TRUE(stalled.valid);
  EXPECT_GT(stalled.own_chi2 - stalled.chi2, WindowMatchOptions{}.min_gain);
  h.replace_profile(9.0, 14.0 * 9.0, 1.0, 14.0);
  for (std::size_t i = 0; i < h.size(); ++i) {
    EXPECT_NEAR(h.at(i).d1_m, 14.0 * h.at(i).t1_s, 1e-9);
    EXPECT_NEAR(h.at(i).d0_m, 14.0 * h.at(i).t0_s, 1e-9);
  }
  const WindowMatch placed = match(p, s_true, 14.0, h);
  ASSERT_TRUE(placed.valid);
  EXPECT_LT(placed.own_chi2 - placed.chi2, WindowMatchOptions{}.min_gain);
  // Scaled: every distance back from the end shrinks by the scale.
  AttitudeHistory g(4, 1);
  for (int k = 1; k <= 5; ++k) g.push(k, 10.0 * k, 0.0);
  g.replace_profile(5.0, 50.0, 0.5, -1.0);
  EXPECT_DOUBLE_EQ(g.at(0).d1_m, 50.0 - 0.5 * 30.0);
  EXPECT_DOUBLE_EQ(g.at(3).d1_m, 50.0);
}

TEST(AttitudeHistory, KeepsTheNewestBlocksAndRoundTripsItsState) {
  AttitudeHistory h(4, 3);
  for (int k = 1; k <= 20; ++k) h.push(k, 2.0 * k, k);
  ASSERT_EQ(h.size(), 4u);
  EXPECT_DOUBLE_EQ(h.at(3).pitch_deg, 17.0);  // samples 16, 17, 18
  EXPECT_DOUBLE_EQ(h.at(3).t1_s, 18.0);
  EXPECT_DOUBLE_EQ(h.at(3).t0_s, 15.0);  // the previous block's end
  EXPECT_DOUBLE_EQ(h.at(0).pitch_deg, 8.0);
  const Result<AttitudeHistory> r = AttitudeHistory::from_state(h.state());
  ASSERT_TRUE(r) << r.error();
  for (std::size_t i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ(r->at(i).pitch_deg, h.at(i).pitch_deg);
  AttitudeHistory::State bad = h.state();
  bad.blocks[1].pitch_deg = NAN;
  const Result<AttitudeHistory> rb = AttitudeHistory::from_state(bad);
  EXPECT_FALSE(rb);
  EXPECT_EQ(rb.error(), "attitude history: block not finite or empty");
}

}  // namespace
}  // namespace terraloc
