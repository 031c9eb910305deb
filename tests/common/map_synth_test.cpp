// Property tests of the synthetic roads and networks: ISO 8608 spectra,
// grade limits, topology, determinism, perturbed realisations.
#include "map/synth_network.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>
#include <queue>

#include "map/road_roughness.hpp"
#include "map/synth_profile.hpp"

namespace terraloc {
namespace {

constexpr double kPi = std::numbers::pi;

/// Welch one-sided PSD estimate [m³] of z (step h) averaged over spatial
/// frequencies in [lo, hi], Hann windows of `win` samples, no overlap.
double welch_band_psd(const std::vector<double>& z, double h, std::size_t win, double lo, double hi) {
  std::vector<double> w(win);
  double u = 0;
  for (std::size_t k = 0; k < win; ++k) {
    w[k] = 0.5 - 0.5 * std::cos(2 * kPi * static_cast<double>(k) / static_cast<double>(win));
    u += w[k] * w[k];
  }
  const double T = h * static_cast<double>(win);
  const auto j0 = static_cast<std::size_t>(std::ceil(lo * T)), j1 = static_cast<std::size_t>(std::floor(hi * T));
  double acc = 0;
  int count = 0;
  for (std::size_t start = 0; start + win <= z.size(); start += win)
    for (std::size_t j = j0; j <= j1; ++j) {
      std::complex<double> X = 0, rot = std::polar(1.0, -2 * kPi * static_cast<double>(j) / static_cast<double>(win)), e = 1;
      for (std::size_t k = 0; k < win; ++k, e *= rot) X += w[k] * z[start + k] * e;
      acc += 2.0 * h * std::norm(X) / u;
      ++count;
    }
  return acc / count;
}

TEST(Roughness, ClassGdValuesFollowIso8608) {
  EXPECT_DOUBLE_EQ(iso8608_gd_n0(RoughnessClass::A), 16e-6);
  EXPECT_DOUBLE_EQ(iso8608_gd_n0(RoughnessClass::C), 256e-6);
  EXPECT_DOUBLE_EQ(iso8608_gd_n0(RoughnessClass::E), 4096e-6);
  EXPECT_EQ(parse_roughness_class("d"), RoughnessClass::D);
  EXPECT_FALSE(parse_roughness_class("F").has_value());
}

TEST(Roughness, VarianceMatchesTheClassBandIntegralOverSeedsAndClasses) {
  for (int c = 0; c < 5; ++c)
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      RoughnessOptions o;
      o.road_class = static_cast<RoughnessClass>(c);
      Rng rng(seed);
      const RoughnessProfile p(o, rng);
      std::vector<double> z;
      p.elevation_grid(0.0, 0.25, 80000, &z);  // 20 km
      double s = 0, s2 = 0;
      for (double v : z) s += v, s2 += v * v;
      const double nz = static_cast<double>(z.size());
      const double var = s2 / nz - (s / nz) * (s / nz);
      const double expect = RoughnessProfile::band_variance(o);
      EXPECT_GT(var, expect / 1.5) << "class " << c << " seed " << seed;
      EXPECT_LT(var, expect * 1.5) << "class " << c << " seed " << seed;
    }
}

TEST(Roughness, WelchPsdFollowsGdOfTheClassWithinAFactorOfTwo) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    RoughnessOptions o;
    o.road_class = RoughnessClass::C;
    Rng rng(seed);
    const RoughnessProfile p(o, rng);
    std::vector<double> z;
    p.elevation_grid(0.0, 0.125, 16 * 2048, &z);  // 16 windows of 256 m
    for (double n : {0.1, 0.3, 1.0, 3.0}) {
      const double est = welch_band_psd(z, 0.125, 2048, n / 1.4, n * 1.4);
      const double gd = iso8608_gd_n0(o.road_class) * std::pow(n / 0.1, -2.0);
      // Band average of n^−2 over [n/1.4, 1.4n] is Gd(n) × 1.0 (geometric centre).
      EXPECT_GT(est, gd / 2.0) << "n " << n << " seed " << seed;
      EXPECT_LT(est, gd * 2.0) << "n " << n << " seed " << seed;
    }
  }
}

