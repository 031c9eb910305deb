// Tests of the shared particle-set operations (track/particle_cloud.hpp):
// weight normalization and effective sample size, systematic resampling,
// motion along the graph, one block's weighing and the heaviest cluster,
// on constructed clouds over default_map().
#include "track/particle_cloud.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "map/synth_network.hpp"

namespace terraloc {
namespace {

const AttitudeMap& test_map() {
  static const AttitudeMap map = default_map();
  return map;
}

// n particles on segment `seg` at s = 10 + i, v = 10, with the given log weights.
ParticleCloud cloud_of(const std::vector<double>& logw, SegmentId seg = 0) {
  ParticleCloud c;
  c.resize(logw.size());
  for (std::size_t i = 0; i < logw.size(); ++i) {
    c.seg[i] = seg;
    c.s[i] = 10.0 + static_cast<double>(i);
    c.v[i] = 10.0;
    c.logw[i] = logw[i];
  }
  return c;
}

TEST(ParticleCloud, NormalizeSubtractsTheLargestLogWeightAndComputesEss) {
  ParticleCloud c = cloud_of({-1.0, 2.0, 0.5, 2.0 - std::log(4.0)});
  CloudWeights cw;
  normalize_weights(c, cw);
  EXPECT_EQ(c.logw[1], 0.0);
  EXPECT_DOUBLE_EQ(c.logw[0], -3.0);
  EXPECT_DOUBLE_EQ(cw.w[1], 1.0);
  EXPECT_DOUBLE_EQ(cw.w[3], 0.25);
  double sum = 0, sum2 = 0;
  for (double lw : {-3.0, 0.0, -1.5, -std::log(4.0)}) {
    sum += std::exp(lw);
    sum2 += std::exp(2 * lw);
  }
  EXPECT_NEAR(cw.sum, sum, 1e-14);
  EXPECT_NEAR(cw.ess, sum * sum / sum2, 1e-12);  // Kish's effective sample size (Σw)²/Σw²
}

TEST(ParticleCloud, EssIsNForEqualWeightsAndOneForASingleSurvivor) {
  ParticleCloud eq = cloud_of(std::vector<double>(50, -7.0));
  CloudWeights cw;
  normalize_weights(eq, cw);
  EXPECT_NEAR(cw.ess, 50.0, 1e-9);
  EXPECT_NEAR(cw.sum, 50.0, 1e-9);

  std::vector<double> lw(50, -2000.0);  // exp underflows to 0 after normalizing
  lw[17] = 3.0;
  ParticleCloud one = cloud_of(lw);
  normalize_weights(one, cw);
  EXPECT_DOUBLE_EQ(cw.ess, 1.0);
  EXPECT_DOUBLE_EQ(cw.sum, 1.0);
}

TEST(ParticleCloud, ComputeWeightsDoesNotNormalize) {
  const ParticleCloud c = cloud_of({0.0, std::log(2.0), std::log(0.5)});
  CloudWeights cw;
  compute_weights(c, cw);
  EXPECT_NEAR(cw.sum, 3.5, 1e-14);
  EXPECT_NEAR(cw.w[1], 2.0, 1e-14);
  EXPECT_EQ(c.logw[1], std::log(2.0));
}

TEST(ParticleCloud, HealthyCloudIsNotResampled) {
  ParticleCloud c = cloud_of({0.0, -0.1, -0.2, -0.3});
  const ParticleCloud before = c;
  CloudWeights cw;
  normalize_weights(c, cw);
  Rng rng(3);
  ASSERT_GE(cw.ess, 0.5 * 4);
  EXPECT_FALSE(resample_if_degenerate(c, cw, rng, test_map(), 0.5, 0.25, 0.15, 4));
  EXPECT_EQ(c.s, before.s);
  EXPECT_EQ(c.v, before.v);
  EXPECT_NE(c.logw[1], 0.0);  // weights kept
}

// Systematic resampling gives particle j between floor and ceil of
// count · w_j / Σw copies (Kitagawa 1996); the weights become equal.
TEST(ParticleCloud, SystematicResamplingCopiesInProportionToWeight) {
  const std::vector<double> w = {0.5, 0.0, 0.3, 0.15, 0.05};
  std::vector<double> lw;
  for (double x : w) lw.push_back(x > 0 ? std::log(x) : -1e4);
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    ParticleCloud c = cloud_of(lw);
    CloudWeights cw;
    normalize_weights(c, cw);
    Rng rng(seed);
    const std::size_t count = 40;
    ASSERT_TRUE(resample_if_degenerate(c, cw, rng, test_map(), 1.0, 0.0, 0.0, count));
    ASSERT_EQ(c.size(), count);
    EXPECT_EQ(cw.sum, static_cast<double>(count));
    EXPECT_EQ(cw.ess, static_cast<double>(count));
    EXPECT_TRUE(std::all_of(c.logw.begin(), c.logw.end(), [](double x) { return x == 0.0; }));
    EXPECT_TRUE(std::all_of(cw.w.begin(), cw.w.end(), [](double x) { return x == 1.0; }));
    for (std::size_t j = 0; j < w.size(); ++j) {
      const double s_j = 10.0 + static_cast<double>(j);  // no roughening: copies keep s
      const auto copies = static_cast<double>(std::count(c.s.begin(), c.s.end(), s_j));
      const double expect = static_cast<double>(count) * w[j];
      EXPECT_GE(copies, std::floor(expect - 1e-9)) << "seed " << seed << " particle " << j;
      EXPECT_LE(copies, std::ceil(expect + 1e-9)) << "seed " << seed << " particle " << j;
      if (w[j] == 0.0) {
        EXPECT_EQ(copies, 0.0) << "seed " << seed << " particle " << j;
      }
    }
    // A resampled cloud is healthy: normalizing it again gives ESS = N.
    normalize_weights(c, cw);
    EXPECT_NEAR(cw.ess, static_cast<double>(count), 1e-9);
  }
}

TEST(ParticleCloud, AnotherCountResamplesEvenWhenHealthy) {
  ParticleCloud c = cloud_of(std::vector<double>(10, 0.0));
  CloudWeights cw;
  normalize_weights(c, cw);
  Rng rng(5);
  EXPECT_TRUE(resample_if_degenerate(c, cw, rng, test_map(), 0.5, 0.0, 0.0, 30));
  EXPECT_EQ(c.size(), 30u);
  for (std::size_t j = 0; j < 10; ++j)
    EXPECT_EQ(std::count(c.s.begin(), c.s.end(), 10.0 + static_cast<double>(j)), 3) << j;
}

TEST(ParticleCloud, RougheningStaysOnTheSegmentAndAtNonNegativeSpeed) {
  const double l0 = test_map().segment(0).length_m;
  ParticleCloud c = cloud_of({0.0, 0.0, 0.0, 0.0});
  c.s = {0.0, 0.1, l0 - 0.1, l0};
  c.v = {0.0, 0.05, 0.0, 0.1};
  CloudWeights cw;
  normalize_weights(c, cw);
  Rng rng(11);
  ASSERT_TRUE(resample_if_degenerate(c, cw, rng, test_map(), 0.5, 5.0, 1.0, 400));
  bool moved = false;
  for (std::size_t i = 0; i < c.size(); ++i) {
    EXPECT_GE(c.s[i], 0.0);
    EXPECT_LE(c.s[i], l0);
    EXPECT_GE(c.v[i], 0.0);
    moved = moved || (c.s[i] > 0.1 && c.s[i] < l0 - 0.1);
  }
  EXPECT_TRUE(moved);  // the jitter acted
}

TEST(ParticleCloud, PhasesAreCarriedThroughResampling) {
  ParticleCloud c = cloud_of({0.0, -1e4, -1e4});
  c.enable_phases();
  c.phase[0] = StopPhase::kDwelling;
  c.decel[0] = 2.5;
  CloudWeights cw;
  normalize_weights(c, cw);
  Rng rng(2);
  ASSERT_TRUE(resample_if_degenerate(c, cw, rng, test_map(), 0.5, 0.0, 0.0, 3));
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(c.phase[i], StopPhase::kDwelling);
    EXPECT_EQ(c.decel[i], 2.5);
  }
}

