// Lookup tests of AttitudeMap: interpolation, clamping, box means, reverse
// segments and geodetic positions.
#include "map/attitude_map.hpp"

#include <GeographicLib/LocalCartesian.hpp>
#include <gtest/gtest.h>

#include <cmath>

#include "core/random.hpp"
#include "map/map_builder.hpp"
#include "map/synth_network.hpp"

namespace terraloc {
namespace {

/// One two-way straight segment of length L east of the origin with pitch f(s).
template <typename F>
AttitudeMap analytic_map(double L, std::size_t n, F f) {
  MapBuilder b({40.0, -77.0, 300.0}, L / static_cast<double>(n - 1));
  const NodeId a = b.add_node({0.0, 0.0});
  const NodeId c = b.add_node({L, 0.0});
  SegmentSpec spec;
  spec.start = a;
  spec.end = c;
  spec.polyline = {{0.0, 0.0}, {L, 0.0}};
  for (std::size_t k = 0; k < n; ++k)
    spec.pitch_deg.push_back(static_cast<float>(f(L * static_cast<double>(k) / static_cast<double>(n - 1))));
  spec.roll_deg = spec.pitch_deg;
  auto id = b.add_two_way(spec);
  EXPECT_TRUE(id.ok()) << id.error();
  auto m = b.build();
  EXPECT_TRUE(m.ok()) << m.error();
  return std::move(m).value();
}

TEST(MapLookup, LinearProfileIsInterpolatedExactlyWithItsSlope) {
  const auto m = analytic_map(100.0, 201, [](double s) { return 1.0 + 0.01 * s; });
  Rng rng(3);
  for (int i = 0; i < 1000; ++i) {
    const double s = rng.uniform(0.0, 100.0);
    const ProfileSample p = m.pitch(0, s);
    EXPECT_NEAR(p.value_deg, 1.0 + 0.01 * s, 1e-5);
    EXPECT_NEAR(p.slope_deg_per_m, 0.01, 1e-4);
  }
}

TEST(MapLookup, SmoothProfileInterpolationErrorIsWithinTheLinearBound) {
  // |f − interpolant| ≤ h²/8 max|f''|; f = 2 sin(2π s / 50): f'' ≤ 2 (2π/50)².
  const double h = 0.5, k = 2.0 * M_PI / 50.0;
  const auto m = analytic_map(200.0, 401, [&](double s) { return 2.0 * std::sin(k * s); });
  const double bound = h * h / 8.0 * 2.0 * k * k + 1e-6;
  for (double s = 0.1; s < 200.0; s += 0.37) {
    EXPECT_LE(std::fabs(m.pitch(0, s).value_deg - 2.0 * std::sin(k * s)), bound);
    EXPECT_NEAR(m.pitch(0, s).slope_deg_per_m, 2.0 * k * std::cos(k * s), 2.0 * k * k * h);
  }
}

TEST(MapLookup, PositionsOutsideTheSegmentAreClamped) {
  const auto m = analytic_map(100.0, 201, [](double s) { return 1.0 + 0.01 * s; });
  EXPECT_NEAR(m.pitch(0, -5.0).value_deg, 1.0, 1e-6);
  EXPECT_NEAR(m.pitch(0, 1e9).value_deg, 2.0, 1e-6);
  EXPECT_EQ(m.xy(0, -3.0), Eigen::Vector2d(0.0, 0.0));
  EXPECT_EQ(m.xy(0, 1e6), Eigen::Vector2d(100.0, 0.0));
  EXPECT_NEAR(m.pitch_box_mean(0, 0.0, 10.0), 1.025, 1e-5);  // window [0, 5]
}

TEST(MapLookup, NaNPositionGivesNaNNotACrash) {
  const auto m = analytic_map(100.0, 201, [](double s) { return 1.0 + 0.01 * s; });
  EXPECT_TRUE(std::isnan(m.pitch(0, NAN).value_deg));
  EXPECT_TRUE(std::isnan(m.pitch_box_mean(0, NAN, 5.0)));
}

TEST(MapLookup, BoxMeanEqualsDirectAverageOfTheInterpolant) {
  const AttitudeMap m = default_map();
  Rng rng(11);
  for (int i = 0; i < 200; ++i) {
    const auto id = static_cast<SegmentId>(rng.next_u64() % m.segment_count());
    const double L = m.segment(id).length_m;
    const double s = rng.uniform(-5.0, L + 5.0), w = rng.uniform(0.3, 40.0);
    const double lo = std::clamp(s - w / 2, 0.0, L), hi = std::clamp(s + w / 2, 0.0, L);
    if (hi - lo < 0.1) continue;
    const int n = 4000;  // midpoint rule, error ≪ 1e-4 for a piecewise-linear integrand
    double sum = 0;
    for (int j = 0; j < n; ++j) sum += m.pitch(id, lo + (j + 0.5) * (hi - lo) / n).value_deg;
    EXPECT_NEAR(m.pitch_box_mean(id, s, w), sum / n, 2e-4) << "segment " << id << " s " << s << " w " << w;
  }
}

TEST(MapLookup, ReverseSegmentIsTheNegatedReversedProfile) {
  const AttitudeMap m = default_map();
  Rng rng(5);
  for (SegmentId id = 0; id < m.segment_count(); ++id) {
    const SegmentId r = m.segment(id).reverse;
    ASSERT_NE(r, kNoSegment);
    const double L = m.segment(id).length_m;
    for (int i = 0; i < 20; ++i) {
      const double s = rng.uniform(0.0, L);
      EXPECT_NEAR(m.pitch(r, L - s).value_deg, -m.pitch(id, s).value_deg, 1e-5);
      EXPECT_NEAR(m.roll(r, L - s).value_deg, -m.roll(id, s).value_deg, 1e-5);
      EXPECT_NEAR((m.xy(r, L - s) - m.xy(id, s)).norm(), 0.0, 1e-9);
      EXPECT_NEAR(m.pitch_box_mean(r, L - s, 8.0), -m.pitch_box_mean(id, s, 8.0), 1e-4);
    }
  }
}

TEST(MapLookup, LatLonRoundTripsThroughGeographicLibBelowOneMillimetre) {
  const AttitudeMap m = default_map();
  const GeoOrigin o = m.origin();
  const GeographicLib::LocalCartesian lc(o.lat_deg, o.lon_deg, o.height_m);
  Rng rng(9);
  for (int i = 0; i < 500; ++i) {
    const auto id = static_cast<SegmentId>(rng.next_u64() % m.segment_count());
    const double s = rng.uniform(0.0, m.segment(id).length_m);
    const LatLon ll = m.latlon(id, s);
    double x = 0, y = 0, z = 0;
    lc.Forward(ll.lat_deg, ll.lon_deg, o.height_m, x, y, z);
    EXPECT_LT((Eigen::Vector2d(x, y) - m.xy(id, s)).norm(), 1e-3);
  }
}

TEST(MapBuilder, RejectsBadInputWithAReason) {
  MapBuilder b;
  b.add_node({0, 0});
  b.add_node({10, 0});
  SegmentSpec spec{0, 1, {{0, 0}, {10, 0}}, {0.f, 1.f}, {}, "s", 0.0, {}};
  spec.end = 7;
  EXPECT_NE(b.add_segment(spec).error().find("end node 7 does not exist"), std::string::npos);
  spec.end = 1;
  spec.pitch_deg[1] = NAN;
  EXPECT_NE(b.add_segment(spec).error().find("pitch sample 1"), std::string::npos);
  spec.pitch_deg[1] = 0.f;
  spec.length_m = 20.0;
  EXPECT_NE(b.add_segment(spec).error().find("disagrees with the polyline length"), std::string::npos);
  spec.length_m = 0.0;
  spec.roll_deg = {1.f};
  EXPECT_NE(b.add_segment(spec).error().find("roll profile has 1 samples"), std::string::npos);
  spec.roll_deg.clear();
  EXPECT_TRUE(b.add_segment(spec).ok());
  EXPECT_TRUE(b.build().ok());
  EXPECT_FALSE(MapBuilder().build().ok());
}

}  // namespace
}  // namespace terraloc