TEST(Roughness, WheelbasePitchStdMatchesTheFilteredSpectrum) {
  ProfileSynthOptions o;
  o.grade_variation = 0.0;
  o.roughness.road_class = RoughnessClass::D;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    Rng rng(seed);
    const RoadProfile rp = synth_road_profile({{0, 0}, {20000, 0}}, 0.0, 0.0, false, o, rng);
    double s2 = 0;
    for (float p : rp.pitch_deg) s2 += double(p) * p;
    const double std_rad = std::sqrt(s2 / static_cast<double>(rp.pitch_deg.size())) * kPi / 180;
    // Var θ ≈ ∫ Gd(n) (2 sin(πnL)/L)² dn over the band (small angles).
    double theory = 0;
    const double g0 = iso8608_gd_n0(o.roughness.road_class), L = o.wheelbase_m;
    for (double n = 0.01; n < 10.0; n *= 1.001)
      theory += g0 * std::pow(n / 0.1, -2.0) * std::pow(2 * std::sin(kPi * n * L) / L, 2) * n * 0.001;
    EXPECT_NEAR(std_rad, std::sqrt(theory), 0.25 * std::sqrt(theory)) << "seed " << seed;
  }
}

TEST(SynthProfile, SmoothGradeStaysWithinTheDesignLimit) {
  ProfileSynthOptions o;
  o.roughness.road_class = RoughnessClass::A;
  o.keep_elevation = true;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    Rng rng(seed);
    // Steep node difference: 30 m over 1 km (3 %), plus undulations.
    const RoadProfile rp = synth_road_profile({{0, 0}, {1000, 0}}, 100.0, 130.0, false, o, rng);
    ASSERT_EQ(rp.elevation_m.size(), rp.pitch_deg.size());
    EXPECT_NEAR(rp.elevation_m.front(), 100.0, 1e-6);
    EXPECT_NEAR(rp.elevation_m.back(), 130.0, 1e-6);
    const std::size_t w = 40;  // 20 m: averages the roughness away
    for (std::size_t k = w; k + w < rp.elevation_m.size(); k += w) {
      const double g = (rp.elevation_m[k + w] - rp.elevation_m[k - w]) / (2.0 * w * 0.5);
      EXPECT_LE(std::fabs(g), o.max_grade + 0.004) << "seed " << seed << " k " << k;
    }
  }
}

TEST(SynthNetwork, GridHasTheExpectedTopology) {
  const AttitudeMap m = default_map();
  ASSERT_EQ(m.node_count(), 16u);
  ASSERT_EQ(m.segment_count(), 48u);
  EXPECT_NEAR(m.total_length_m(), 14400.0, 1e-6);
  for (NodeId n = 0; n < 16; ++n) {
    const int r = n / 4, c = n % 4;
    const int expected = (r > 0) + (r < 3) + (c > 0) + (c < 3);
    EXPECT_EQ(m.outgoing(n).size(), static_cast<std::size_t>(expected)) << "node " << n;
    for (SegmentId s : m.outgoing(n)) EXPECT_EQ(m.segment(s).start, n);
  }
  for (SegmentId s = 0; s < 48; ++s) {
    const Segment& seg = m.segment(s);
    ASSERT_NE(seg.reverse, kNoSegment);
    EXPECT_EQ(m.segment(seg.reverse).reverse, s);
    EXPECT_EQ(m.segment(seg.reverse).start, seg.end);
    EXPECT_NEAR((m.node_xy(seg.start) - m.node_xy(seg.end)).norm(), 300.0, 1e-9);
    const auto p = m.pitch_samples(s), q = m.pitch_samples(seg.reverse);
    ASSERT_EQ(p.size(), 601u);
    for (std::size_t k = 0; k < p.size(); ++k) EXPECT_EQ(p[k], -q[p.size() - 1 - k]);
    EXPECT_TRUE(m.has_roll(s));
  }
}