TEST(ParticleCloud, SameSeedReproducesTheResamplingOtherSeedsDiffer) {
  auto resampled = [](std::uint64_t seed) {
    std::vector<double> lw;
    for (int i = 0; i < 200; ++i) lw.push_back(-0.01 * i * i);
    ParticleCloud c = cloud_of(lw);
    CloudWeights cw;
    normalize_weights(c, cw);
    Rng rng(seed);
    resample_if_degenerate(c, cw, rng, test_map(), 0.9, 0.25, 0.15, 200);
    return c;
  };
  const ParticleCloud a = resampled(42), b = resampled(42), d = resampled(43);
  EXPECT_EQ(a.s, b.s);
  EXPECT_EQ(a.v, b.v);
  EXPECT_EQ(a.seg, b.seg);
  EXPECT_NE(a.s, d.s);
}

TEST(ParticleCloud, MoveWithinASegmentAddsTheDistance) {
  Rng rng(1);
  SegmentId seg = 0;
  double s = 10.0;
  move_along_graph(test_map(), rng, seg, s, 25.5);
  EXPECT_EQ(seg, 0u);
  EXPECT_DOUBLE_EQ(s, 35.5);
}

TEST(ParticleCloud, MovePastTheEndEntersASuccessorThatIsNotTheUTurn) {
  const AttitudeMap& map = test_map();
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    Rng rng(seed);
    SegmentId seg = 0;
    const double l0 = map.segment(0).length_m;
    double s = l0 - 5.0;
    move_along_graph(map, rng, seg, s, 12.0);
    const auto& out = map.outgoing(map.segment(0).end);
    EXPECT_NE(std::find(out.begin(), out.end(), seg), out.end()) << seed;
    EXPECT_NE(seg, map.segment(0).reverse) << seed;
    EXPECT_NEAR(s, 7.0, 1e-9) << seed;
  }
}

TEST(ParticleCloud, MoveFollowsTheRouteWhereItContinues) {
  const AttitudeMap& map = test_map();
  const auto& out = map.outgoing(map.segment(0).end);
  for (SegmentId next : out) {
    if (next == map.segment(0).reverse) continue;
    const std::vector<SegmentId> route = {0, next};
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
      Rng rng(seed);
      SegmentId seg = 0;
      double s = map.segment(0).length_m - 1.0;
      move_along_graph(map, rng, seg, s, 3.0, &route);
      EXPECT_EQ(seg, next);
      EXPECT_NEAR(s, 2.0, 1e-9);
    }
  }
}

// With no acceleration noise a particle moves v·T, and one whose map box
// mean equals the block's mean pitch and whose speed equals the odometer's
// keeps log weight 0; others lose ½ y²/R + ½ (speed − v)²/σ².
TEST(ParticleCloud, PredictAndWeighMatchesTheClosedForm) {
  const AttitudeMap& map = test_map();
  ParticleCloud c = cloud_of({0.0, 0.0, 0.0});
  c.s = {50.0, 80.0, 50.0};
  c.v = {10.0, 10.0, 12.0};
  const double T = 0.2;
  const double truth_mean = map.pitch_box_mean(0, 51.0, 2.0);  // [50, 52]
  PitchBlock b;
  for (int k = 0; k < 20; ++k) b.add(T / 20, truth_mean, 10.0);
  ASSERT_TRUE(b.full(T));
  Rng rng(1);
  const double R = 0.01, speed_var = 0.04;
  EXPECT_EQ(predict_and_weigh(c, map, rng, b, R, 0.0, speed_var, nullptr), 0u);
  EXPECT_NEAR(c.s[0], 52.0, 1e-9);
  EXPECT_NEAR(c.s[1], 82.0, 1e-9);
  EXPECT_NEAR(c.s[2], 52.4, 1e-9);
  EXPECT_NEAR(c.logw[0], 0.0, 1e-9);
  const double y1 = truth_mean - map.pitch_box_mean(0, 81.0, 2.0);
  EXPECT_NEAR(c.logw[1], -0.5 * y1 * y1 / R, 1e-9);
  const double y2 = truth_mean - map.pitch_box_mean(0, 51.2, 2.4);
  EXPECT_NEAR(c.logw[2], -0.5 * y2 * y2 / R - 0.5 * 4.0 / speed_var, 1e-9);
  EXPECT_LT(c.logw[1], -1e-3);  // the map differs 30 m on (the test means something)
}