TEST(SynthNetwork, SameSeedSameMapOtherSeedOtherMap) {
  NetworkOptions o = default_map_options();
  const AttitudeMap a = default_map();
  const AttitudeMap b = synth_network(o).value();
  o.seed = 2;
  const AttitudeMap c = synth_network(o).value();
  const auto pa = a.pitch_samples(7), pb = b.pitch_samples(7), pc = c.pitch_samples(7);
  EXPECT_TRUE(std::equal(pa.begin(), pa.end(), pb.begin()));
  EXPECT_FALSE(std::equal(pa.begin(), pa.end(), pc.begin()));
}

TEST(SynthNetwork, LoopIsClosedAndJoinsSmoothly) {
  NetworkOptions o;
  o.kind = NetworkKind::Loop;
  o.loop_length_m = 2000.0;
  const AttitudeMap m = synth_network(o).value();
  ASSERT_EQ(m.node_count(), 1u);
  ASSERT_EQ(m.segment_count(), 1u);
  EXPECT_NEAR(m.total_length_m(), 2000.0, 10.0);
  EXPECT_EQ(m.outgoing(0), std::vector<SegmentId>{0});
  EXPECT_EQ(m.segment(0).reverse, kNoSegment);
  const auto p = m.pitch_samples(0);
  EXPECT_LT(std::fabs(p.front() - p.back()), 0.05f);
}

TEST(SynthNetwork, RandomNetworkReachesItsLengthAndIsConnected) {
  NetworkOptions o;
  o.kind = NetworkKind::Random;
  o.random_total_length_m = 60000.0;
  o.seed = 4;
  const AttitudeMap m = synth_network(o).value();
  EXPECT_GE(m.total_length_m(), 60000.0);
  EXPECT_LT(m.total_length_m(), 60000.0 + 2.0 * 2.0 * o.random_edge_m);
  std::vector<bool> seen(m.node_count(), false);
  std::queue<NodeId> q;
  q.push(0);
  seen[0] = true;
  std::size_t reached = 1;
  while (!q.empty()) {
    const NodeId n = q.front();
    q.pop();
    for (SegmentId s : m.outgoing(n))
      if (!seen[m.segment(s).end]) seen[m.segment(s).end] = true, ++reached, q.push(m.segment(s).end);
  }
  EXPECT_EQ(reached, m.node_count());
}

TEST(Perturbed, TrueRoadDiffersSlightlyAndConsistentlyInBothDirections) {
  const AttitudeMap m = default_map();
  PerturbOptions po;
  po.independent_fraction = 0.3;
  const AttitudeMap t = perturbed_map(m, po, 42).value();
  ASSERT_EQ(t.segment_count(), m.segment_count());
  double d2 = 0, p2 = 0;
  std::size_t n = 0;
  for (SegmentId s = 0; s < m.segment_count(); ++s) {
    const auto a = m.pitch_samples(s), b = t.pitch_samples(s);
    for (std::size_t k = 0; k < a.size(); ++k) d2 += double(b[k] - a[k]) * (b[k] - a[k]), p2 += double(a[k]) * a[k];
    n += a.size();
    const auto r = t.pitch_samples(m.segment(s).reverse);
    for (std::size_t k = 0; k < b.size(); ++k) EXPECT_NEAR(b[k], -r[b.size() - 1 - k], 1e-5);
  }
  const double rms_diff = std::sqrt(d2 / static_cast<double>(n));
  const double class_b_pitch_std = 0.124;  // ° for class B, L = 2.7 m (∫ Gd |H|² dn)
  EXPECT_GT(rms_diff, 0.3 * class_b_pitch_std / 2.0);
  EXPECT_LT(rms_diff, 0.3 * class_b_pitch_std * 2.0);
  EXPECT_LT(rms_diff, 0.5 * std::sqrt(p2 / static_cast<double>(n)));
  // Deterministic per seed.
  const AttitudeMap t2 = perturbed_map(m, po, 42).value();
  EXPECT_EQ(t2.pitch_samples(3)[100], t.pitch_samples(3)[100]);
}

}  // namespace
}  // namespace terraloc