TEST(ParticleCloud, PredictWithoutASpeedIgnoresTheOdometerTerm) {
  const AttitudeMap& map = test_map();
  ParticleCloud c = cloud_of({0.0});
  c.s = {50.0};
  c.v = {3.0};
  PitchBlock b;
  b.add(0.5, map.pitch_box_mean(0, 50.75, 1.5), NAN);
  Rng rng(1);
  predict_and_weigh(c, map, rng, b, 0.01, 0.0, 0.04, nullptr);
  EXPECT_NEAR(c.s[0], 51.5, 1e-9);
  EXPECT_NEAR(c.logw[0], 0.0, 1e-9);
}

TEST(ParticleCloud, HeaviestClusterIsTheWeightedMomentsAroundTheBestParticle) {
  // Five on segment 0 around s = 100, one far on the same segment, two on segment 1.
  ParticleCloud c = cloud_of({0, 0, 0, 0, 0, 0, 0, 0});
  c.seg = {0, 0, 0, 0, 0, 0, 1, 1};
  c.s = {99.0, 100.0, 101.0, 100.5, 99.5, 200.0, 100.0, 100.0};
  c.v = {10.0, 11.0, 12.0, 11.0, 11.0, 5.0, 10.0, 10.0};
  const std::vector<double> w = {1.0, 2.0, 1.0, 1.0, 1.0, 1.0, 1.5, 1.5};
  const double sum = 10.0;
  const ClusterStats k = heaviest_cluster(c, w, sum, 6.0);
  EXPECT_EQ(k.segment, 0u);
  EXPECT_DOUBLE_EQ(k.weight, 6.0 / sum);
  const double ms = (99.0 + 2.0 * 100.0 + 101.0 + 100.5 + 99.5) / 6.0;
  const double mv = (10.0 + 2.0 * 11.0 + 12.0 + 11.0 + 11.0) / 6.0;
  EXPECT_NEAR(k.s_m, ms, 1e-12);
  EXPECT_NEAR(k.v_mps, mv, 1e-12);
  double vs = 0, vv = 0;
  for (int i = 0; i < 5; ++i) {
    vs += w[i] * (c.s[i] - ms) * (c.s[i] - ms);
    vv += w[i] * (c.v[i] - mv) * (c.v[i] - mv);
  }
  EXPECT_NEAR(k.sigma_s_m, std::sqrt(vs / 6.0), 1e-12);
  EXPECT_NEAR(k.sigma_v_mps, std::sqrt(vv / 6.0), 1e-12);
}

TEST(ParticleCloud, HeaviestClusterOfAnEmptyCloudIsNoSegment) {
  const ClusterStats k = heaviest_cluster(ParticleCloud{}, {}, 0.0, 6.0);
  EXPECT_EQ(k.segment, kNoSegment);
  EXPECT_EQ(k.weight, 0.0);
}

}  // namespace
}  // namespace terraloc
